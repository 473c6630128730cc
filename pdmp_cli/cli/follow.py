"""``pdmp follow``: a model driven by a live rhythm, one output row per input row."""

from __future__ import annotations

from dataclasses import replace
from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.follow_io import (
    _always,
    _bursts,
    _csv_line,
    _csv_rows,
    _is_stream,
    _never,
    _paced,
    _reads_as_rows,
    _recording_rows,
    _with_header,
    _write_collected,
)
from pdmp_cli.cli.follow_loop import Stats, follow_rows
from pdmp_cli.cli.options import (
    DEFAULT_DISTRO,
    READ_OPTIONS,
    Output,
    RosDistroOption,
    paragraphs,
    refuse_recording_options,
    schema_options,
    with_options,
)
from pdmp_cli.cli.ros2_in import ROS2_IN_OPTIONS, check_topic
from pdmp_cli.cli.ros2_out import published, publisher_of
from pdmp_cli.core.methods import METHODS, ORIENTATION
from pdmp_cli.core.options import FIT_OPTIONS, OSCILLATOR_OPTIONS
from pdmp_cli.core.schema import Param

ON_STOP = ("hold", "continue")
"""``--on-stop``'s choices: :data:`pdmp_cli.core.online.tuning.ON_STOP` (kept here so that
``--help`` loads no numerical library; a test holds the two equal)."""

FOLLOW_OPTIONS = (
    Param(
        "lead",
        "float",
        0.0,
        "Output the state this many seconds ahead (delay compensation), at most one period.",
        "--lead",
        lo=0.0,
        hi=1e4,
        metavar="S",
    ),
    Param(
        "on_stop",
        "choice",
        "hold",
        "When the input is still for half a period: hold (the output comes to rest) or "
        "continue (it keeps the last rhythm).",
        "--on-stop",
        choices=ON_STOP,
    ),
)


def _with_learn(p: Param, **changes) -> Param:
    """A parameter of ``--learn``, its help saying so."""
    changes.setdefault("help", f"With --learn: {p.help[0].lower()}{p.help[1:]}")
    return replace(p, **changes)


LEARN_OPTIONS = (
    _with_learn(  # --method: the methods learned row by row
        FIT_OPTIONS[0],
        choices=("rmp", "qp"),
        help="With --learn: formulation: "
        + "; ".join(f"{m.name} ({m.summary})" for m in METHODS.values() if m.name in ("rmp", "qp"))
        + ".",
    ),
    _with_learn(
        next(p for p in OSCILLATOR_OPTIONS if p.name == "period"),
        auto="estimated from the first cycles",
    ),
    *(_with_learn(p) for p in OSCILLATOR_OPTIONS if p.name != "period"),
    _with_learn(METHODS["rmp"].param("n_basis")),
    _with_learn(
        METHODS["rmp"].param("forgetting"),
        help="With --learn: forgetting factor lambda per 1/200 of the rhythm's period (1: none).",
    ),
    Param(
        "checkpoint",
        "float",
        None,
        "With --learn: write --save-model every this many seconds of data (atomically).",
        "--checkpoint",
        lo=0.0,
        hi=1e9,
        lo_open=True,
        auto="only at the end",
        metavar="S",
    ),
)
"""What ``--learn`` takes: the method, the starting period, the oscillator's gains, the kernels,
the forgetting factor."""

LEARN_FLAGS = {p.name: p.flag for p in LEARN_OPTIONS}


