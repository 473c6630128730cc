"""The fields of one message: a pose-like ROS message or Foxglove JSON object (header stamp,
orientation, position, frame) and the transforms of a TF message, checked where JSON may be
any shape. The recordings and a live ROS 2 topic decode their messages here.

Quaternions leave this module as ``w, x, y, z``; times as int64 nanoseconds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pdmp_cli.core.errors import InputError
from pdmp_cli.io import rawdecode

__all__ = ["Pose", "TfEdge", "decode_poses", "decode_transforms"]


@dataclass(frozen=True)
class TfEdge:
    """One transform sample ``parent -> child`` (orientation of child in parent, w x y z)."""

    parent: str
    child: str
    header_ns: int
    log_ns: int
    q_wxyz: tuple[float, float, float, float]
    p_xyz: tuple[float, float, float]


class BadPayload(ValueError):
    """A JSON message whose shape is not the schema's (named by the field's path)."""


_JSON_SCALARS = (list, str, int, float, bool, type(None))


def _json_kind(value: Any) -> str:
    return {list: "an array", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), "a number" if isinstance(value, (int, float)) else type(value).__name__
    )


def _object(value: Any, what: str) -> dict | None:
    """``value`` as a JSON object, None for a ROS message object; refused for any other JSON
    value (an array, a string, null, a number)."""
    if isinstance(value, dict):
        return value
    if isinstance(value, _JSON_SCALARS):
        raise BadPayload(f"{what}: expected an object, got {_json_kind(value)}")
    return None


def _number(o: dict, key: str, what: str) -> float:
    value = o.get(key, 0.0)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BadPayload(f"{what}.{key}: expected a number, got {_json_kind(value)}")
    return float(value)


def _wxyz_of(o: Any, what: str = "orientation") -> tuple[float, float, float, float]:
    """The ``w, x, y, z`` of a ROS/Foxglove quaternion (a message or a JSON object, fields named
    ``x, y, z, w``): the one place a message's quaternion order is converted."""
    d = _object(o, what)
    if d is not None:
        return (
            _number(d, "w", what),
            _number(d, "x", what),
            _number(d, "y", what),
            _number(d, "z", what),
        )
    return (float(o.w), float(o.x), float(o.y), float(o.z))


def _vec(o: Any, what: str = "position") -> tuple[float, float, float]:
    d = _object(o, what)
    if d is not None:
        return (_number(d, "x", what), _number(d, "y", what), _number(d, "z", what))
    return (float(o.x), float(o.y), float(o.z))


_MAX_SEC = 2**33  # seconds: beyond year 2242, and far inside int64 nanoseconds


def _stamp(o: Any, what: str = "timestamp") -> int:
    d = _object(o, what)
    if d is not None:
        sec = _number(d, "sec", what)
        nsec = _number(d, "nsec" if "nsec" in d else "nanosec", what)
        if not (abs(sec) <= _MAX_SEC and 0 <= nsec <= 1e9):
            raise BadPayload(
                f"{what}: sec {sec:g}, nsec {nsec:g} out of range (sec within {_MAX_SEC} of 0, "
                "nsec from 0 to 1e9)"
            )
        return int(sec) * 1_000_000_000 + int(nsec)
    return int(o.sec) * 1_000_000_000 + int(o.nanosec)


@dataclass(frozen=True)
class Pose:
    """One pose-like message: header stamp (ns), quaternion w x y z (as sent), position (or
    None) and ``header.frame_id``."""

    stamp_ns: int
    q_wxyz: tuple[float, float, float, float]
    p_xyz: tuple[float, float, float] | None
    frame: str


def decode_poses(
    msgtype: str, raws: list[bytes], deserialize: Callable[[bytes], Any]
) -> list[Pose | str]:
    """Each serialised message's pose, or a line saying why it has none: the messages a live
    topic delivers, decoded as a recording's are (:mod:`~pdmp_cli.io.rawdecode` for the whole
    batch, else message by message with ``deserialize``). An Imu without orientation (all
    zero, or ``orientation_covariance[0]`` = -1) is such a message."""
    fast = rawdecode.decode(raws, msgtype, cdr=True) if len(raws) > 0 else None
    if fast is not None:
        ps = fast.p_xyz.tolist() if fast.p_xyz is not None else [None] * len(raws)
        names, index = fast.frame_names, fast.frame_index
        out: list[Pose | str] = [
            Pose(int(t), tuple(q), None if p is None else tuple(p), names[k] if names else "")
            for t, q, p, k in zip(
                fast.stamp_ns.tolist(),
                fast.q_wxyz.tolist(),
                ps,
                index.tolist() if index is not None else [0] * len(raws),
                strict=True,
            )
        ]
        if fast.cov0 is not None:
            for k, c in enumerate(fast.cov0.tolist()):
                if c == -1.0 or not any(out[k].q_wxyz):  # type: ignore[union-attr]
                    out[k] = _NO_ORIENTATION
        return out
    out = []
    for data in raws:
        try:
            msg = deserialize(data)
            stamp, q, p, frame = pose_fields(msgtype, msg)
        except (BadPayload, InputError) as exc:
            out.append(str(exc))
            continue
        except Exception as exc:  # rosbags raises assorted errors on malformed bytes
            out.append(f"cannot decode a {msgtype}: {short_error(exc)}")
            continue
        if msgtype == "sensor_msgs/msg/Imu" and (
            not any(q) or float(msg.orientation_covariance[0]) == -1.0
        ):
            out.append(_NO_ORIENTATION)
            continue
        out.append(Pose(stamp, q, p, frame))
    return out


