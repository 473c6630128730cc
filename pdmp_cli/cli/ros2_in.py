"""Live ROS 2 input of ``pdmp follow`` and ``pdmp fit``: the options, and a topic's messages
as the rows follow reads from a file (the same row protocol, decoded by the recording code)."""

from __future__ import annotations

import inspect
import time
from collections import deque
from contextlib import contextmanager
from enum import Enum
from typing import Annotated, Any

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import OptionGroup

TF = "tf2_msgs/msg/TFMessage"

STALL_INTERVALS = 5
"""A topic is stalled after this many of its median intervals without a message..."""
STALL_MIN_S = 0.05
"""...and at least this long."""
WAIT_NOTE_S = 2.0
"""Before the first message, a note after this long says what is awaited."""
MAX_STEP_NS = 60_000_000_000
"""A message further than this after the last one taken does not move the held rows' clock."""
MAX_NOTES = 10
"""Bad messages and stalls announced one by one; later ones are only counted."""


class Qos(str, Enum):
    best_effort = "best-effort"
    reliable = "reliable"


def check_topic(value: str | None) -> str | None:
    if value is None:
        return None
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.ros2 import dds_topic

    try:
        dds_topic(value)
    except InputError as exc:
        raise typer.BadParameter(str(exc).partition(": ")[2]) from None
    return value


Ros2In = Annotated[
    str | None,
    typer.Option(
        "--ros2-in",
        help="Read a live ROS 2 topic (PoseStamped, PoseWithCovarianceStamped, TransformStamped, "
        "QuaternionStamped, Imu, Odometry; TF with --frame): its type from discovery or "
        "--msg-type (needs the ros2 extra; ROS_DOMAIN_ID and ROS_LOCALHOST_ONLY apply).",
        metavar="TOPIC",
        callback=check_topic,
    ),
]
QosOption = Annotated[
    Qos | None,
    typer.Option(
        "--qos",
        help="Reliability of --ros2-in: best-effort (the default) matches every publisher "
        "(sensor drivers' best effort and ROS 2's reliable default); reliable has lost messages "
        "resent, and matches reliable publishers only.",
        show_default=False,
    ),
]
DEFAULT_DEPTH = 1000
Depth = Annotated[
    int | None,
    typer.Option(
        "--depth",
        help="Messages of --ros2-in kept until read (default 1000): a burst this long waits "
        "whole; beyond it a best-effort publisher's messages are lost (and counted), a "
        "reliable one waits.",
        min=1,
        max=1_000_000,
        show_default=False,
    ),
]
Domain = Annotated[
    int | None,
    typer.Option(help="ROS 2 domain id (default: ROS_DOMAIN_ID, else 0).", min=0, max=232),
]


def _param(name: str, annotation: Any, default: Any) -> inspect.Parameter:
    return inspect.Parameter(
        name, inspect.Parameter.KEYWORD_ONLY, annotation=annotation, default=default
    )


ROS2_IN_OPTIONS = OptionGroup(
    "ros2",
    (
        _param("ros2_in", Ros2In, None),
        _param("qos", QosOption, None),
        _param("depth", Depth, None),
        _param("domain", Domain, None),
    ),
    lambda v: {
        "topic": v["ros2_in"],
        "reliable": v["qos"] is Qos.reliable,
        "qos_given": v["qos"] is not None,
        "depth": DEFAULT_DEPTH if v["depth"] is None else v["depth"],
        "depth_given": v["depth"] is not None,
        "domain": v["domain"],
    },
)
"""``--ros2-in`` and how it is read, received as ``ros2``."""


def refuse_without_topic(ros2: dict) -> None:
    """``--qos`` and ``--depth`` read ``--ros2-in``: a usage error without it."""
    if ros2["topic"] is None:
        for key, flag in (("qos_given", "--qos"), ("depth_given", "--depth")):
            if ros2[key]:
                raise typer.BadParameter("reads --ros2-in: give it", param_hint=flag)


def refuse_with_topic(read: dict, source_given: bool) -> None:
    """What a live topic cannot honour: an INPUT besides it, a file's options."""
    if source_given:
        raise typer.BadParameter("give INPUT or --ros2-in, not both", param_hint="--ros2-in")
    for key, flag in (("topic", "--topic"), ("start", "--start"), ("end", "--end"),
                      ("columns", "--columns"), ("time_unit", "--time-unit")):  # fmt: skip
        if read.get(key) is not None:
            raise typer.BadParameter(
                "applies to a file; --ros2-in names the topic", param_hint=flag
            )
    if read.get("format") not in (None, "auto"):
        raise typer.BadParameter("applies to a file, not --ros2-in", param_hint="--format")