HELP = paragraphs(
    """Follow a live rhythm: the model's cycle is played in step with the input, continuously,
whatever arrives.

INPUT (default -, stdin) is a stream of CSV rows t,qw,qx,qy,qz (header first, read by the file
reader's rules: header units such as t_ms, two-row headers, --time-unit; rows may arrive one at a
time through a pipe), or any recording pdmp reads, replayed as if live (--realtime: at its own
time stamps). Each input row gives one output row, flushed at once:
t,phase,frequency_hz,qw,qx,qy,qz,wx,wy,wz,locked (+ x,y,z for a pose model), t seconds from the
first row, phase the model's phase being played (rad, 0 to 2 pi), frequency_hz the rate it is
played at (0 at rest), w the world angular velocity (rad/s), locked 1 while the output is in step
with an input that matches the model. The summary on stderr gives when lock was gained and lost.

How: the input's last cycle is matched with the model's own cycle (16 times a cycle, over 1/4 to 4
times the model's frequency); the played phase follows the match at a bounded, slewed rate (never a
jump), and the DMP is stepped in phase along it (unit quaternions by construction). The first row
is the input, blended to the model's cycle over half a period. When the input is still for half a
period, the output comes to rest (--on-stop hold) or keeps the last rhythm (--on-stop continue).

With --learn there is no model: the adaptive oscillator (K, M, eta) runs on the input from --period
(by default the period a fit would estimate, found in the first cycles: the output of those rows
comes at once when it is found, within 120 s of input, or the input is refused); the cycle is
learned as a function of its phase and the weights by recursive least squares with forgetting
(lambda per 1/200 of a period, at any input rate), sample by sample (the paper's online learning).
The output rows are the model as learned so far, never faster than the learned cycle or the input
(locked is 0 on every row: there is no fitted model to be in step with).
--save-model writes the learned model (at the end, or every --checkpoint seconds of data).

Examples:

  my_imu_node | pdmp follow model.json - > commands.csv

  pdmp follow model.json walk.bag --topic /imu/data --lead 0.05 -o followed.csv

  pdmp follow model.json demo.csv --realtime --on-stop continue | my_controller

  my_imu_node | pdmp follow --learn --period 1.2 --save-model learned.json > out.csv

  pdmp follow --learn walk.csv --save-model learned.json -o out.csv
"""
)


ModelArg = Annotated[
    str | None, typer.Argument(help="Model JSON (none with --learn).", metavar="MODEL")
]
Source = Annotated[
    str,
    typer.Argument(help="Live CSV rows on stdin (-), or a recording to replay.", metavar="INPUT"),
]
Realtime = Annotated[
    bool, typer.Option("--realtime", help="Replay a recording at the pace of its time stamps.")
]
Learn = Annotated[
    bool, typer.Option("--learn", help="No model: learn one from the input as it comes.")
]
Ros2Out = Annotated[
    str | None,
    typer.Option(
        "--ros2-out",
        help="Publish each output row as geometry_msgs/msg/PoseStamped on this ROS 2 topic, "
        "stamped with its input's time plus --lead (the CSV then goes only to -o).",
        metavar="TOPIC",
        callback=check_topic,
    ),
]
FrameId = Annotated[str, typer.Option(help="frame_id of the PoseStamped of --ros2-out.")]
Stall = Annotated[
    float | None,
    typer.Option(
        "--stall",
        help="--ros2-in is stalled after this many seconds without a message it can follow: "
        "its last followed sample is then followed as still input (the output comes to rest, "
        "not locked) until messages return (default: from the publisher's pace, 5 of its mean "
        "intervals and twice its longest recent gap, at least 0.05 s).",
        min=0.001,
        max=3600.0,
        metavar="S",
    ),
]
SaveModel = Annotated[
    str | None,
    typer.Option(help="With --learn: write the learned model here.", metavar="MODEL.json"),
]


