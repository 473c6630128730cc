"""Reading a live ROS 2 topic: the publishers DDS discovery knows of, and a subscription that
hands out each message as the bytes a rosbag2 file stores (CDR with its encapsulation header),
so that a live topic and a bag are decoded by the same code (:mod:`pdmp_cli.io.recordings`).

A reader is best effort by default: it matches reliable and best-effort publishers alike (a
sensor driver's ``SensorDataQoS`` as well as ROS 2's default), as ``ros2 topic echo`` does;
``reliable`` asks reliable publishers to resend what was lost and matches only them. Times are
int64 nanoseconds; quaternions ``w, x, y, z``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from pdmp_cli.core.errors import InputError
from pdmp_cli.io import ros2

__all__ = ["DEFAULT_READ_DEPTH", "LiveTopic", "Publication", "discover", "publications"]

DEFAULT_READ_DEPTH = 1000
"""Messages a reader keeps until they are taken: a burst of this many waits whole."""

MAX_READ_DEPTH = 1_000_000


@dataclass
class Publication:
    """One topic's publishers as discovery reports them: the ROS 2 topic and message type,
    how many publishers (participants) offer it, and whether all of them offer reliable QoS."""

    topic: str
    msgtype: str
    reliable: bool = True
    participants: set = field(default_factory=set)

    @property
    def publishers(self) -> int:
        return len(self.participants)


def publications(domain: int | None, wait_s: float) -> dict[str, Publication]:
    """Every ROS 2 topic someone publishes in ``domain``, after listening ``wait_s`` seconds
    to discovery: ``{topic: Publication}``, sorted by topic."""
    found: dict[str, Publication] = {}
    for endpoint in _endpoints(domain, wait_s, lambda _: False):
        _add(found, endpoint)
    return dict(sorted(found.items()))


def discover(topic: str, domain: int | None, wait_s: float | None) -> Publication | None:
    """The publishers of one ROS 2 topic, waiting up to ``wait_s`` seconds (None: until one
    appears) for the first; None when none appeared."""
    wanted = ros2.dds_topic(topic)
    found: dict[str, Publication] = {}
    for endpoint in _endpoints(domain, wait_s, lambda e: e.topic_name == wanted):
        if endpoint.topic_name == wanted:
            _add(found, endpoint)
    return next(iter(found.values()), None)


def _add(found: dict[str, Publication], endpoint: Any) -> None:
    from cyclonedds.core import Policy

    name = endpoint.topic_name
    if not name.startswith("rt/"):
        return  # not a ROS 2 topic (rq/, rr/ services, ros_discovery_info, DDS applications)
    pub = found.setdefault(name[2:], Publication(name[2:], ros2.ros_type(endpoint.type_name)))
    pub.participants.add(endpoint.participant_key)
    reliability = endpoint.qos[Policy.Reliability] if endpoint.qos is not None else None
    if not isinstance(reliability, Policy.Reliability.Reliable):
        pub.reliable = False


def _endpoints(domain: int | None, wait_s: float | None, done):
    """The publications discovery reports, for ``wait_s`` seconds or until ``done(one)``."""
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
    from cyclonedds.core import ReadCondition, SampleState, WaitSet
    from cyclonedds.util import duration

    dp = ros2.participant(domain)
    reader = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    condition = ReadCondition(reader, SampleState.NotRead)
    waitset = WaitSet(dp)
    waitset.attach(condition)
    end = None if wait_s is None else time.monotonic() + wait_s
    try:
        while True:
            for endpoint in reader.take(N=256, condition=condition):
                if getattr(endpoint, "topic_name", None) is None:
                    continue  # a publication that went away
                yield endpoint
                if done(endpoint):
                    return
            left = 0.2 if end is None else end - time.monotonic()
            if left <= 0:
                return
            waitset.wait(duration(seconds=min(left, 0.2)))
    finally:
        waitset.detach(condition)


class LiveTopic:
    """A subscription to ``topic`` of ``msgtype`` (``geometry_msgs/msg/PoseStamped``, ...).

    ``take`` returns the messages received since the last call, waiting up to a timeout for
    the first: ``(source ns, bytes)`` each, the time the publisher wrote it (its DDS source
    timestamp) and the bytes, CDR with the encapsulation header.
    """

    def __init__(
        self,
        topic: str,
        msgtype: str,
        *,
        domain: int | None = None,
        reliable: bool = False,
        depth: int = DEFAULT_READ_DEPTH,
    ) -> None:
        ros2.require()
        from cyclonedds.core import ReadCondition, SampleState, WaitSet
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        if not 1 <= depth <= MAX_READ_DEPTH:
            raise InputError(f"depth: expected 1 to {MAX_READ_DEPTH} messages, got {depth}")
        self.topic, self.msgtype, self.domain, self.reliable = topic, msgtype, domain, reliable
        dp = ros2.participant(domain)
        self._topic = Topic(dp, ros2.dds_topic(topic), ros2.idl_type(msgtype))
        qos = ros2.endpoint_qos(msgtype, reliable=reliable, depth=depth, reader=True)
        self._reader = DataReader(dp, self._topic, qos=qos)
        self._condition = ReadCondition(self._reader, SampleState.Any)
        self._waitset = WaitSet(dp)
        self._waitset.attach(self._condition)
        self._take = _raw_take()

    def take(self, timeout_s: float) -> list[tuple[int, bytes]]:
        """The messages that arrived, waiting up to ``timeout_s`` seconds for one."""
        from cyclonedds.util import duration

        batch = self._take(self._reader)
        if not batch and timeout_s > 0:
            self._waitset.wait(duration(microseconds=max(1, round(timeout_s * 1e6))))
            batch = self._take(self._reader)
        return batch

    def publishers(self) -> int:
        """How many publishers this subscription has matched."""
        return len(self._reader.get_matched_publications())

    def lost(self) -> int:
        """Messages DDS knows this subscription lost: sequence gaps, and (best effort) messages
        that came while ``depth`` others waited to be taken."""
        lost = int(self._reader.get_sample_lost_status().total_count)
        if self.reliable:
            return lost  # a reliable publisher resends what was rejected for want of room
        return lost + int(self._reader.get_sample_rejected_status().total_count)


def _raw_take():
    """A function taking every waiting message's source time and serialised bytes from a
    reader: Cyclone's own take without its deserialisation (the bytes are what a rosbag2 file
    stores), or, where that is not available, the public take and the sample serialised again
    (the same bytes, a test holds it)."""
    from cyclonedds.core import InstanceState, SampleState, ViewState

    mask = SampleState.Any | ViewState.Any | InstanceState.Any
    try:
        from cyclonedds._clayer import ddspy_take
    except ImportError:  # pragma: no cover - a Cyclone release without it
        return lambda reader: [
            (s.sample_info.source_timestamp, s.serialize()) for s in reader.take(N=1024)
        ]

    def take(reader: Any) -> list[tuple[int, bytes]]:
        got = ddspy_take(reader._ref, mask, 1024)
        if isinstance(got, int):
            raise InputError(f"cannot take messages from DDS (return code {got})")
        return [(int(info.source_timestamp), bytes(data)) for data, info in got if info.valid_data]

    return take
