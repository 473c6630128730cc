"""Live ROS 2 input of ``pdmp follow`` and ``pdmp fit``: the options, and a topic's messages
as the rows follow reads from a file (the same row protocol, decoded by the recording code)."""

from __future__ import annotations

import math
import time
from collections import deque
from contextlib import contextmanager
from enum import Enum
from itertools import pairwise
from typing import Annotated

import typer

from pdmp_cli.cli import output
from pdmp_cli.cli.options import OptionGroup, keyword_option

TF = "tf2_msgs/msg/TFMessage"

STALL_INTERVALS = 5
"""A topic is stalled after this many of its mean intervals without a message followed..."""
STALL_MIN_S = 0.05
"""...and at least this long."""
WAIT_NOTE_S = 2.0
"""Before the first message, a note after this long says what is awaited."""
CLOCK_SPAN_S = 2.0
CLOCK_MESSAGES = 2048
"""The publisher's pace is read from the messages of the last CLOCK_SPAN_S seconds (at most
CLOCK_MESSAGES of them)."""
MIN_PACE_S = 0.2
"""Arrival time the last messages followed must span before their pace is trusted (a stall,
a stamp too far ahead of its arrival)."""
MAX_STEP_NS = 60_000_000_000
"""How far (ns) a stamp may run ahead of the last one followed before the publisher's pace is
known."""
MAX_NOTES = 10
"""Stalls announced one by one; later ones are only counted."""


class Qos(str, Enum):
    best_effort = "best-effort"
    reliable = "reliable"


def check_topic(param: typer.CallbackParam, value: str | None) -> str | None:
    """A ROS topic name, checked where it is given (the callback of every topic option)."""
    if value is None:
        return None
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.ros2 import dds_topic

    try:
        dds_topic(value)
    except InputError as exc:
        raise typer.BadParameter(str(exc).partition(": ")[2], param_hint=param.opts[0]) from None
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


ROS2_IN_OPTIONS = OptionGroup(
    "ros2",
    (
        keyword_option("ros2_in", Ros2In, None),
        keyword_option("qos", QosOption, None),
        keyword_option("depth", Depth, None),
        keyword_option("domain", Domain, None),
    ),
    lambda v: {"topic": v["ros2_in"], "qos": v["qos"], "depth": v["depth"], "domain": v["domain"]},
)
"""``--ros2-in`` and how it is read, received as ``ros2`` (``qos`` and ``depth`` None where
not given)."""


def refuse_without_topic(ros2: dict) -> None:
    """``--qos`` and ``--depth`` read ``--ros2-in``: a usage error without it."""
    if ros2["topic"] is None:
        for key, flag in (("qos", "--qos"), ("depth", "--depth")):
            if ros2[key] is not None:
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
    from pdmp_cli.io.ros2_topic import DEFAULT_READ_DEPTH, LiveTopic, discover
    from pdmp_cli.io.rostext import normalise_msgtype

    topic, reliable = ros2["topic"], ros2["qos"] is Qos.reliable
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
        if not found.reliable and reliable:
            output.info(
                f"{topic}: a publisher offers best effort, which a --qos reliable reader does "
                "not match; --qos best-effort reads it"
            )
    _check_type(msgtype, read, usage=False, topic=topic)
    depth = ros2["depth"] or DEFAULT_READ_DEPTH
    live = LiveTopic(topic, msgtype, domain=ros2["domain"], reliable=reliable, depth=depth)
    return live, msgtype


