"""Writing orientation streams as real ROS1 bags, ROS2 bags and MCAP files (rosbags and mcap).

Used by the sample-data script, the benchmarks and the tests to make recordings the way ROS
tools do; pdmp's readers then read them back. Quaternions come in as ``w, x, y, z`` and are stored
in ROS order ``x, y, z, w``; stamps are int64 nanoseconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from pdmp_cli.io.formats import DEFAULT_ROS2_DISTRO, ROS2_DISTROS

__all__ = ["Container", "Series", "write_recording"]

Container = Literal["ros1", "sqlite3", "mcap"]


@dataclass(frozen=True)
class Series:
    """Messages for one topic: type, stamps (ns), quaternions (n, 4) w x y z, positions (n, 3)."""

    topic: str
    msgtype: str
    stamp_ns: np.ndarray
    q_wxyz: np.ndarray
    p_xyz: np.ndarray | None = None
    frame_id: str | list[str] = "map"
    child_frame_id: str = "tool"
    log_offset_ns: int = 1_000_000  # log time = stamp + offset (received slightly later)
    callerid: str | None = None  # the publishing node, recorded by ROS1 bags


def _time(ts: Any, ns: int) -> Any:
    return ts.types["builtin_interfaces/msg/Time"](
        sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000)
    )


def _header(ts: Any, ros1: bool, ns: int, frame: str, seq: int) -> Any:
    cls = ts.types["std_msgs/msg/Header"]
    if ros1:
        return cls(seq=seq, stamp=_time(ts, ns), frame_id=frame)
    return cls(stamp=_time(ts, ns), frame_id=frame)


def _message(ts: Any, ros1: bool, s: Series, i: int) -> Any:
    t = ts.types
    frame = s.frame_id[i] if isinstance(s.frame_id, list) else s.frame_id
    hdr = _header(ts, ros1, int(s.stamp_ns[i]), frame, i)
    w, x, y, z = (float(v) for v in s.q_wxyz[i])
    quat = t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)
    p = (0.0, 0.0, 0.0) if s.p_xyz is None else tuple(float(v) for v in s.p_xyz[i])
    point = t["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2])
    pose = t["geometry_msgs/msg/Pose"](position=point, orientation=quat)
    cov36 = np.zeros(36)
    cov9 = np.zeros(9)
    vec = t["geometry_msgs/msg/Vector3"]
    if s.msgtype == "geometry_msgs/msg/PoseStamped":
        return t[s.msgtype](header=hdr, pose=pose)
    if s.msgtype == "geometry_msgs/msg/PoseWithCovarianceStamped":
        pwc = t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov36)
        return t[s.msgtype](header=hdr, pose=pwc)
    if s.msgtype == "geometry_msgs/msg/QuaternionStamped":
        return t[s.msgtype](header=hdr, quaternion=quat)
    if s.msgtype == "geometry_msgs/msg/TransformStamped":
        tr = t["geometry_msgs/msg/Transform"](
            translation=vec(x=p[0], y=p[1], z=p[2]), rotation=quat
        )
        return t[s.msgtype](header=hdr, child_frame_id=s.child_frame_id, transform=tr)
    if s.msgtype == "sensor_msgs/msg/Imu":
        zero = vec(x=0.0, y=0.0, z=0.0)
        return t[s.msgtype](
            header=hdr,
            orientation=quat,
            orientation_covariance=cov9,
            angular_velocity=zero,
            angular_velocity_covariance=cov9,
            linear_acceleration=zero,
            linear_acceleration_covariance=cov9,
        )
    if s.msgtype == "nav_msgs/msg/Odometry":
        pwc = t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov36)
        twist = t["geometry_msgs/msg/Twist"](
            linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)
        )
        twc = t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov36)
        return t[s.msgtype](header=hdr, child_frame_id=s.child_frame_id, pose=pwc, twist=twc)
    if s.msgtype == "tf2_msgs/msg/TFMessage":
        tr = t["geometry_msgs/msg/Transform"](
            translation=vec(x=p[0], y=p[1], z=p[2]), rotation=quat
        )
        stamped = t["geometry_msgs/msg/TransformStamped"](
            header=hdr, child_frame_id=s.child_frame_id, transform=tr
        )
        return t[s.msgtype](transforms=[stamped])
    raise ValueError(f"cannot write {s.msgtype}")


def write_recording(
    path: Path, container: Container, series: list[Series], *, ros_distro: str | None = None
) -> Path:
    """Write ``series`` as a ROS1 bag (``path`` ending .bag), or a rosbag2 folder (sqlite3 or
    mcap storage) in the metadata version ``ros_distro`` reads (:data:`ROS2_DISTROS`; default
    :data:`DEFAULT_ROS2_DISTRO`). Returns the path written."""
    from rosbags.typesys import Stores, get_typestore

    ros1 = container == "ros1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if "tf2_msgs/msg/TFMessage" not in ts.fielddefs:  # rosbags' noetic store lacks tf2_msgs
        from rosbags.typesys import get_types_from_msg

        ts.register(
            get_types_from_msg(
                "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"
            )
        )
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        writer: Any = Writer1(path)
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        plugin = StoragePlugin.MCAP if container == "mcap" else StoragePlugin.SQLITE3
        distro = DEFAULT_ROS2_DISTRO if ros_distro is None else ros_distro
        if distro not in ROS2_DISTROS:
            raise ValueError(
                f"ros_distro: expected one of {', '.join(ROS2_DISTROS)}, got {distro!r}"
            )
        version = ROS2_DISTROS[distro]
        writer = Writer2(path, version=version, storage_plugin=plugin)  # type: ignore[arg-type]
    with writer:
        events = []
        conns: dict[tuple, Any] = {}  # series of one topic, type (and ROS1 node) share one
        for s in series:
            extra = {"callerid": s.callerid} if ros1 and s.callerid else {}
            key = (s.topic, s.msgtype, extra.get("callerid"))
            if key not in conns:
                conns[key] = writer.add_connection(s.topic, s.msgtype, typestore=ts, **extra)
            conn = conns[key]
            for i in range(len(s.stamp_ns)):
                events.append((int(s.stamp_ns[i]) + s.log_offset_ns, conn, s, i))
        events.sort(key=lambda e: e[0])
        for log_ns, conn, s, i in events:
            msg = _message(ts, ros1, s, i)
            data = ts.serialize_ros1(msg, s.msgtype) if ros1 else ts.serialize_cdr(msg, s.msgtype)
            writer.write(conn, log_ns, data)
    return path