def open_topic(ros2: dict, read: dict):
    """The subscription of ``--ros2-in`` and its message type: ``--msg-type``, else the type
    its publishers announce (waiting for the first to appear, with a note after a while)."""
    from pdmp_cli.io import ros2 as dds
    from pdmp_cli.io.ros2_topic import LiveTopic, discover
    from pdmp_cli.io.rostext import normalise_msgtype

    topic = ros2["topic"]
    try:
        dds.require()
    except dds.MissingExtra as exc:
        raise typer.BadParameter(str(exc), param_hint="--ros2-in") from None
    msgtype = None if read.get("msg_type") is None else normalise_msgtype(read["msg_type"])
    if msgtype is not None:
        _check_type(msgtype, read, usage=True)
    if msgtype is None:
        found = discover(topic, ros2["domain"], WAIT_NOTE_S)
        if found is None:
            output.info(
                f"waiting for a publisher on {topic} (domain {dds.domain_id(ros2['domain'])}); "
                "--msg-type TYPE subscribes without waiting"
            )
            found = discover(topic, ros2["domain"], None)
        msgtype = found.msgtype
        if not found.reliable and ros2["reliable"]:
            output.info(
                f"{topic}: a publisher offers best effort, which a --qos reliable reader does "
                "not match; --qos best-effort reads it"
            )
    _check_type(msgtype, read, usage=False, topic=topic)
    live = LiveTopic(
        topic, msgtype, domain=ros2["domain"], reliable=ros2["reliable"], depth=ros2["depth"]
    )
    return live, msgtype


@contextmanager
def ending_signals():
    """Within: Ctrl-C and SIGTERM end a live input instead of the run; the list holds the
    signals that came."""
    import signal

    asked: list[int] = []
    handlers = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        handlers[sig] = signal.signal(sig, lambda signum, _: asked.append(signum))
    try:
        yield asked
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)


def signal_name(signum: int) -> str:
    import signal

    return "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name


