"""``pdmp fit``: a demonstration in, a model file out."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import (
    READ_OPTIONS,
    Output,
    paragraphs,
    refuse_recording_options,
    schema_options,
    with_options,
)
from pdmp_cli.cli.ros2_in import ROS2_IN_OPTIONS
from pdmp_cli.cli.ros2_record import Duration, Record, check_fit, recorded
from pdmp_cli.core.options import all_params

MAX_DEMOS = 100
"""Most demonstrations one fit combines."""


HELP = paragraphs(
    """Learn a periodic DMP from a demonstration and write the model (JSON).

DEMO is anything pdmp ingest reads (CSV/TUM/EuRoC text, ROS1/ROS2 bags, MCAP), with the same
--topic/--frame/--start/--end options. Or no DEMO and --ros2-in TOPIC: the live topic is
recorded (--duration seconds from its first message, or until Ctrl-C) to an MCAP file (kept with
--record) and that file is fitted, as a bag of the same messages would be.

The period is estimated from a recording of several cycles, or the demonstration is one closed
cycle (period = span + one sample step); a note says which, and --period overrides it. A
recording with a still or non-rhythmic head or tail is fitted on its steady rhythmic part (a note
names the window; --segment all keeps everything). Several demonstrations of one task (the input
options apply to each) make one model: each is phased by its own period, aligned to the first by
cross-correlation and all their cycles averaged; periods more than 5 % apart are refused.
Columns are found by header name (t/time/timestamp and qw,qx,qy,qz in any order, w,x,y,z,
orientation.w, ...).

Examples:

  pdmp fit demo.csv -o model.json

  pdmp fit shaking.csv --method qp --period 0.8 --config configs/shaking.yaml -o shaking.json

  cat demo.csv | pdmp fit - | pdmp generate - --cycles 5

  pdmp fit wipe1.csv wipe2.bag wipe3.mcap --topic /ee_pose -o wiping.json

  pdmp fit rec.bag --topic /ee_pose --start 5 --end 35 --period 1.2 -o model.json

  ros2 topic echo --csv /ee_pose | pdmp fit - --online --checkpoint 10 --period 1.2 -o model.json

  pdmp fit --ros2-in /ee_pose --duration 30 --record wipe.mcap -o model.json