@with_options(
    schema_options(FOLLOW_OPTIONS, "settings"),
    schema_options(LEARN_OPTIONS, "learning"),
    READ_OPTIONS,
    ROS2_IN_OPTIONS,
)
def follow_command(
    model: ModelArg = None,
    source: Source = "-",
    output_path: Output = None,
    ros_distro: RosDistroOption = DEFAULT_DISTRO,
    realtime: Realtime = False,
    learn: Learn = False,
    save_model: SaveModel = None,
    ros2_out: Ros2Out = None,
    frame_id: FrameId = "world",
    stall: Stall = None,
    *,
    read: dict,
    settings: dict,
    learning: dict,
    ros2: dict,
) -> None:
    import itertools

    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.tabular import display_name

    if learn and model is not None and source == "-" and ros2["topic"] is None:
        model, source = None, model  # the one positional is the input
    _check_options(model, learn, settings, learning, save_model)
    csv_wanted = output_path is not None or ros2_out is None
    output_path = None if output.is_stdout(output_path) else output_path
    _check_save_model(save_model, output_path)
    live = source == "-"
    _check_live(read, realtime, ros2, live=live, stall=stall, learn=learn)
    _check_ros2_out(ros2, ros2_out, frame_id)
    output.refuse_overwrite(output_path, model, None if live else source)
    output.refuse_overwrite(save_model, None if live else source)
    writer = output.writer_for(output_path)
    follower, est, period_of = _follower_and_period(learn, learning, model, settings)
    publisher = None if ros2_out is None else publisher_of(ros2_out, frame_id, ros2["domain"])
    if ros2["topic"] is not None:
        rows, waiting, live_topic = _ros2_rows(ros2, read, hold=not learn, stall=stall)
        read = {**read, "drop_invalid": True}  # a bad message is skipped, counted and named
    else:
        rows, waiting = _input_rows(source, read, live=live, realtime=realtime)
        live_topic = None
    pose = est is not None and est.position_ is not None
    header = _header(pose, None if est is None else est.stiffness_, writer, model)
    stats = Stats(named=live_topic is not None)
    states = follow_rows(follower, rows, stats, period_of, drop_invalid=read["drop_invalid"])
    if learn and save_model is not None:
        states = _checkpointed(states, follower, save_model, learning.get("checkpoint"))
    first = next(states, None)  # refusals of the input come before any output
    if first is None:
        name = display_name(source) if live_topic is None else ros2["topic"]
        raise InputError(f"{name}: no rows to follow")
    states = itertools.chain([first], states)
    if publisher is not None:
        states = published(states, publisher, live_topic, settings.get("lead", 0.0))
    if not csv_wanted:
        output.drain(states)
    elif writer.name == "csv":
        lines = (_csv_line(s) for s in states)
        output.emit_chunks(_bursts(_with_header(header, lines), waiting), output_path)
    else:
        _write_collected(states, output_path, pose, ros_distro.value)
    dropped = f", {stats.dropped} bad row(s) dropped" if stats.dropped else ""
    if live_topic is not None:
        output.info(f"read {live_topic.summary()}")
    gaps = f", {stats.gaps} gap(s) longer than a period" if stats.gaps else ""
    if learn:
        _learned(follower, stats, save_model, f"{dropped}{gaps}")
        return
    slow = follower.rate_problem()
    if slow is not None:
        raise InputError(f"{display_name(source)}: {slow}; the rows were followed, never locked")
    output.info(
        f"followed {stats.rows} row(s){dropped}{gaps}: {_lock_summary(follower, stats)}; the "
        f"rhythm at the end {1 / follower.rhythm_period_s:.6g} Hz, played at "
        f"{follower.frequency_hz:.6g} Hz (the model's {1 / est.period_:.6g} Hz)"
    )


def _check_options(
    model: str | None, learn: bool, settings: dict, learning: dict, save_model: str | None
) -> None:
    """A model, or --learn and its options: never both, never the other's options."""
    if learn:
        if model is not None:
            raise typer.BadParameter(
                "--learn learns the model: give only INPUT", param_hint="MODEL"
            )
        for key, flag in (("lead", "--lead"), ("on_stop", "--on-stop")):
            if key in settings:
                raise typer.BadParameter(
                    "applies to a fitted model, not to --learn", param_hint=flag
                )
        if learning.get("m", 10) < 1:
            raise typer.BadParameter(
                "--learn needs at least one harmonic (M >= 1)", param_hint="--m"
            )
    else:
        if model is None:
            raise typer.BadParameter(
                "give a model file, or --learn to learn one", param_hint="MODEL"
            )
        given = next((LEARN_FLAGS[key] for key in learning), None)
        if given is not None or save_model is not None:
            raise typer.BadParameter("applies with --learn", param_hint=given or "--save-model")
    if learning.get("checkpoint") is not None and save_model is None:
        raise typer.BadParameter("writes --save-model: give it", param_hint="--checkpoint")


def _learner(learning: dict):
    """The online learner of ``--learn``: at ``--period``, or finding the period first."""
    from pdmp_cli.core.online.learn import OnlineLearner
    from pdmp_cli.core.online.period_first import PeriodFirstLearner

    hyper = {key: learning[key] for key in ("n_basis", "forgetting") if key in learning}
    gains = {key: learning[key] for key in ("k", "m", "eta") if key in learning}
    method = learning.get("method", "rmp")
    if learning.get("period") is None:
        return PeriodFirstLearner(method, on_found=_announce_period, **gains, **hyper)
    return OnlineLearner(learning["period"], method, **gains, **hyper)


def _follower_of(model: str, settings: dict):
    """The follower of a model file (through :func:`pdmp_cli.load_model`) and its estimator;
    a model of a kind with no motion, or a bad --lead, is refused."""
    from pdmp_cli.api import load_model
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.online.follow import Follower
    from pdmp_cli.io.tabular import display_name

    name = display_name(model)
    est = load_model(model)
    if est.kind != ORIENTATION:
        raise InputError(
            f"{name}: an {est.method} model is a stiffness profile without a motion, so there is "
            "no rhythm to follow; fit the motion with its stiffness columns (one CSV, no "
            f"--method {est.method}) and follow that model"
        )
    lead = settings.get("lead", 0.0)
    on_stop = getattr(settings.get("on_stop"), "value", settings.get("on_stop")) or "hold"
    try:
        return Follower(est, lead_s=lead, on_stop=on_stop), est
    except InputError as exc:
        if not str(exc).startswith("lead: "):
            raise exc.prefixed(f"{name}: ") from None
        raise typer.BadParameter(str(exc).removeprefix("lead: "), param_hint="--lead") from None


