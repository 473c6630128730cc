"""``pdmp phase``: the period of a demonstration, and the adaptive oscillator's track."""

from __future__ import annotations

from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import READ_OPTIONS, Output, paragraphs, schema_options, with_options
from pdmp_cli.core.options import OSCILLATOR_OPTIONS

HELP = paragraphs(
    """Estimate the period of a rhythmic demonstration, or track its phase and frequency.

Prints the period, frequency and confidence (the autocorrelation at the period), found by the
same rule as pdmp fit, and the steady rhythmic segments: the stretches that repeat at the period
and move (start and end in seconds from the recording's first sample or message, as --start/--end
count; cycles and period of each), and the window pdmp fit would keep. --json prints the same as
one JSON object. With --oscillator runs the paper's adaptive oscillator (K, M, eta), started from
that estimate, and writes t,phase,frequency_hz per sample; pdmp plot draws it (the paper's Fig. 4).

Examples:

  pdmp phase sample_data/shaking.csv

  pdmp phase walk.bag --topic /imu/data --json | jq .segments

  pdmp phase walk.bag --topic /imu/data --oscillator -o track.csv && pdmp plot track.csv -o f.png
"""
)


@with_options(schema_options(OSCILLATOR_OPTIONS), READ_OPTIONS)
def phase_command(
    demo: Annotated[
        str, typer.Argument(help="Demonstration (any input pdmp fit reads), or -.", metavar="DEMO")
    ],
    output_path: Output = None,
    oscillator: Annotated[
        bool, typer.Option("--oscillator", help="Run the adaptive oscillator; write its track.")
    ] = False,
    as_json: Annotated[
        bool,
        typer.Option("--json", help="Print the period and segments as one JSON object."),
    ] = False,
    *,
    read: dict,
    settings: dict,
) -> None:
    from pdmp_cli.cli.readers import load
    from pdmp_cli.core.dmp.demo import reach_problem
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.options import FitOptions
    from pdmp_cli.core.rhythm.steady import period_and_part
    from pdmp_cli.core.rotations import quaternion as quat
    from pdmp_cli.core.trajectory import resample_uniform

    output.refuse_overwrite(output_path, demo)
    if as_json and oscillator:
        raise typer.BadParameter(
            "--oscillator writes a track; --json prints the period: choose one", param_hint="--json"
        )
    defaults = {p.name: p.default for p in OSCILLATOR_OPTIONS}
    k, m, eta = (settings.get(n, defaults[n]) for n in ("k", "m", "eta"))
    period = settings.get("period")
    traj = load(demo, read)
    for note in traj.notes:  # what the reader guessed (a time unit, a topic), as fit says it
        output.info(note)
    traj = resample_uniform(traj)
    # The period rule, the part it keeps and the reach refusal are fit's (one story for both
    # commands: the period phase leads with is the one fit uses).
    kept = traj
    try:
        if period is not None:
            kept, _, _ = period_and_part(traj, FitOptions(period=period))
            choice = None
        else:
            kept, _, choice = period_and_part(traj, FitOptions())
    except InputError as exc:
        if period is None or not oscillator:
            raise exc.prefixed(f"{traj.source}: ") from None
        choice = None
    cycle = period if period is not None else None if choice is None else choice.period_s
    problem = reach_problem(  # of the part fit keeps, as fit judges it
        kept.q_wxyz,
        quat.path_mean(kept.q_wxyz),
        None if cycle is None else cycle / kept.median_step_s,
    )
    if problem is not None:
        raise InputError(f"{traj.source}: {problem}; it has no phase pdmp can follow")
    summary = _summary(choice, kept, traj)
    for note in [] if choice is None else choice.notes[1:]:
        output.info(note)
    if not oscillator:
        report = _segment_report(traj, cycle, None if period is not None else choice, kept)
        if as_json:
            import json

            text = json.dumps({"file": traj.source, **report}, indent=2) + "\n"
        else:
            text = f"{traj.source}: {summary}\n" + "".join(
                f"  {line}\n" for line in _segment_lines(report)
            )
        output.emit(text.encode(), output_path)
        return
    start_period = period if period is not None else choice.period_s  # type: ignore[union-attr]
    _oscillator_track(traj, summary, start_period, k, m, eta, output_path)