"""
)


Demos = Annotated[
    list[str],
    typer.Argument(
        help="Demonstration (CSV, TUM, bag, MCAP, ...), or - for stdin; several "
        "demonstrations of one task make one model.",
        metavar="DEMO...",
        show_default=False,
    ),
]
Config = Annotated[
    str | None, typer.Option(help="YAML hyperparameters (flags override it).", metavar="YAML")
]
Online = Annotated[
    bool,
    typer.Option(
        "--online",
        help="Read CSV rows as they arrive (a live pipeline) and fit "
        "at the end, or every --checkpoint seconds of data.",
    ),
]
Checkpoint = Annotated[
    float | None,
    typer.Option(
        help="With --online: rewrite MODEL (atomically) every S seconds of data.", metavar="S"
    ),
]


@with_options(schema_options(all_params()), READ_OPTIONS, ROS2_IN_OPTIONS)
def fit_command(
    demos: Demos = None,
    output_path: Output = None,
    config: Config = None,
    online: Online = False,
    checkpoint: Checkpoint = None,
    duration: Duration = None,
    record: Record = None,
    *,
    settings: dict,
    read: dict,
    ros2: dict,
) -> None:

    demos = demos or []
    _check_demos(demos, config)
    check_fit(ros2, duration, record, demos, read, online)
    output.refuse_overwrite(output_path, *demos, config, record)
    chosen, options, settings = _method_and_settings(config, settings)
    if ros2["topic"] is not None:
        with recorded(ros2, read, duration, record) as (demo, read, label):
            _fit_demos([demo], chosen, options, settings, output_path, read, online, checkpoint,
                       label=label)  # fmt: skip
        return
    _fit_demos(demos, chosen, options, settings, output_path, read, online, checkpoint)


def _fit_demos(
    demos, chosen, options, settings, output_path, read, online, checkpoint, *, label=None
) -> None:
    """Fit the demonstrations and write the model; ``label`` names a lone demonstration in
    the model's provenance instead of its path (a live topic's temporary recording)."""
    from pdmp_cli.cli.readers import load
    from pdmp_cli.core.methods import MATRIX, METHODS

    if METHODS[chosen].kind == MATRIX:
        _fit_spd(
            demos,
            settings,
            method=chosen,
            options=options,
            output_path=output_path,
            read=read,
            online=online,
        )
        return

    def fit_and_write(traj, stiffness=None) -> None:
        _fit_and_write(
            traj,
            stiffness,
            method=chosen,
            options=options,
            settings=settings,
            output_path=output_path,
        )

    if online:
        _refuse_online_misuse(demos, read)
        _fit_online(
            demos[0],
            fit_and_write,
            checkpoint=checkpoint,
            output_path=output_path,
            columns=read["columns"],
            drop_invalid=read["drop_invalid"],
            msg_type=read["msg_type"],
        )
        return
    stiffness = _carried_stiffness(demos, read, options.position)
    if len(demos) == 1:
        traj = load(demos[0], read)
        fit_and_write(traj if label is None else replace(traj, source=label), stiffness)
        return
    _refuse_oscillator_for_several(options)
    fit_and_write([load(d, read) for d in demos])


def _refuse_oscillator_for_several(options) -> None:
    if options.phase == "oscillator":
        raise typer.BadParameter(
            "follows one demonstration's drift; several demonstrations are phased by their own "
            "periods",
            param_hint="--phase oscillator",
        )


def _check_demos(demos: list[str], config: str | None) -> None:
    """Refuse too many demonstrations, stdin twice, a file given twice."""
    if len(demos) > MAX_DEMOS:
        raise typer.BadParameter(
            f"{len(demos)} demonstrations, at most {MAX_DEMOS}", param_hint="DEMO"
        )
    if demos.count("-") > 1:
        raise typer.BadParameter("stdin (-) can be read once", param_hint="DEMO")
    if len(set(demos)) < len(demos):
        twice = sorted({d for d in demos if demos.count(d) > 1})
        raise typer.BadParameter(
            f"{', '.join(twice)} given twice: each demonstration counts once", param_hint="DEMO"
        )
    if config == "-" and "-" in demos:
        raise typer.BadParameter(
            "- and DEMO - both read standard input: give one of them as a file",
            param_hint="--config",
        )


def _method_and_settings(config: str | None, settings: dict):
    """The method, the fit options (a :class:`~pdmp_cli.core.options.FitOptions`) and the
    method's hyperparameters of the flags over the config file; a setting of another method, or
    a bad value, is refused before any data is read: a flag's as a usage error, a config key's
    naming the file and the key."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.methods import DEFAULT_METHOD, METHODS
    from pdmp_cli.core.options import FitOptions, all_params
    from pdmp_cli.core.schema import ParameterError

    flagged = set(settings)
    if config:
        from pdmp_cli.io.config import load_config  # yaml: only with --config

        settings = load_config(config) | settings
    flags = {p.name: p.flag for p in all_params()}

    def refuse(key: str, reason: Callable[[Callable[[str], str]], str]) -> Exception:
        """A flag's refusal as a usage error, a config key's naming the file; ``reason(spell)``
        names other options with ``spell`` (a flag, or a key)."""
        if key in flagged or not config:
            return typer.BadParameter(reason(flags.__getitem__), param_hint=flags.get(key, key))
        return InputError(f"{config}: key {key}: {reason(str)}")

    chosen = settings.pop("method", DEFAULT_METHOD)
    options, settings = FitOptions.split(settings)
    spec = METHODS[chosen]
    own = {p.name for p in spec.params}
    stray = next((key for key in settings if key not in own), None)
    if stray is not None:
        others = [m.name for m in METHODS.values() if stray in {p.name for p in m.params}]
        raise refuse(
            stray,
            lambda spell: (
                "applies to "
                + " or ".join(f"{spell('method')} {name}" for name in others)
                + f", not to {spell('method')} {chosen}"
            ),
        )
    honoured = spec.estimator_class().FIT_OPTIONS
    refused = options.refused(honoured)
    if refused is not None:
        raise refuse(
            refused[0],
            lambda spell: (
                f"does not apply to {spell('method')} {chosen} (it takes "
                + ", ".join(spell(name) for name in sorted(honoured or ()))
                + ")"
            ),
        )
    try:  # each value was checked on its own already; this checks them together
        spec.estimator_class()(**settings).resolved_hyperparameters()
    except ParameterError as exc:
        reason = exc.reason
        raise refuse(exc.param, lambda spell: reason) from None
    return chosen, options, settings