def _check_ros2_out(ros2: dict, ros2_out: str | None, frame_id: str) -> None:
    """``--ros2-out`` on a topic of its own; its options only with it."""
    from pdmp_cli.io.ros2 import dds_topic

    if ros2_out is None:
        if frame_id != "world":
            raise typer.BadParameter("names the frame of --ros2-out", param_hint="--frame-id")
        if ros2["domain"] is not None and ros2["topic"] is None:
            raise typer.BadParameter("applies to --ros2-in and --ros2-out", param_hint="--domain")
        return
    if ros2["topic"] is not None and dds_topic(ros2["topic"]) == dds_topic(ros2_out):
        raise typer.BadParameter(
            "is --ros2-in: follow would read its own output; publish on another topic",
            param_hint="--ros2-out",
        )


def _follower_and_period(learn: bool, learning: dict, model: str | None, settings: dict):
    """The follower (of the model, or the learner of ``--learn``), the model's estimator (None
    when learning) and the function giving the rhythm's period now."""
    if learn:
        follower = _learner(learning)
        period_of = lambda: (  # noqa: E731  (no period, no gap, while one is looked for)
            follower.learned_period_s
            if getattr(follower, "learner", True) is not None
            else float("inf")
        )
        return follower, None, period_of
    follower, est = _follower_of(model, settings)
    return follower, est, lambda: follower.rhythm_period_s


def _check_live(read: dict, realtime: bool, ros2: dict, *, live: bool, stall, learn) -> None:
    """What a live input (rows on stdin, a ROS 2 topic) cannot honour."""
    from pdmp_cli.cli.ros2_in import refuse_with_topic, refuse_without_topic

    refuse_without_topic(ros2)
    if stall is not None and (ros2["topic"] is None or learn):
        why = "--learn learns from messages only, holding no rows" if learn else "--ros2-in"
        raise typer.BadParameter(f"applies to a model followed from {why}", param_hint="--stall")
    if learn and ros2["topic"] is not None and not live:
        raise typer.BadParameter(
            "--learn learns the model: give no MODEL with --ros2-in", param_hint="MODEL"
        )
    if ros2["topic"] is not None:
        refuse_with_topic(read, source_given=not live)
        if read.get("drop_invalid"):
            raise typer.BadParameter(
                "follow skips every message of --ros2-in it cannot follow, naming and counting "
                "them", param_hint="--drop-invalid",
            )  # fmt: skip
    elif live:
        refuse_recording_options(
            read, "applies to a recording file; a live stream on stdin is CSV rows"
        )
    else:
        return
    if realtime:
        what = "messages of --ros2-in are" if ros2["topic"] is not None else "rows on stdin are"
        raise typer.BadParameter(
            f"paces a recording's rows; {what} followed as they arrive",
            param_hint="--realtime",
        )


def _ros2_rows(ros2: dict, read: dict, *, hold: bool, stall: float | None):
    """The rows of ``--ros2-in``, the predicate of a wait, and the rows' reader."""
    from pdmp_cli.cli.ros2_in import LiveRows, open_topic

    live, msgtype = open_topic(ros2, read)
    rows = LiveRows(live, msgtype, read, hold=hold, stall_s=stall)
    return iter(rows), rows.waiting, rows


def _input_rows(source: str, read: dict, *, live: bool, realtime: bool):
    """The input's rows and the predicate of a wait for more: CSV rows (a pipe, a text file)
    or a recording's messages, paced at their stamps with ``--realtime``."""
    if live or _is_stream(source) or _reads_as_rows(source, read):
        rows, waiting = _csv_rows(source, read)
        return (_paced(rows), _never) if realtime else (rows, waiting)
    rows = _recording_rows(source, read)
    return (_paced(rows), _never) if realtime else (rows, _always)


def _header(pose: bool, carried, writer, model: str | None) -> str:
    """The output's CSV header: the follower's columns, a pose model's position, a carried
    stiffness profile's entries and eigenvalues (announced as left out of other formats)."""
    header = "t,phase,frequency_hz,qw,qx,qy,qz,wx,wy,wz,locked" + (",x,y,z" if pose else "")
    if carried is not None:
        n = carried.mean_.shape[0]
        header += "".join(f",k{i + 1}{j + 1}" for i in range(n) for j in range(i, n))
        header += "".join(f",l{i + 1}" for i in range(n))
        if writer.name != "csv":
            output.info(
                f"{model} carries a stiffness profile; a {writer.name} file has no place for "
                "it, so it is not written (write CSV for the k.. and l.. columns)"
            )
    return header


