"""Live ROS 2 without a ROS install: DDS topics through Eclipse Cyclone DDS (``cyclonedds``, the
``ros2`` extra), the message types derived from rosbags' typestore.

A ROS 2 topic ``/ee_pose`` is the DDS topic ``rt/ee_pose``; a message type
``geometry_msgs/msg/PoseStamped`` is the DDS type ``geometry_msgs::msg::dds_::PoseStamped_``,
its payload CDR, byte for byte what rosbags' ``serialize_cdr`` makes (a test holds it).
:func:`idl_type` builds the DDS type of any message type rosbags knows from its field
definitions: no layout is written here by hand.

ROS 2's conventions apply: ``ROS_DOMAIN_ID`` chooses the domain (``domain`` overrides it);
``ROS_LOCALHOST_ONLY=1`` or ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` keep discovery and data
on the loopback interface (:func:`loopback_config`), as ROS 2's own Cyclone DDS middleware
does, unless ``CYCLONEDDS_URI`` already configures Cyclone DDS. A writer offers ROS 2's default
profile (reliable, keep last 10, volatile); every endpoint announces its type's hash in its user
data (``typehash=RIHS01_...;``), as ROS 2 Iron and later do.

Quaternions are ``w, x, y, z`` here and ``x, y, z, w`` in the messages; times are int64
nanoseconds.
"""

from __future__ import annotations

import dataclasses
import os
import re
import types
from functools import cache
from typing import TYPE_CHECKING, Any

from pdmp_cli.core.errors import InputError, PdmpError

if TYPE_CHECKING:
    import numpy as np

__all__ = [
    "EXTRA",
    "MissingExtra",
    "PosePublisher",
    "dds_topic",
    "domain_id",
    "idl_type",
    "loopback_config",
    "participant",
    "pose_message",
    "require",
    "ros_type",
    "type_hash",
]

EXTRA = "pip install 'pdmp[ros2]'"
"""What installs the live ROS 2 support."""

DEFAULT_DEPTH = 10
"""History depth of ROS 2's default QoS profile."""

MAX_DOMAIN_ID = 232
"""Largest DDS domain id ROS 2 allows."""

_TOPIC = re.compile(r"^/?[A-Za-z_~{][A-Za-z0-9_/{}~]*$")


class MissingExtra(PdmpError):
    """A ROS 2 option was given without ``cyclonedds`` installed."""


def require() -> Any:
    """The ``cyclonedds`` package, or :class:`MissingExtra` naming the extra to install."""
    try:
        import cyclonedds.domain
    except ImportError:
        raise MissingExtra(
            f"live ROS 2 needs Eclipse Cyclone DDS: {EXTRA} (or pip install cyclonedds)"
        ) from None
    import cyclonedds

    return cyclonedds


def loopback_config() -> str:
    """Cyclone DDS configuration that keeps every packet on this machine: the ``lo``
    interface, no multicast, ``127.0.0.1`` the only peer (unicast discovery)."""
    return (
        '<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface name="lo"/>'
        "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><Peers>"
        '<Peer Address="127.0.0.1"/></Peers><ParticipantIndex>auto</ParticipantIndex>'
        "<MaxAutoParticipantIndex>100</MaxAutoParticipantIndex></Discovery></Domain></CycloneDDS>"
    )


def _localhost_only() -> bool:
    return (
        os.environ.get("ROS_LOCALHOST_ONLY") == "1"
        or os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").upper() == "LOCALHOST"
    )


def domain_id(domain: int | None) -> int:
    """The DDS domain: ``domain``, else ``ROS_DOMAIN_ID``, else 0 (each in 0..232)."""
    if domain is None:
        text = os.environ.get("ROS_DOMAIN_ID", "").strip()
        if not text:
            return 0
        if not text.isdigit() or int(text) > MAX_DOMAIN_ID:
            raise InputError(
                f"ROS_DOMAIN_ID: expected an integer in [0, {MAX_DOMAIN_ID}], got {text!r}"
            )
        return int(text)
    if not 0 <= domain <= MAX_DOMAIN_ID:
        raise InputError(f"domain: expected an integer in [0, {MAX_DOMAIN_ID}], got {domain}")
    return domain


def participant(domain: int | None) -> Any:
    """The process's DDS participant in ``domain`` (:func:`domain_id`), one per domain, on the
    loopback interface where ROS 2's variables ask for it."""
    require()
    if _localhost_only() and "CYCLONEDDS_URI" not in os.environ:
        os.environ["CYCLONEDDS_URI"] = loopback_config()
    return _participant(domain_id(domain))


@cache
def _participant(domain: int) -> Any:
    from cyclonedds.domain import DomainParticipant

    return DomainParticipant(domain)


def dds_topic(topic: str) -> str:
    """The DDS topic of a ROS 2 topic name (``/ee_pose`` -> ``rt/ee_pose``)."""
    if not _TOPIC.match(topic) or "//" in topic or topic.endswith("/"):
        raise InputError(
            f"topic: expected a ROS 2 topic name such as /pdmp/target (letters, digits, _ and "
            f"/), got {topic!r:.80}"
        )
    return "rt" + (topic if topic.startswith("/") else "/" + topic)