def _fit_and_write(
    traj,
    stiffness,
    *,
    method: str,
    options,
    settings: dict,
    output_path: str | None,
) -> None:
    """Fit one demonstration (or a list: one model of them all), write the model, and print
    its notes, its summary and the warnings about it."""
    from pdmp_cli.api import fit
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io import model_json

    try:
        estimator = fit(traj, method=method, options=options, stiffness=stiffness, **settings)
    except InputError as exc:
        if isinstance(traj, list):  # each message names its demonstration itself
            raise
        raise exc.prefixed(f"{traj.source}: ") from None
    report = estimator.fit_report_
    model = model_json.model_from_fit(estimator)
    output.emit(model_json.dumps(model).encode(), output_path)
    for note in report.notes:
        output.info(note)
    output.info(_summary(estimator, method, output_path))
    for warning in _warnings(traj, estimator, method, options, settings):
        output.info(warning, prefix="warning: ")


def _summary(estimator, method: str, output_path: str | None) -> str:
    """The one line ``pdmp fit`` ends with: the model's period, size and training errors."""
    report = estimator.fit_report_
    where = f" -> {output_path}" if output_path not in (None, "-") else ""
    pose = ""
    if report.position_max_error_m is not None:
        pose = (
            f"; position max {report.position_max_error_m:.3g} m, "
            f"rms {report.position_rms_error_m:.3g} m"
        )
    stiffness = ""
    if report.stiffness_max_error is not None:
        stiffness = (
            f"; stiffness (affine-invariant) max {report.stiffness_max_error:.3g}, "
            f"rms {report.stiffness_rms_error:.3g}"
        )
    return (
        f"fitted {method} model{where}: period {estimator.period_:.6g} s, "
        f"{report.samples} samples, {report.cycles} cycle(s), "
        f"N={estimator.hp_['n_basis']}, training error max {report.max_error_rad:.3g} rad, "
        f"rms {report.rms_error_rad:.3g} rad, cycle spread {report.cycle_spread_rms_rad:.3g}"
        f" rad, mean-cycle error {report.mean_cycle_error_max_rad:.3g} rad{pose}{stiffness}"
    )


def _warnings(traj, estimator, method: str, options, settings: dict) -> list:
    """What looks wrong about a fitted model (few cycles, cycles unalike, a poor fit, a given
    period the estimate beats, a carried stiffness profile fitted poorly)."""
    from pdmp_cli.api import fit
    from pdmp_cli.core.dmp.diagnostics import fit_warnings, motion_amplitude

    report = estimator.fit_report_
    several = isinstance(traj, list)
    warnings = fit_warnings(
        report.cycles,
        report.cycle_spread_rms_rad,
        report.mean_cycle_error_max_rad,
        report.max_error_rad,
        tracked=report.period_source == "oscillator",
        amplitude_rad=None if several else motion_amplitude(traj.q_wxyz),
    )
    if warnings and options.period is not None and not several:
        better = _estimate_fits_better(traj, estimator, fit, method, options, settings)
        if better is not None:
            warnings = [better]  # the data is not to blame: the given period is
    if report.stiffness_rms_error is not None and report.stiffness_spread is not None:
        from pdmp_cli.core.dmp.diagnostics import profile_warning

        carried = profile_warning(report.stiffness_rms_error, report.stiffness_spread, carried=True)
        warnings = [*warnings, *([] if carried is None else [carried])]
    return warnings