def _summary(choice, kept, traj) -> str:
    """The period line of ``pdmp phase``: the estimate, one closed cycle, or none."""
    if choice is None:
        return "no period estimate"
    if choice.source == "one-cycle":
        return (
            f"one closed cycle: period {choice.period_s:.6g} s (span + one step), frequency "
            f"{1 / choice.period_s:.6g} Hz"
        )
    summary = (
        f"period {choice.period_s:.6g} s, frequency {1 / choice.period_s:.6g} Hz, confidence "
        f"{choice.confidence:.3f}, {choice.cycles:.1f} cycles"
    )
    if kept is not traj:
        summary += (
            f" (of its steady part, {kept.start_s:.6g}-{kept.start_s + kept.duration_s:.6g}"
            " s, which fit keeps)"
        )
    return summary


def _oscillator_track(traj, summary: str, start_period: float, k, m, eta, output_path) -> None:
    """``pdmp phase --oscillator``: the adaptive oscillator's track (t, phase, frequency)."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.rhythm.phase import oscillator_phase
    from pdmp_cli.io.fastcsv import format_table

    try:
        track = oscillator_phase(traj.t_s, traj.q_wxyz, period_s=start_period, k=k, m=m, eta=eta)
    except InputError as exc:
        raise exc.prefixed(f"{traj.source}: ") from None
    data = format_table(
        [track.t_s, track.phase, track.frequency_hz], [9, 9, 9], "t,phase,frequency_hz"
    )
    output.emit(data, output_path)
    output.info(f"{traj.source}: {summary}")
    last = track.frequency_hz[len(track.frequency_hz) // 2 :]
    output.info(
        f"oscillator (K={k:g}, M={m}, eta={eta:g}) from {1 / start_period:.6g} Hz: "
        f"{last.mean():.6g} Hz over the second half (min {last.min():.4g}, max {last.max():.4g})"
    )


def _segment_report(traj, period_s: float, choice, kept) -> dict:
    """Period, rhythmic segments at it (recording time) and the window fit keeps (``kept``, the
    part :func:`~pdmp_cli.core.rhythm.steady.period_and_part` chose), for text or JSON."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.rhythm.phase import estimate_period
    from pdmp_cli.core.rhythm.segment import rhythmic_segments
    from pdmp_cli.core.trajectory import crop

    report: dict = {
        "period_s": period_s,
        "frequency_hz": 1.0 / period_s,
        "period_source": "given" if choice is None else choice.source,
        "confidence": None if choice is None else choice.confidence,
        "cycles": (traj.duration_s if kept is traj else kept.duration_s) / period_s,
        "start_s": traj.start_s,
        "end_s": traj.start_s + traj.duration_s,
        "segments": [],
        "fit_window": None,
    }
    if report["period_source"] == "one-cycle":
        return report
    for seg in rhythmic_segments(traj.t_s, traj.q_wxyz, period_s):
        part = crop(traj, traj.start_s + seg.start_s, traj.start_s + seg.end_s)
        if choice is not None and choice.source == "estimated" and len(part) == len(kept):
            own = choice.period_s  # the part fit keeps: the estimate already made of it
        else:
            try:
                own = estimate_period(part.t_s, part.q_wxyz).period_s
            except InputError:
                own = period_s
        report["segments"].append(
            {
                "start_s": traj.start_s + seg.start_s,
                "end_s": traj.start_s + seg.end_s,
                "cycles": (seg.end_s - seg.start_s) / own,
                "period_s": own,
            }
        )
    if kept is not traj:
        report["fit_window"] = {
            "start_s": kept.start_s,
            "end_s": kept.start_s + kept.duration_s,
            "period_s": period_s,
        }
    return report


def _segment_lines(report: dict) -> list[str]:
    """The text form of :func:`_segment_report`'s segments."""
    if report["period_source"] == "one-cycle":
        return []
    segments = report["segments"]
    if not segments:
        return ["no steady rhythmic segment of two cycles or more (fit uses every sample)"]
    lines = [
        f"rhythmic segment {s['start_s']:.6g}-{s['end_s']:.6g} s: {s['cycles']:.1f} cycles, "
        f"period {s['period_s']:.6g} s"
        for s in segments
    ]
    window = report["fit_window"]
    if window is None:
        lines.append("fit uses every sample (no clear non-rhythmic head or tail)")
    else:
        lines.append(
            f"fit keeps {window['start_s']:.6g}-{window['end_s']:.6g} s at period "
            f"{window['period_s']:.6g} s (--segment all keeps {report['start_s']:.6g}-"
            f"{report['end_s']:.6g} s)"
        )
    return lines