@contextmanager
def ending_signals():
    """Within: Ctrl-C and SIGTERM end a live input instead of the run (a second one stops the
    run at once); the list holds the signals that came."""
    import signal

    asked: list[int] = []
    handlers: dict = {}

    def ask(signum: int, frame) -> None:
        if asked:  # a second one: stop now, as without this (a write may be blocked)
            raise interrupted(signum)
        asked.append(signum)

    for sig in (signal.SIGINT, signal.SIGTERM):
        handlers[sig] = signal.signal(sig, ask)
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

    With ``hold``, a topic with no message followed for ``stall_s`` seconds (default: from
    the publisher's pace, :class:`_Clock`) gives rows of its last followed sample, one per mean
    interval, with the problem :data:`~pdmp_cli.cli.follow_io.ABSENT` (the follower's
    still-input rule brings its output to rest and says it is not locked). A message stamped
    further ahead than its arrival allows waits for the next; one stamped before the rows given
    is yielded for the row checks to name.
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
        self.messages = self.stalls = self.held = 0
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

        clock = _Clock()
        last_t = last_real = None  # ns: the last row given; the last message followed
        last_q = None
        pending = None  # a row stamped far ahead of its arrival, until the next says
        begun = good_at = time.monotonic()  # when the last followed message was taken
        next_held = 0.0
        stalled = waited_note = back_note = False
        while True:
            if asked and not self.queue:  # the messages already taken are followed first
                self.stopped_by = signal_name(asked[0])
                if self.origin_ns is None:
                    raise interrupted(asked[0])
                if pending is not None:
                    yield self._jumped(pending, "the input ended before a message confirmed it")
                self._note(f"{self.stopped_by}: the input ends here")
                return
            stall_s, step = clock.stall(self.stall_s)
            now = time.monotonic()
            silent = not self.queue and now - good_at >= stall_s
            if self.hold and last_q is not None and stall_s and silent:
                if now >= next_held:
                    waited = now - good_at
                    if not stalled:
                        stalled = True
                        self.stalls += 1
                        self._stall_note(waited)
                    # Held rows advance at the publisher's stamp rate, the stall time behind
                    # the silence: a message stamped as it is sent, after it, comes later.
                    t = last_real + max(1, round((waited - stall_s) * clock.scale * 1e9))
                    next_held = now + step
                    if t > last_t:
                        self.held += 1
                        last_t = t
                        yield (f"{self.live.topic}: no message followed for {waited:.3g} s", t,
                               last_q, ABSENT)  # fmt: skip
                    continue
            if not self.queue:
                if last_q is None and now - begun > WAIT_NOTE_S * (1 + waited_note):
                    waited_note += 1
                    self._waiting_note(first=waited_note == 1)
                due = next_held if stalled else (good_at + stall_s if stall_s else now + 0.2)
                batch = self.live.take(min(max(due - now, 0.001), 0.2))
                if batch:
                    self._decode(batch, time.monotonic())
                continue
            where, t, q, problem, arrival = self.queue.popleft()
            if problem is not None or not _followable(q):
                yield where, t, q, problem
                continue
            if pending is not None:
                if 0 < t - pending[1] <= clock.slack(arrival - pending[4]):
                    # It goes on from the row ahead: the publisher's clock moved on.
                    last_t = last_real = None
                    clock.restart()
                    t_p, q_p = pending[1], pending[2]
                    yield pending[0], t_p, q_p, None
                    last_t = last_real = t_p
                else:
                    yield self._jumped(pending, f"the next, {where.rsplit(': ', 1)[-1]}, is not")
                pending = None
            if last_t is not None and t <= last_t:
                if not back_note:
                    back_note = True
                    self._note(
                        f"{where.rsplit(': ', 1)[-1]} is stamped {(last_t - t) * 1e-9:.6g} s "
                        "before the rows already followed (a publisher restarted, a clock set "
                        "back?): such messages are not followed; start pdmp again to follow them"
                    )
                yield where, t, q, None  # the row checks name it
                continue
            if last_real is not None and t - last_real > clock.slack(arrival - good_at):
                pending = (where, t, q, None, arrival)  # far ahead of its arrival: wait
                continue
            clock.add(arrival, t)
            if self.origin_ns is None:
                self.origin_ns = t
            last_t = last_real = t
            last_q = q
            quiet, good_at = arrival - good_at, arrival
            if stalled:
                stalled = False
                if self.stalls <= MAX_NOTES:
                    self._note(f"messages followed again, after {quiet:.3g} s")
            yield where, t, q, None

    def _jumped(self, row, why: str):
        """A row held as far ahead, given with its problem (for the row checks to name)."""
        return (row[0], row[1], row[2], f"its stamp jumps ahead of its arrival and {why}")

    def _stall_note(self, waited: float) -> None:
        if self.stalls > MAX_NOTES:
            return
        more = " (further stalls are only counted)" if self.stalls == MAX_NOTES else ""
        self._note(
            f"no message followed for {waited:.3g} s (publisher stalled, gone or sending what "
            "cannot be followed): its last sample is followed as still input, the output "
            f"coming to rest, not locked, until messages return{more}"
        )

    def _waiting_note(self, *, first: bool) -> None:
        if self.live.publishers() == 0:
            self._refuse_other_type()
        if not first:
            return
        if self.messages:
            frames = f" (frames seen: {', '.join(sorted(self.frames))})" if self.frames else ""
            self._note(f"{self.messages} message(s), none followed yet{frames}; waiting")
            return
        matched = self.live.publishers()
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
        if found is not None and not found.reliable and self.live.reliable:
            raise InputError(
                f"{self.live.topic}: its publishers offer best effort, which a --qos reliable "
                "reader never matches: --qos best-effort reads them"
            )

    def _note(self, text: str) -> None:
        output.info(f"{self.live.topic}: {text}")

    def _decode(self, batch: list[tuple[int, bytes]], arrival: float) -> None:
        from pdmp_cli.io.messages import decode_poses, decode_transforms

        self._arrival = arrival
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
        self.queue.append((where, t, tuple(float(x) for x in q), None, self._arrival))

    def _bad(self, where: str, problem: str) -> None:
        """A message that gives no row: passed on with its problem, which the row checks name
        and count as they do a bad row's."""
        self.queue.append((where, math.nan, None, problem, self._arrival))

    def summary(self) -> str:
        parts = [f"{self.messages} message(s) of {self.live.topic} ({self.msgtype})"]
        for count, what in ((self.stalls, "stall(s)"),
                            (self.held, "row(s) held while stalled"),
                            (self.live.lost(), "lost in transport (DDS)")):  # fmt: skip
            if count:
                parts.append(f"{count} {what}")
        return ", ".join(parts)


class _Clock:
    """The publisher's pace, from the last messages followed (their arrival, monotonic
    seconds, and stamps, ns): the ratio of stamp time to arrival time (``scale``; 1 for a
    publisher stamping with the clock it sends by), when its silence is a stall, and how far a
    stamp may run ahead of its arrival."""

    def __init__(self) -> None:
        self.window: deque[tuple[float, int]] = deque(maxlen=CLOCK_MESSAGES)
        self.restart()

    def restart(self) -> None:
        self.window.clear()
        self.scale, self.mean_s, self.max_gap_s, self.median_ns = 1.0, 0.02, 0.0, 0
        self._computed_at = -math.inf

    def add(self, arrival: float, stamp: int) -> None:
        w = self.window
        w.append((arrival, stamp))
        while len(w) > 3 and w[-1][0] - w[1][0] > CLOCK_SPAN_S:
            w.popleft()
        n = len(w)
        # The figures are refreshed every 1/20 s of arrivals (a window of thousands of
        # messages at kHz rates), at every message while the window is short.
        if n < 2 or (n > 64 and arrival - self._computed_at < 0.05):
            return
        self._computed_at = arrival
        span = w[-1][0] - w[0][0]
        self.mean_s = span / (n - 1)
        self.max_gap_s = max(b[0] - a[0] for a, b in pairwise(w))
        steps = sorted(b[1] - a[1] for a, b in pairwise(w))
        self.median_ns = steps[len(steps) // 2]
        if span >= MIN_PACE_S:
            self.scale = min(max((w[-1][1] - w[0][1]) * 1e-9 / span, 0.01), 100.0)

    def stall(self, given: float | None) -> tuple[float, float]:
        """(seconds of silence that make a stall, 0 while there is no pace to be late
        against; seconds between held rows)."""
        step = min(max(self.mean_s, 0.001), 0.2)
        if given:
            return given, step
        if len(self.window) < 3 or self.window[-1][0] - self.window[0][0] < MIN_PACE_S:
            return 0.0, step  # no pace yet (a first burst arrives at once)
        return max(STALL_INTERVALS * self.mean_s, 2 * self.max_gap_s, STALL_MIN_S), step

    def slack(self, arrival_gap_s: float) -> float:
        """How far (ns) a stamp may be ahead of the last one, ``arrival_gap_s`` after it."""
        if len(self.window) < 3 or self.window[-1][0] - self.window[0][0] < MIN_PACE_S:
            return MAX_STEP_NS
        expected = arrival_gap_s * self.scale * 1e9
        return 2 * expected + max(20 * self.median_ns, 0.1e9 * self.scale)


def interrupted(signum: int) -> KeyboardInterrupt:
    """Ctrl-C or SIGTERM before anything was followed: the run is interrupted, as any."""
    exc = KeyboardInterrupt()
    exc.signum = signum  # type: ignore[attr-defined]
    return exc


def _followable(q) -> bool:
    """Whether a quaternion is one the follower takes (finite, unit norm within its
    tolerance)."""
    import math

    from pdmp_cli.core.online.tuning import NORM_TOLERANCE

    norm = math.sqrt(sum(v * v for v in q))
    return math.isfinite(norm) and abs(norm - 1.0) <= NORM_TOLERANCE