def _refuse_online_misuse(demos: list[str], read: dict) -> None:
    """``--online`` reads one live CSV stream: not several demonstrations, not a recording,
    not the options of a recording read whole."""
    if len(demos) > 1:
        raise typer.BadParameter("reads one live stream: give one DEMO", param_hint="--online")
    refuse_recording_options(
        read, "applies to a recording read whole; --online reads CSV rows as they come"
    )
    if demos[0] == "-":
        return
    from pathlib import Path

    from pdmp_cli.io.sources import detect

    path = Path(demos[0])
    head = b""
    if path.is_file():
        with open(path, "rb") as fh:
            head = fh.read(16)
    if path.is_dir() or detect(head, path) != "text":
        raise typer.BadParameter(
            "reads CSV rows as they come; a recording is read whole: drop --online",
            param_hint="--online",
        )


def _carried_stiffness(demos: list[str], read: dict, position: bool):
    """The stiffness profile a motion's CSV carries in matrix columns (k11, k12, ...), read to
    be learned with the motion; ignored, with a note, where the model cannot carry it."""
    stiffness = None
    for path in demos:
        matrix, quaternion = _mixed_columns(path)
        if not (matrix and quaternion):
            continue
        why = "--orientation-only" if not position else "several demonstrations"
        if path == "-":
            why = "read from stdin once; give the file"
        if not position or len(demos) > 1 or path == "-":
            output.info(
                f"{path}: the matrix columns ({', '.join(matrix)}) are ignored ({why}: the "
                "model carries no stiffness profile)"
            )
        else:
            from pdmp_cli.io.spd_table import read_spd

            stiffness, more = read_spd(
                path, drop_invalid=read.get("drop_invalid", False), time_unit=read.get("time_unit")
            )
            for note in more:
                output.info(note)
    return stiffness


def _estimate_fits_better(traj, given, fit, method: str, options, settings: dict) -> str | None:
    """When a fit at a given period looks poor, whether pdmp's own period estimate fits the
    same demonstration clearly better (half the RMS error or less): the warning then says so,
    with both periods and errors, instead of blaming the data. None if it does not."""
    from dataclasses import replace

    from pdmp_cli.core.errors import InputError, Message, option

    try:
        own = fit(traj, method=method, options=replace(options, period=None), **settings)
    except InputError:
        return None
    a, b = given.fit_report_, own.fit_report_
    if (
        abs(own.period_ / given.period_ - 1.0) < 0.01
        or not b.rms_error_rad <= 0.5 * a.rms_error_rad
    ):
        return None
    confidence = "" if b.period_confidence is None else f", confidence {b.period_confidence:.3f}"
    return Message(
        f"the given period, {given.period_:.6g} s, fits {a.rms_error_rad:.3g} rad RMS; pdmp's own "
        f"estimate, {own.period_:.6g} s{confidence}, fits {b.rms_error_rad:.3g} rad RMS "
        f"({a.rms_error_rad / max(b.rms_error_rad, 1e-300):.3g}x better): the period is likely "
        f"wrong; drop {option('period')} or give "
        f"{option('period', float(f'{own.period_:.6g}'))}"
    )


MIN_CHECKPOINT_S = 0.01
"""Shortest --checkpoint: a checkpoint refits every row so far."""


def _fit_online(
    demo: str,
    fit_and_write,
    *,
    checkpoint: float | None,
    output_path: str | None,
    columns: str | None,
    drop_invalid: bool,
    msg_type: str | None = None,
) -> None:
    """Fit on CSV rows as they arrive: at every checkpoint of data time, and at the end."""
    import hashlib
    from dataclasses import replace

    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.trajectory import trajectory_from_samples
    from pdmp_cli.io.linestream import iter_snapshots
    from pdmp_cli.io.tabular import display_name, reading, stdin_bytes

    if checkpoint is not None and output_path in (None, "-"):
        raise typer.BadParameter(
            "--checkpoint writes a model file: give -o MODEL", param_hint="--checkpoint"
        )
    if checkpoint is not None and not MIN_CHECKPOINT_S <= checkpoint <= 1e9:
        raise typer.BadParameter(
            f"expected {MIN_CHECKPOINT_S:g} to 1e9 seconds of data (each checkpoint refits "
            f"every row so far), got {checkpoint}",
            param_hint="--checkpoint",
        )
    name = display_name(demo)
    with reading(name):
        stream = stdin_bytes() if demo == "-" else open(demo, "rb")
    with stream:
        notes: list = []
        snaps = iter_snapshots(
            stream, name, checkpoint_s=checkpoint, columns=columns, msg_type=msg_type, notes=notes
        )
        for snap in snaps:
            for note in notes:
                output.info(note)
            notes.clear()
            try:
                traj = trajectory_from_samples(
                    snap.t, snap.q_wxyz, drop_invalid=drop_invalid, row_offset=snap.lines
                )
                digest = hashlib.sha256(snap.t.tobytes() + snap.q_wxyz.tobytes()).hexdigest()
                fit_and_write(replace(traj, source=name, sha256=digest))
            except InputError as exc:
                if snap.final:
                    raise (
                        exc if str(exc).startswith(name) else exc.prefixed(f"{name}: ")
                    ) from None
                output.info(exc, prefix=f"checkpoint at {len(snap.t)} rows skipped: ")