def _check_type(msgtype: str, read: dict, *, usage: bool, topic: str = "") -> None:
    """A type pdmp follows, with --frame exactly when it is TF: a usage error for --msg-type,
    the input's error for the type a publisher announces."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.recordings import ORIENTATION_TYPES

    problem = None
    if msgtype not in ORIENTATION_TYPES and msgtype != TF:
        problem = (
            f"message type {msgtype} carries no orientation pdmp reads; it reads PoseStamped, "
            "PoseWithCovarianceStamped, TransformStamped, QuaternionStamped, Imu, Odometry and "
            "TFMessage (with --frame)"
        )
    elif msgtype == TF and read.get("frame") is None:
        problem = f"{TF} is TF: choose a child frame with --frame"
    elif msgtype != TF and read.get("frame") is not None:
        problem = f"--frame chooses a TF frame, and {msgtype} is not TF"
    if problem is None:
        return
    if usage:
        raise typer.BadParameter(problem, param_hint="--msg-type")
    raise InputError(f"{topic}: {problem}")


class LiveRows:
    """The messages of a live topic as follow's rows ``(where, t ns, q, problem)``, the time
    the header stamp (``--time header``) or the DDS source time (``--time log``).

    With ``hold``, a topic silent for ``stall_s`` seconds (default :data:`STALL_INTERVALS`
    of its median intervals, and :data:`STALL_MIN_S`) gives rows of its last sample at the
    time now, one per median interval, with the problem
    :data:`~pdmp_cli.cli.follow_io.ABSENT` (the follower's still-input rule brings its output
    to rest and says it is not locked); a message stamped before the last such row is dropped
    and counted.
    """

    def __init__(
        self, live, msgtype: str, read: dict, *, hold: bool, stall_s: float | None = None
    ) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.live, self.msgtype, self.hold, self.stall_s = live, msgtype, hold, stall_s
        self.header = read.get("time", "header") == "header"
        self.frame = None if read.get("frame") is None else read["frame"].lstrip("/")
        self.parent = None if read.get("parent") is None else read["parent"].lstrip("/")
        store = get_typestore(Stores.ROS2_HUMBLE)
        self._deserialize = lambda data: store.deserialize_cdr(data, msgtype)
        self.queue: deque = deque()
        self.origin_ns: int | None = None
        self.messages = self.bad = self.stalls = self.held = 0
        self.frames: set[str] = set()  # TF child frames seen
        self.stopped_by: str | None = None

    def waiting(self) -> bool:
        return bool(self.queue)

    def __iter__(self):
        """The rows until Ctrl-C or SIGTERM, which end the input (every row taken so far is
        followed and written whole)."""
        with ending_signals() as asked:
            yield from self._rows(asked)

    def _rows(self, asked: list[int]):
        from pdmp_cli.cli.follow_io import ABSENT

        intervals: deque[int] = deque(maxlen=64)
        last_t = last_real = jumped = None  # ns: the last row given; the last row followed
        last_q = None
        begun = good_at = time.monotonic()  # when the last followed message was taken
        next_held = 0.0
        stalled = waited_note = back_note = False
        while True:
            if asked and not self.queue:  # the messages already taken are followed first
                self.stopped_by = signal_name(asked[0])
                self._note(f"{self.stopped_by}: the input ends here")
                return
            median = sorted(intervals)[len(intervals) // 2] * 1e-9 if intervals else 0.02
            stall_s = self.stall_s or max(STALL_INTERVALS * median, STALL_MIN_S)
            # A stall needs a rate to be late against: two intervals, or --stall.
            can_stall = self.hold and last_q is not None and (self.stall_s or len(intervals) > 1)
            now = time.monotonic()
            if can_stall and now - good_at >= stall_s and now >= next_held:
                waited = now - good_at
                if not stalled:
                    stalled = True
                    self.stalls += 1
                    self._stall_note(waited)
                # Held rows trail the silence by half the stall time: a message stamped as it
                # arrives, after the silence, comes after them.
                t = last_real + round((waited - 0.5 * stall_s) * 1e9)
                next_held = now + median
                if t > last_t:
                    self.held += 1
                    last_t = t
                    yield (f"{self.live.topic}: no message followed for {waited:.3g} s", t,
                           last_q, ABSENT)  # fmt: skip
                continue
            if not self.queue:
                if last_q is None and not waited_note and now - begun > WAIT_NOTE_S:
                    waited_note = True
                    self._waiting_note()
                due = (next_held if stalled else good_at + stall_s) if can_stall else now + 0.2
                batch = self.live.take(min(max(due - now, 0.001), 0.2))
                if batch:
                    self._decode(batch)
                continue
            where, t, q, problem = self.queue.popleft()
            if problem is None and _followable(q):
                # What a silence repeats and times from: a row the follower takes (others are
                # yielded for the row checks to name, and change nothing here). A jump ahead
                # is taken once the next message goes on from it; stamps that go back never.
                near = last_t is None or 0 < t - last_t <= MAX_STEP_NS
                if not near and t > last_t and jumped is not None and 0 < t - jumped <= MAX_STEP_NS:
                    near, last_real = True, None
                jumped = t if not near and t > last_t else None
                if not near and t <= last_t and not back_note:
                    back_note = True
                    self._note(
                        f"{where.rsplit(': ', 1)[-1]} is stamped {(last_t - t) * 1e-9:.6g} s "
                        "before the rows already followed (a publisher restarted, a clock set "
                        "back?): such messages are not followed; start pdmp again to follow them"
                    )
                if near:
                    if last_real is not None:
                        intervals.append(t - last_real)
                    if self.origin_ns is None:
                        self.origin_ns = t
                    last_t = last_real = t
                    last_q = q
                    quiet, good_at = time.monotonic() - good_at, time.monotonic()
                    if stalled:
                        stalled = False
                        if self.stalls <= MAX_NOTES:
                            self._note(f"messages followed again, after {quiet:.3g} s")
            yield where, t, q, problem

    def _stall_note(self, waited: float) -> None:
        if self.stalls > MAX_NOTES:
            return
        more = " (further stalls are only counted)" if self.stalls == MAX_NOTES else ""
        self._note(
            f"no message followed for {waited:.3g} s (publisher stalled, gone or sending what "
            "cannot be followed): its last sample is followed as still input, the output "
            f"coming to rest, not locked, until messages return{more}"
        )

    def _waiting_note(self) -> None:
        if self.messages:
            frames = f" (frames seen: {', '.join(sorted(self.frames))})" if self.frames else ""
            self._note(f"{self.messages} message(s), none followed yet{frames}; waiting")
            return
        matched = self.live.publishers()
        if matched == 0:
            self._refuse_other_type()
        self._note(
            f"no message yet after {WAIT_NOTE_S:g} s ({matched} publisher(s) matched); waiting"
        )

    def _refuse_other_type(self) -> None:
        """Refuse a topic whose publishers announce another type than ``--msg-type``'s (they
        never match, and would be waited for in vain)."""
        from pdmp_cli.core.errors import InputError
        from pdmp_cli.io.ros2_topic import discover

        found = discover(self.live.topic, self.live.domain, 0.5)
        if found is not None and found.msgtype != self.msgtype:
            raise InputError(
                f"{self.live.topic}: its publishers send {found.msgtype}, not {self.msgtype}: "
                "give that --msg-type, or none (the type is then read from discovery)"
            )

    def _note(self, text: str) -> None:
        output.info(f"{self.live.topic}: {text}")

    def _decode(self, batch: list[tuple[int, bytes]]) -> None:
        from pdmp_cli.io.messages import decode_poses, decode_transforms

        topic = self.live.topic
        if self.msgtype == TF:
            for got, (source_ns, _) in zip(
                decode_transforms(self.msgtype, batch, self._deserialize), batch, strict=True
            ):
                self.messages += 1
                where = f"{topic}: message {self.messages}"
                if isinstance(got, str):
                    self._bad(where, got)
                    continue
                for e in got:
                    self.frames.add(f"{e.parent}->{e.child}")
                    if e.child != self.frame or (self.parent not in (None, e.parent)):
                        continue
                    if self.parent is None:
                        self.parent = e.parent  # one edge: the first parent seen
                        self._note(f"frame {e.parent}->{e.child} (--parent chooses another)")
                    t = e.header_ns if self.header else source_ns
                    self._row(where, t, e.q_wxyz)
            return
        poses = decode_poses(self.msgtype, [data for _, data in batch], self._deserialize)
        for got, (source_ns, _) in zip(poses, batch, strict=True):
            self.messages += 1
            where = f"{topic}: message {self.messages}"
            if isinstance(got, str):
                self._bad(where, got)
                continue
            frame = got.frame.lstrip("/")
            if self.parent is None:
                self.parent = frame
            elif frame != self.parent:
                self._bad(where, f"header.frame_id {frame!r}, not {self.parent!r} (--parent)")
                continue
            if self.header and got.stamp_ns == 0:
                self._bad(where, "header stamp 0 (an unstamped publisher: --time log reads "
                          "the time it was sent)")  # fmt: skip
                continue
            self._row(where, got.stamp_ns if self.header else source_ns, got.q_wxyz)

    def _row(self, where: str, t: int, q) -> None:
        """A row of a message's quaternion, normalised as a recording's samples are (within
        :data:`~pdmp_cli.core.trajectory.NEAR_UNIT_TOL` of unit norm; others are left for the
        row checks to name)."""
        import numpy as np

        from pdmp_cli.core.trajectory import NEAR_UNIT_TOL

        v = np.asarray([q], dtype=float)
        norms = np.linalg.norm(v, axis=1)
        if np.isfinite(norms[0]) and abs(norms[0] - 1.0) <= NEAR_UNIT_TOL:
            q = (v / norms[:, None])[0]
        self.queue.append((where, t, tuple(float(x) for x in q), None))

    def _bad(self, where: str, problem: str) -> None:
        """A message that gives no row: counted, the first ones named."""
        self.bad += 1
        if self.bad <= MAX_NOTES:
            more = "" if self.bad < MAX_NOTES else " (further bad messages are only counted)"
            output.info(f"{where}: {problem}; skipped{more}")

    def summary(self) -> str:
        parts = [f"{self.messages} message(s) of {self.live.topic} ({self.msgtype})"]
        for count, what in ((self.bad, "bad, skipped"), (self.stalls, "stall(s)"),
                            (self.held, "row(s) held while stalled"),
                            (self.live.lost(), "lost in transport (DDS)")):  # fmt: skip
            if count:
                parts.append(f"{count} {what}")
        return ", ".join(parts)


def _followable(q) -> bool:
    """Whether a quaternion is one the follower takes (finite, unit norm within its
    tolerance)."""
    import math

    from pdmp_cli.core.online.tuning import NORM_TOLERANCE

    norm = math.sqrt(sum(v * v for v in q))
    return math.isfinite(norm) and abs(norm - 1.0) <= NORM_TOLERANCE
