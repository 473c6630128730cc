"""``pdmp generate``: a model in, a reproduction CSV out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import (
    DEFAULT_DISTRO,
    Output,
    RosDistroOption,
    paragraphs,
    parse_floats,
    parse_quaternion,
    schema_options,
    with_options,
)
from pdmp_cli.cli.ros2_in import Domain, check_topic
from pdmp_cli.core.methods import MATRIX
from pdmp_cli.core.options import AMPLITUDE, CYCLES, DURATION, FREQUENCY_SCALE, RATE, REPLAY_PERIOD
from pdmp_cli.core.schema import Param

MIN_BYTES_PER_ROW = 60
"""Fewest bytes a generated row takes in any output format (for the free-space check)."""

SPD_BYTES_PER_COLUMN = 8
"""Fewest bytes a column of a generated SPD row takes (a comma and at least 7 characters)."""

GENERATE_OPTIONS = (
    CYCLES,
    DURATION,
    RATE,
    FREQUENCY_SCALE,
    REPLAY_PERIOD,
    AMPLITUDE,
    Param(
        "stamp_start",
        "float",
        None,
        "Stamp of the first sample of a stamped output (recording, TUM), Unix seconds.",
        "--stamp-start",
        lo=0.0,
        hi=4.1024448e9,
        auto="now for a recording, 0 for TUM",
    ),
)

HELP = paragraphs(
    """Reproduce the learned cycle: CSV t,qw,qx,qy,qz,wx,wy,wz (and x,y,z of a pose model) on
stdout (or -o).

t is seconds from phase 0; w is the world-frame angular velocity in rad/s. Defaults: one cycle
at the demonstration's rate, starting at the model's phase-0 state. A start orientation away
from the cycle converges to it.

Examples:

  pdmp generate model.json --cycles 10 | pdmp check -

  pdmp generate model.json --duration 30 --rate 500 --start 1,0,0,0 -o out.csv

  pdmp generate model.json --frequency-scale 1.5 --amplitude 0.8 --goal 0,1,0,0 --cycles 10

  pdmp generate model.json --cycles 20 -o replay.mcap --topic /ee_target --frame-id base_link