def _mixed_columns(path: str) -> tuple[list[str], list[str]]:
    """Matrix-entry and quaternion column names of a CSV's header (empty for other inputs)."""
    from pdmp_cli.cli.readers import first_line, may_name_matrix_entries

    line = first_line(path)
    if not may_name_matrix_entries(line):
        return [], []  # no matrix entry: the orientation path imports nothing more
    from pdmp_cli.io.spd_table import matrix_and_quaternion_columns

    return matrix_and_quaternion_columns(line)


def _fit_spd(
    demos: list[str],
    settings: dict,
    *,
    method: str,
    options,
    output_path: str | None,
    read: dict,
    online: bool,
) -> None:
    """``pdmp fit --method spd``: an SPD profile CSV (``t,k11,k12,...``) to a model file."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io import model_json
    from pdmp_cli.io.spd_table import read_spd

    why = "an SPD profile is read from a CSV file (t,k11,k12,...)"
    refuse_recording_options(read, why)
    for flag, given in (
        ("--online", online),
        ("--columns", read.get("columns") is not None),
        ("--msg-type", read.get("msg_type") is not None),
    ):
        if given:
            raise typer.BadParameter(f"does not apply to --method spd ({why})", param_hint=flag)
    profiles, notes = [], []
    for path in demos:
        matrix, quaternion = _mixed_columns(path)
        if matrix and quaternion:
            output.info(
                f"{path}: fitting the matrix columns ({', '.join(matrix)}) alone; its "
                f"orientation columns ({', '.join(quaternion)}) are not part of an spd model "
                "(without --method spd the orientation model carries the profile)"
            )
        profile, more = read_spd(
            path, drop_invalid=read.get("drop_invalid", False), time_unit=read.get("time_unit")
        )
        profiles.append(profile)
        notes.extend(more)
    if len(profiles) > 1:
        _refuse_oscillator_for_several(options)
    from pdmp_cli.api import fit

    try:
        estimator = fit(
            profiles[0] if len(profiles) == 1 else profiles,
            method=method,
            options=options,
            **settings,
        )
    except InputError as exc:
        if len(profiles) > 1:
            raise
        raise exc.prefixed(f"{profiles[0].source}: ") from None
    report = estimator.fit_report_
    try:
        model = model_json.model_from_fit(estimator)
    except InputError as exc:
        raise (exc.prefixed(f"{profiles[0].source}: ") if len(profiles) == 1 else exc) from None
    output.emit(model_json.dumps(model).encode(), output_path)
    for note in [*notes, *report.notes]:
        output.info(note)
    n = estimator.mean_.shape[0]
    where = f" -> {output_path}" if output_path not in (None, "-") else ""
    output.info(
        f"fitted {method} model{where}: {n} x {n} matrices, period {estimator.period_:.6g} s, "
        f"{report.samples} samples, {report.cycles} cycle(s), N={estimator.hp_['n_basis']}, "
        f"training error (affine-invariant) max {report.max_error_rad:.3g}, "
        f"rms {report.rms_error_rad:.3g}"
    )
    from pdmp_cli.core.dmp.diagnostics import profile_warning

    warning = profile_warning(report.rms_error_rad, estimator.spread_, carried=False)
    if warning is not None:
        output.info(warning, prefix="warning: ")