_NO_ORIENTATION = "an Imu without orientation (zero, or orientation_covariance[0] = -1)"


def decode_transforms(
    msgtype: str, raws: list[tuple[int, bytes]], deserialize: Callable[[bytes], Any]
) -> list[list[TfEdge] | str]:
    """Each serialised TF message's transforms (``(log ns, bytes)`` each), or a line saying
    why it has none, decoded as a recording's are."""
    out: list[list[TfEdge] | str] = []
    for log, data in raws:
        try:
            out.append(transforms_of(msgtype, deserialize(data), log))
        except BadPayload as exc:
            out.append(str(exc))
        except Exception as exc:
            out.append(f"cannot decode a {msgtype}: {short_error(exc)}")
    return out


def transforms_of(msgtype: str, msg: Any, log: int) -> list[TfEdge]:
    """The transforms of one TF message (ROS, or Foxglove JSON)."""
    if msgtype == "tf2_msgs/msg/TFMessage":
        return [
            TfEdge(
                tr.header.frame_id.lstrip("/"),
                tr.child_frame_id.lstrip("/"),
                _stamp(tr.header.stamp),
                log,
                _wxyz_of(tr.transform.rotation),
                _vec(tr.transform.translation),
            )
            for tr in msg.transforms
        ]
    root = _object(msg, "message") or {}
    if msgtype == "foxglove.FrameTransforms":
        items = root.get("transforms", [])
        if not isinstance(items, list):
            raise BadPayload(f"transforms: expected an array, got {_json_kind(items)}")
    else:
        items = [root]
    edges = []
    for k, item in enumerate(items):
        where = "" if msgtype != "foxglove.FrameTransforms" else f"transforms[{k}]."
        tr = _object(item, where.rstrip(".") or "message") or {}
        edges.append(
            TfEdge(
                str(tr.get("parent_frame_id", "")).lstrip("/"),
                str(tr.get("child_frame_id", "")).lstrip("/"),
                _stamp(tr.get("timestamp", {}), f"{where}timestamp"),
                log,
                _wxyz_of(tr.get("rotation", {}), f"{where}rotation"),
                _vec(tr.get("translation", {}), f"{where}translation"),
            )
        )
    return edges


def pose_fields(msgtype: str, msg: Any) -> tuple[int, tuple, tuple | None, str]:
    """Header stamp (ns), quaternion w x y z, position (or None) and frame id of one decoded
    pose-like message (ROS, or Foxglove JSON, whose shape is checked)."""
    root = _object(msg, "message")
    if root is None:
        stamp, q, p = _pose_of(msgtype, msg)
        return stamp, q, p, msg.header.frame_id
    if msgtype == "foxglove.PosesInFrame":
        poses = root.get("poses") or [{}]
        if not isinstance(poses, list):
            raise BadPayload(f"poses: expected an array, got {_json_kind(poses)}")
        pose, where = poses[0], "poses[0]"
    else:
        pose, where = root.get("pose", {}), "pose"
    pose = _object(pose, where) or {}
    return (
        _stamp(root.get("timestamp", {})),
        _wxyz_of(pose.get("orientation", {}), f"{where}.orientation"),
        _vec(pose.get("position", {}), f"{where}.position"),
        str(root.get("frame_id", "")),
    )


def indexed(values: list[str]) -> tuple[tuple[str, ...], np.ndarray]:
    """The distinct values in order of first appearance, and each one's index into them."""
    order: dict[str, int] = {}
    index = np.fromiter((order.setdefault(v, len(order)) for v in values), np.int64, len(values))
    return tuple(order), index


def _pose_of(msgtype: str, msg: Any) -> tuple[int, tuple, tuple | None]:
    """Header stamp (ns), quaternion w x y z and position (or None) of one decoded message."""
    stamp = _stamp(msg.header.stamp)
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return stamp, _wxyz_of(msg.pose.orientation), _vec(msg.pose.position)
    if msgtype in ("geometry_msgs/msg/PoseWithCovarianceStamped", "nav_msgs/msg/Odometry"):
        return stamp, _wxyz_of(msg.pose.pose.orientation), _vec(msg.pose.pose.position)
    if msgtype == "geometry_msgs/msg/TransformStamped":
        return stamp, _wxyz_of(msg.transform.rotation), _vec(msg.transform.translation)
    if msgtype == "geometry_msgs/msg/QuaternionStamped":
        return stamp, _wxyz_of(msg.quaternion), None
    if msgtype == "sensor_msgs/msg/Imu":
        return stamp, _wxyz_of(msg.orientation), None
    raise InputError(f"message type {msgtype} carries no orientation pdmp can read")


def short_error(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else type(exc).__name__