def ros_type(dds_type: str) -> str:
    """The ROS 2 message type of a DDS type name (``geometry_msgs::msg::dds_::PoseStamped_`` ->
    ``geometry_msgs/msg/PoseStamped``); other names unchanged."""
    parts = dds_type.split("::")
    if len(parts) == 4 and parts[2] == "dds_" and parts[3].endswith("_"):
        return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"
    return dds_type


@cache
def type_hash(msgtype: str) -> str:
    """The type hash ROS 2 Iron and later announce for a message type (``RIHS01_`` and 64 hex
    digits, REP 2011), from rosbags' definitions."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE).hash_rihs01(msgtype)


def endpoint_qos(msgtype: str, *, reliable: bool, depth: int, reader: bool = False) -> Any:
    """The QoS of a ROS 2 endpoint: reliable (waiting for a full history as long as it takes,
    as ROS 2 does) or best effort, volatile, the type hash in user data. A writer keeps the
    last ``depth`` messages; a reader keeps all up to ``depth`` not yet taken, so that a
    message it has no room for is counted (DDS's sample-rejected status) or, from a reliable
    writer, waited for, never silently overwritten."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    history = (
        (Policy.History.KeepAll, Policy.ResourceLimits(depth, -1, depth))
        if reader
        else (Policy.History.KeepLast(depth),)
    )
    return Qos(
        Policy.Reliability.Reliable(duration(infinite=True))
        if reliable
        else Policy.Reliability.BestEffort,
        *history,
        Policy.Durability.Volatile,
        Policy.Userdata(f"typehash={type_hash(msgtype)};".encode()),
    )


@cache
def idl_type(msgtype: str) -> type:
    """The Cyclone DDS type of a ROS 2 message type (``geometry_msgs/msg/PoseStamped``), built
    from rosbags' field definitions (ROS 2 Humble's typestore), nested types included."""
    require()
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    if msgtype not in store.fielddefs:
        raise InputError(f"msg_type: {msgtype!r} is not a ROS 2 message type rosbags knows")
    _, fields = store.fielddefs[msgtype]
    annotations = {name: _field_type(kind, arg) for name, (kind, arg) in fields}
    package, sub, name = msgtype.split("/")
    from cyclonedds.idl import IdlStruct

    def body(ns: dict[str, Any]) -> None:
        ns["__annotations__"] = annotations
        ns["__module__"] = __name__

    cls = types.new_class(
        f"{name}_", (IdlStruct,), {"typename": f"{package}::{sub}::dds_::{name}_"}, body
    )
    return dataclasses.dataclass(cls)


def _field_type(kind: Any, arg: Any) -> Any:
    """The DDS annotation of one field of a rosbags field definition."""
    import cyclonedds.idl.types as t
    from rosbags.typesys.store import Nodetype

    if kind == Nodetype.BASE:  # rosbags' base names are Cyclone's, but for bool and string
        return {"bool": bool, "string": str}.get(arg[0]) or getattr(t, arg[0])
    if kind == Nodetype.NAME:
        return idl_type(arg)
    (inner_kind, inner_arg), size = arg
    inner = _field_type(inner_kind, inner_arg)
    if kind == Nodetype.ARRAY:
        return t.array[inner, size]
    return t.sequence[inner, size] if size else t.sequence[inner]


def pose_message(
    stamp_ns: int, frame_id: str, q_wxyz: np.ndarray, p_xyz: np.ndarray | None = None
) -> Any:
    """A ``geometry_msgs/msg/PoseStamped`` of one sample (position zero when None)."""
    stamped = idl_type("geometry_msgs/msg/PoseStamped")
    header, time_, pose = (
        idl_type(n)
        for n in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time", "geometry_msgs/msg/Pose")
    )
    point, quaternion = (
        idl_type(n) for n in ("geometry_msgs/msg/Point", "geometry_msgs/msg/Quaternion")
    )
    w, x, y, z = (float(v) for v in q_wxyz)
    px, py, pz = (0.0, 0.0, 0.0) if p_xyz is None else (float(v) for v in p_xyz)
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return stamped(
        header=header(stamp=time_(sec=sec, nanosec=nanosec), frame_id=frame_id),
        pose=pose(position=point(x=px, y=py, z=pz), orientation=quaternion(x=x, y=y, z=z, w=w)),
    )


class PosePublisher:
    """A ROS 2 publisher of ``geometry_msgs/msg/PoseStamped`` on ``topic`` (ROS 2's default
    QoS), in ``domain`` (:func:`domain_id`), localhost-only where ROS 2's variables ask."""

    def __init__(self, topic: str, *, frame_id: str, domain: int | None = None) -> None:
        require()
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic

        msgtype = "geometry_msgs/msg/PoseStamped"
        self.topic, self.frame_id = topic, frame_id
        self._participant = participant(domain)
        self._topic = Topic(self._participant, dds_topic(topic), idl_type(msgtype))
        qos = endpoint_qos(msgtype, reliable=True, depth=DEFAULT_DEPTH)
        self._writer = DataWriter(self._participant, self._topic, qos=qos)

    def publish(self, stamp_ns: int, q_wxyz: np.ndarray, p_xyz: np.ndarray | None = None) -> None:
        self._writer.write(pose_message(stamp_ns, self.frame_id, q_wxyz, p_xyz))

    def matched(self) -> int:
        """How many subscribers this publisher has matched."""
        return len(self._writer.get_matched_subscriptions())