"""
)


Model = Annotated[str, typer.Argument(help="Model JSON, or - for stdin.", metavar="MODEL")]
Goal = Annotated[
    str | None,
    typer.Option(
        help="Move the cycle: QP goal / RMP centre to this orientation.", metavar="W,X,Y,Z"
    ),
]


Topic = Annotated[
    str,
    typer.Option(
        help="Topic of an exported recording (.mcap, .bag, folder/).", callback=check_topic
    ),
]
FrameId = Annotated[str, typer.Option(help="frame_id of the exported or published PoseStamped.")]
Ros2Out = Annotated[
    str | None,
    typer.Option(
        "--ros2-out",
        help="Publish the rollout live as geometry_msgs/msg/PoseStamped on this ROS 2 topic, "
        "each at its time (needs the ros2 extra; ROS_DOMAIN_ID and ROS_LOCALHOST_ONLY apply).",
        metavar="TOPIC",
        callback=check_topic,
    ),
]
Starts = Annotated[
    str | None,
    typer.Option(
        help="CSV of start orientations (qw,qx,qy,qz [,x,y,z]): one rollout each, "
        "with a rollout column.",
        metavar="STARTS.csv",
    ),
]
StartPosition = Annotated[
    str | None, typer.Option(help="Start position x,y,z of a pose model (m).", metavar="X,Y,Z")
]
Start = Annotated[
    str | None,
    typer.Option(
        help="Start orientation w,x,y,z (default: the cycle's phase-0 state).", metavar="W,X,Y,Z"
    ),
]
Realtime = Annotated[
    bool,
    typer.Option(
        "--realtime",
        help="Write each row to stdout at its own time from the first (flushed): a "
        "controller reads it live. Late rows are counted in the summary, never skipped.",
    ),
]


@with_options(schema_options(GENERATE_OPTIONS, "request"))
def generate_command(
    model: Model,
    output_path: Output = None,
    goal: Goal = None,
    topic: Topic = "/pdmp/pose",
    frame_id: FrameId = "world",
    ros_distro: RosDistroOption = DEFAULT_DISTRO,
    starts: Starts = None,
    start_position: StartPosition = None,
    start: Start = None,
    realtime: Realtime = False,
    ros2_out: Ros2Out = None,
    domain: Domain = None,
    *,
    request: dict,
) -> None:
    import numpy as np

    from pdmp_cli.api import load_model
    from pdmp_cli.io.tabular import display_name

    cycles, duration, rate = (request.get(k) for k in ("cycles", "duration", "rate"))
    frequency_scale, period = request.get("frequency_scale"), request.get("period")
    for a, b, flags in ((cycles, duration, "--cycles/--duration"),
                        (frequency_scale, period, "--frequency-scale/--period")):  # fmt: skip
        if a is not None and b is not None:
            one, other = flags.split("/")
            raise typer.BadParameter(f"give {one} or {other}, not both", param_hint=other)
    goal_q = None if goal is None else np.array(parse_quaternion(goal, "--goal"))
    start_p = None
    if start_position is not None:
        start_p = np.array(parse_floats(start_position, 3, "--start-position"))
    output.refuse_overwrite(output_path, model, starts)
    writer = output.writer_for(output_path)
    _refuse_paced_misuse(realtime, ros2_out, output_path, starts)
    if domain is not None and ros2_out is None:
        raise typer.BadParameter("applies to --ros2-out", param_hint="--domain")
    name = display_name(model)
    est = load_model(model)
    if est.kind == MATRIX:
        _refuse_for_a_profile(writer, goal=goal, starts=starts, start_position=start_position,
                              realtime=realtime, ros2_out=ros2_out)  # fmt: skip
        _generate_spd(est, request, start, output_path)
        return
    if getattr(est, "stiffness_", None) is not None and (writer.name != "csv" or starts):
        where = "--starts rollouts" if starts else f"a {writer.name} file"
        output.info(
            f"{name} carries a stiffness profile; {where} has no place for it, so it is not "
            "written (write one rollout as CSV for the k.. and l.. columns)"
        )
    start_q = None if start is None else np.array(parse_quaternion(start, "--start"))
    scale = est.period_ / period if period is not None else (frequency_scale or 1.0)
    n, dt = est.samples_for(cycles=cycles, duration=duration, rate=rate, frequency_scale=scale)
    output.refuse_if_it_cannot_fit(output_path, n * MIN_BYTES_PER_ROW)
    replay = _Replay(est, n, dt, scale, est.rate_hz_ if rate is None else rate)
    amplitude = request.get("amplitude")
    amplitude = 1.0 if amplitude is None else amplitude
    if starts is not None:
        _refuse_with_starts(writer, start, start_position)
        _generate_many(replay, starts, amplitude, goal_q, output_path)
        return
    state = dict(start=start_q, amplitude=amplitude, goal=goal_q, start_position=start_p)
    if ros2_out is not None:
        from pdmp_cli.cli.ros2_out import publish

        publish(replay, state, ros2_out, frame_id, domain, request.get("stamp_start"))
        return
    _generate_one(
        replay,
        writer,
        state,
        output_path,
        realtime=realtime,
        export=dict(
            topic=topic,
            frame_id=frame_id,
            stamp_start_s=request.get("stamp_start"),
            ros_distro=ros_distro.value,
        ),
    )


def _refuse_with_starts(writer, start, start_position) -> None:
    """``--starts`` gives every start and writes one CSV."""
    if start is not None or start_position is not None or writer.name != "csv":
        raise typer.BadParameter(
            "give --starts or --start/--start-position, not both"
            if writer.name == "csv"
            else "many rollouts are written as CSV",
            param_hint="--starts",
        )


def _refuse_paced_misuse(realtime: bool, ros2_out, output_path, starts) -> None:
    """``--realtime`` paces one rollout on stdout, ``--ros2-out`` publishes one: neither
    writes a file or several rollouts."""
    paced = (realtime, "--realtime", "paces one rollout's rows on stdout")
    published = (ros2_out is not None, "--ros2-out", "publishes one rollout")
    for given, flag, what in (paced, published):
        if given and (output_path not in (None, "-") or starts is not None):
            raise typer.BadParameter(f"{what}; drop -o/--starts", param_hint=flag)
    if realtime and ros2_out is not None:
        raise typer.BadParameter("publishes each row at its time already", param_hint="--realtime")


def cycles_text(cycles: float) -> str:
    """``"1 cycle"``, ``"2.5 cycles"`` (4 significant digits)."""
    text = f"{cycles:.4g}"
    return f"{text} cycle" + ("" if text == "1" else "s")


@dataclass(frozen=True)
class _Replay:
    """What a rollout request resolved to: the model, ``n`` samples ``dt`` s apart, the
    frequency scale, and the output rate (Hz) for the summary."""

    est: Any
    n: int
    dt: float
    scale: float
    rate_hz: float

    def summary(self, what: str) -> str:
        played = self.est.period_ / self.scale
        return (
            f"{what} ({cycles_text(self.n / self.rate_hz / played)} of {played:.6g} s at "
            f"{self.rate_hz:.6g} Hz, {self.est.method}"
        )


def _refuse_for_a_profile(writer, **given) -> None:
    """An SPD model replays matrices: the options of an orientation replay are refused."""
    for key, value in given.items():
        if value:
            flag = "--" + key.replace("_", "-")
            raise typer.BadParameter("does not apply to an SPD model", param_hint=flag)
    if writer.name != "csv":
        raise typer.BadParameter(
            "an SPD profile is written as CSV (t,k11,k12,...,l1..ln)", param_hint="-o"
        )


def _generate_many(
    replay: _Replay, starts: str, amplitude: float, goal_q, output_path: str | None
) -> None:
    """One rollout per start of a starts file, as one CSV with a rollout column."""
    from pdmp_cli.io.tabular import read_starts, rollouts_csv_bytes

    est = replay.est
    starts_q, starts_p = read_starts(starts)
    if starts_p is not None and getattr(est, "position_", None) is None:
        raise typer.BadParameter(
            "the starts have positions but the model has none", param_hint="--starts"
        )
    rolls = est.rollout_many(
        starts_q,
        n_samples=replay.n,
        dt=replay.dt,
        starts_p=starts_p,
        frequency_scale=replay.scale,
        amplitude=amplitude,
        goal=goal_q,
    )
    output.emit(rollouts_csv_bytes(rolls), output_path)
    output.info(replay.summary(f"generated {len(rolls)} rollouts of {replay.n} steps") + ")")


def _generate_one(
    replay: _Replay, writer, state: dict, output_path: str | None, *, realtime: bool, export: dict
) -> None:
    """One rollout, streamed in pieces to the writer of ``output_path`` (or paced on stdout),
    its norm deviation tracked; every refusal comes before any output."""
    import itertools
    from collections.abc import Iterator

    import numpy as np

    from pdmp_cli.core.dmp.rollout import Rollout
    from pdmp_cli.io.export import write_trajectory

    est, n, dt = replay.est, replay.n, replay.dt
    progress = output.Progress("generating")
    # Text streams piece by piece (memory stays bounded for any length); a recording is one piece.
    pieces = est.rollout_stream(
        chunk_samples=(1 << 17) if writer.streams else n,
        n_samples=n,
        dt=dt,
        frequency_scale=replay.scale,
        progress=progress,
        **state,
    )
    if writer.streams and n > 1 << 17:
        pieces = output.prefetched(pieces)
    try:
        first = next(pieces)  # every refusal happens here, before any output
        if state["start_position"] is not None and first.p_xyz is None:
            raise typer.BadParameter(
                "the model has no position (fit a demonstration with x,y,z)",
                param_hint="--start-position",
            )
        norm_dev = 0.0

        def checked() -> Iterator[Rollout]:
            nonlocal norm_dev
            for roll in itertools.chain([first], pieces):
                deviation = np.max(np.abs(np.linalg.norm(roll.q_wxyz, axis=1) - 1.0))
                norm_dev = max(norm_dev, float(deviation))
                yield roll

        if realtime:
            paced = output.write_paced(_rows(checked(), writer.load()), dt)
        else:
            write_trajectory(checked(), output_path, emit_chunks=output.emit_chunks, **export)
    finally:
        progress.close()
    if realtime:
        output.info(
            f"paced {paced['rows'] - 1} row(s) at {1 / dt:.6g} Hz: lateness median "
            f"{paced['median_ms']:.3g} ms, p99 {paced['p99_ms']:.3g} ms, max "
            f"{paced['max_ms']:.3g} ms; {paced['late']} row(s) later than one step"
        )
    played = est.period_ / replay.scale
    output.info(
        replay.summary(f"generated {n} steps")
        + f", {est.substeps_for(dt, played)} substep(s)), max | |q| - 1 | = {norm_dev:.2g}"
    )


def _rows(pieces, encode):
    """``(t, line)`` for each row of the text encoding of ``pieces`` (the header with the first
    row's time)."""
    first = True
    for piece in pieces:
        lines = encode(piece, first=first).splitlines(keepends=True)
        if first:
            yield float(piece.t_s[0]), lines.pop(0)
            first = False
        yield from zip(piece.t_s.tolist(), lines, strict=True)


def _generate_spd(est, request: dict, start: str | None, output_path: str | None) -> None:
    """``pdmp generate`` of an SPD model: ``t``, the upper triangle and the eigenvalues."""
    import itertools

    import numpy as np

    from pdmp_cli.core.methods.spd import from_upper, mandel_size
    from pdmp_cli.io.spd_table import spd_csv_piece

    cycles, duration, rate = (request.get(k) for k in ("cycles", "duration", "rate"))
    frequency_scale, period = request.get("frequency_scale"), request.get("period")
    amplitude = request.get("amplitude")
    scale = est.period_ / period if period is not None else (frequency_scale or 1.0)
    n, dt = est.samples_for(cycles=cycles, duration=duration, rate=rate, frequency_scale=scale)
    size = est.mean_.shape[0]
    start_k = None
    if start is not None:
        start_k = from_upper(parse_floats(start, mandel_size(size), "--start"), size)
    columns = 1 + mandel_size(size) + size  # t, the upper triangle, the eigenvalues
    output.refuse_if_it_cannot_fit(output_path, n * columns * SPD_BYTES_PER_COLUMN)
    progress = output.Progress("generating")
    pieces = est.rollout_stream(
        n_samples=n,
        dt=dt,
        frequency_scale=scale,
        amplitude=1.0 if amplitude is None else amplitude,
        start=start_k,
        progress=progress,
    )
    if n > 1 << 16:  # more than one piece: the next one is integrated while this one is written
        pieces = output.prefetched(pieces)
    worst = {"min": np.inf, "cond": 0.0, "asym": 0.0}
    try:
        first = next(pieces)  # every refusal happens here, before any output
        digits = int(max(14 - np.floor(np.log10(np.max(np.abs(first.k)))), 0))

        def chunks():
            for i, piece in enumerate(itertools.chain([first], pieces)):
                lam = piece.eigenvalues
                worst["min"] = min(worst["min"], float(np.min(lam[:, 0])))
                worst["cond"] = max(worst["cond"], float(np.max(lam[:, -1] / lam[:, 0])))
                yield spd_csv_piece(piece, first=i == 0, digits=digits)

        output.emit_chunks(chunks(), output_path)
    finally:
        progress.close()
    output.info(
        f"generated {n} steps ({cycles_text(n * dt * scale / est.period_)} of "
        f"{est.period_ / scale:.6g} s at {1 / dt:.6g} Hz, spd {size} x {size}), smallest "
        f"eigenvalue {worst['min']:.6g}, largest condition number {worst['cond']:.4g}"
    )