def _learned(follower, stats: Stats, save_model: str | None, extra: str) -> None:
    """The end of ``--learn``: the summary, the model saved, or refused when the rhythm was
    not learned (the output far from the input against the input's own spread)."""
    from pdmp_cli.core.errors import InputError

    failed = follower.recent_error_rad > LEARN_WARN * follower.spread_rad
    summary = (
        f"learned from {stats.rows} row(s){extra}: period "
        f"{follower.learned_period_s:.6g} s, the output {follower.recent_error_rad:.3g} rad "
        "RMS from the input over the last period"
    )
    why = (
        f"the output is {follower.recent_error_rad:.3g} rad RMS from the input, against the "
        f"input's own spread of {follower.spread_rad:.3g} rad: this rhythm was not learned "
        "(more cycles, --period nearer the rhythm's, or the default --k and --eta)"
    )
    if failed and save_model is not None:
        output.info(summary)
        kept = " (its last checkpoint is kept)" if save_model in output.FILES_WRITTEN else ""
        raise InputError(f"{why}; the model is not saved to {save_model}{kept}")
    saved = ""
    if save_model is not None:
        _save(follower, save_model)
        saved = f"; model -> {save_model}"
    output.info(summary + saved)
    if failed:
        output.info(why, prefix="warning: ")


def _lock_summary(follower, stats) -> str:
    """When lock was gained and lost, and for what share of the rows it held."""
    if follower.first_locked_s is None:
        return (
            "never locked (the input did not match the model's cycle at a steady frequency, or "
            "too few cycles)"
        )
    share = follower.locked_rows / max(stats.rows, 1)
    spans = follower.lock_spans
    text = (
        f"locked {100 * share:.3g} % of the rows in {spans} span(s), first gained at t = "
        f"{follower.first_locked_s:.6g} s"
    )
    if follower.locked:
        return text + f", held from t = {follower.locked_since_s:.6g} s to the end"
    return text + f", last lost at t = {follower.last_unlocked_s:.6g} s (not locked at the end)"


def _check_save_model(path: str | None, output_path: str | None) -> None:
    """Refuse a --save-model path that could not be written, before the first row is read."""
    import os

    if path is None:
        return
    hint = "--save-model"
    if path.endswith(("/", os.sep)) or os.path.isdir(path):
        raise typer.BadParameter(
            f"{path!r} is a folder; give a file name MODEL.json", param_hint=hint
        )
    if not path.lower().endswith(".json"):
        raise typer.BadParameter(
            f"expected a file name ending in .json, got {path!r}", param_hint=hint
        )
    if output_path not in (None, "-") and os.path.abspath(path) == os.path.abspath(output_path):
        raise typer.BadParameter(
            f"{path!r} is also -o: give the model its own file", param_hint=hint
        )
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise typer.BadParameter(f"folder {folder!r} does not exist", param_hint=hint)
    import tempfile

    try:  # creating a file says more than the permission bits (root, read-only mounts)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".pdmp-check-"):
            pass
    except OSError as exc:
        raise typer.BadParameter(
            f"cannot write in folder {folder!r}: {exc.strerror}", param_hint=hint
        ) from None


def _announce_period(found, rows: int) -> None:
    output.info(
        f"estimated period {found.period_s:.6g} s from the first {rows} rows ({found.cycles:.1f} "
        f"cycles, confidence {found.confidence:.3f}); their output rows follow at once; pass "
        "--period to start from yours"
    )


def _save(learner, path: str) -> None:
    from pdmp_cli.api import save_model

    save_model(learner.model(), path)
    output.wrote(path)


def _checkpointed(states, learner, path: str, every: float | None):
    """The states, writing the learned model every ``every`` seconds of data (a gap counts
    once, not as every checkpoint it spans)."""
    import math

    next_at = None
    for state in states:
        if every is not None:
            if next_at is None:
                next_at = state.t_s + every
            elif state.t_s >= next_at:
                from pdmp_cli.core.errors import InputError

                try:
                    _save(learner, path)
                except InputError as exc:  # nothing to save yet: the run goes on
                    output.info(exc, prefix=f"checkpoint at t = {state.t_s:.6g} s skipped: ")
                next_at += every * (1 + math.floor((state.t_s - next_at) / every))
        yield state


LEARN_WARN = 0.5
"""--learn warns when its output is farther than this share of the input's spread from the input."""
