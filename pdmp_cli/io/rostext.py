"""Headerless rows of ``ros2 topic echo --csv``: a message's fields flattened in definition order.

``ros2 topic echo --csv`` prints each message with rosidl_runtime_py's ``message_to_csv``: the
fields in ``.msg`` order, nested messages depth-first, fixed and variable arrays element by
element, numbers as Python's ``str()``, strings unquoted, no header. The column layout of a type
is derived here from its definition in rosbags' ROS 2 typestore (no hand-written layouts): the
stamp is ``header.stamp.sec`` and ``.nanosec``, the orientation the first
``geometry_msgs/msg/Quaternion`` field (``x, y, z, w``), the position the first
``geometry_msgs/msg/Point`` field or, for a transform, its ``translation``.

A type with a variable-length array (``tf2_msgs/msg/TFMessage``) has no fixed layout and is
refused; so is a row whose field count differs from the layout's (a ``frame_id`` with a comma
cannot be told apart).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from pdmp_cli.core.errors import InputError, Message, option

__all__ = [
    "KNOWN_TYPES",
    "EchoLayout",
    "detect_layout",
    "detected_note",
    "echo_layout",
    "parse_rows",
]

KNOWN_TYPES = (
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/TransformStamped",
    "geometry_msgs/msg/QuaternionStamped",
    "sensor_msgs/msg/Imu",
    "nav_msgs/msg/Odometry",
)
"""The stamped orientation types whose layout :func:`detect_layout` tries on a headerless row."""


@dataclass(frozen=True)
class EchoLayout:
    """Where a message type's fields land in a flattened row.

    Attributes
    ----------
    msgtype : ROS 2 type name, e.g. ``geometry_msgs/msg/PoseStamped``
    fields : the flattened field names, in order (``header.stamp.sec``, ...)
    kinds : each field's base type (``int32``, ``float64``, ``string``, ...)
    sec, nanosec : indices of the header stamp's fields
    q_xyzw : indices of the orientation's ``x, y, z, w``
    p_xyz : indices of the position's ``x, y, z``, or None
    """

    msgtype: str
    fields: tuple[str, ...]
    kinds: tuple[str, ...]
    sec: int
    nanosec: int
    q_xyzw: tuple[int, int, int, int]
    p_xyz: tuple[int, int, int] | None


@cache
def _store():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def normalise_msgtype(msgtype: str) -> str:
    """``geometry_msgs/PoseStamped`` (ROS 1) and ``geometry_msgs/msg/PoseStamped`` alike."""
    parts = msgtype.strip().strip("/").split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return "/".join(parts)


def _flatten(store, msgtype: str, prefix: str, out: list[tuple[str, str]]) -> None:
    """Append ``(name, base type)`` of every flattened field of ``msgtype``, in row order."""
    from rosbags.interfaces import Nodetype

    for name, (node, detail) in store.fielddefs[msgtype][1]:
        path = f"{prefix}{name}"
        if node == Nodetype.BASE:
            out.append((path, detail[0]))
        elif node == Nodetype.NAME:
            _flatten(store, detail, path + ".", out)
        elif node == Nodetype.ARRAY:
            (inner, inner_detail), count = detail
            for i in range(count):
                if inner == Nodetype.BASE:
                    out.append((f"{path}[{i}]", inner_detail[0]))
                else:
                    _flatten(store, inner_detail, f"{path}[{i}].", out)
        else:  # a sequence: as many cells as elements, different in every message
            raise InputError(
                f"{msgtype} has a variable-length field ({path}), so its rows have no fixed layout"
            )


@cache  # a type's layout never changes; detection tries six on every headerless file
def echo_layout(msgtype: str) -> EchoLayout:
    """The flattened layout of ``msgtype`` (ROS 1 or ROS 2 name).

    Raises
    ------
    InputError
        An unknown type, a type with variable-length arrays (TF: refused with the ``ros2 bag
        record`` alternative), or one without a header stamp or a quaternion.
    """
    name = normalise_msgtype(msgtype)
    store = _store()
    if name not in store.fielddefs:
        known = ", ".join(KNOWN_TYPES)
        raise InputError(
            f"{msgtype}: not a message type of ROS 2's definitions; pdmp reads {known} (or "
            "their ROS 1 names)"
        )
    flat: list[tuple[str, str]] = []
    try:
        _flatten(store, name, "", flat)
    except InputError as exc:
        raise InputError(
            f"{exc}: its rows from ros2 topic echo cannot be read back; record the topic with "
            "ros2 bag record and give pdmp the bag"
        ) from None
    fields = tuple(f[0] for f in flat)
    kinds = tuple(f[1] for f in flat)
    sec = fields.index("header.stamp.sec") if "header.stamp.sec" in fields else -1
    if sec < 0 or fields[sec + 1] != "header.stamp.nanosec":
        raise InputError(f"{name} has no header stamp")
    q = _first_message(store, name, "geometry_msgs/msg/Quaternion")
    if q is None:
        raise InputError(f"{name} carries no orientation")
    p = _first_message(store, name, "geometry_msgs/msg/Point")
    if p is None and name.endswith("TransformStamped"):
        p = "transform.translation"
    return EchoLayout(
        msgtype=name,
        fields=fields,
        kinds=kinds,
        sec=sec,
        nanosec=sec + 1,
        q_xyzw=tuple(fields.index(f"{q}.{c}") for c in "xyzw"),  # type: ignore[arg-type]
        p_xyz=None if p is None else tuple(fields.index(f"{p}.{c}") for c in "xyz"),  # type: ignore[arg-type]
    )


def _first_message(store, msgtype: str, wanted: str, prefix: str = "") -> str | None:
    """The path of the first field of type ``wanted``, depth-first in definition order."""
    from rosbags.interfaces import Nodetype

    for name, (node, detail) in store.fielddefs[msgtype][1]:
        if node == Nodetype.NAME:
            if detail == wanted:
                return f"{prefix}{name}"
            found = _first_message(store, detail, wanted, f"{prefix}{name}.")
            if found is not None:
                return found
    return None


def detect_layout(cells: list[str]) -> EchoLayout | None:
    """The one known stamped type whose layout a headerless row fits (field count, integer
    stamp fields, numbers where numbers go), or None."""
    fits = []
    for msgtype in KNOWN_TYPES:
        lay = echo_layout(msgtype)
        if len(lay.fields) != len(cells):
            continue
        ok = True
        for cell, kind in zip(cells, lay.kinds, strict=True):
            if kind == "string":
                continue
            try:
                int(cell) if kind.startswith(("int", "uint")) else float(cell)
            except ValueError:
                ok = False
                break
        if ok:
            fits.append(lay)
    return fits[0] if len(fits) == 1 else None


def parse_rows(
    name: str, rows: list[tuple[int, list[str]]], layout: EchoLayout, frame: str | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, str | None]:
    """``(t int64 ns, q_wxyz (n, 4), p_xyz (n, 3) or None, frame_id)`` of split rows
    ``(line, cells)``; NaN where a number is unreadable (refused or dropped by the validation,
    by line). Refused as a bag's messages are: an Imu row whose ``orientation_covariance[0]``
    is -1 (REP 145: no orientation), and a ``header.frame_id`` other than ``frame`` (or, when
    None, the first row's): samples in two frames are not one motion."""
    fields = layout.fields
    no_orientation = (
        fields.index("orientation_covariance[0]")
        if layout.msgtype == "sensor_msgs/msg/Imu" and "orientation_covariance[0]" in fields
        else None
    )
    at_frame = fields.index("header.frame_id") if "header.frame_id" in fields else None
    n = len(rows)
    want = len(layout.fields)
    t = np.zeros(n, dtype=np.int64)
    q = np.full((n, 4), np.nan)
    p = None if layout.p_xyz is None else np.full((n, 3), np.nan)
    order = (layout.q_xyzw[3], *layout.q_xyzw[:3])  # w x y z
    for k, (line, cells) in enumerate(rows):
        if len(cells) != want:
            raise InputError(
                f"{name}: line {line} has {len(cells)} fields; a {layout.msgtype} row has {want} "
                "(a string with a comma, or another message type?)"
            )
        try:
            sec, nanosec = int(cells[layout.sec]), int(cells[layout.nanosec])
        except ValueError:
            raise InputError(
                f"{name}: line {line}: header.stamp {cells[layout.sec]!r}, "
                f"{cells[layout.nanosec]!r}: expected integer sec and nanosec"
            ) from None
        # builtin_interfaces/Time: an int32 sec and a nanosec below one second, as a bag holds.
        if not -(2**31) <= sec < 2**31:
            raise InputError(
                f"{name}: line {line}: header.stamp.sec {sec}: expected a 32-bit second count"
            )
        if not 0 <= nanosec < 1_000_000_000:
            raise InputError(
                f"{name}: line {line}: header.stamp.nanosec {nanosec}: expected 0 to 999999999"
            )
        t[k] = sec * 1_000_000_000 + nanosec
        if no_orientation is not None and _number(cells[no_orientation]) == -1.0:
            raise InputError(
                f"{name}: line {line}: orientation_covariance[0] is -1: this Imu message carries "
                "no orientation (REP 145); record one that does, or its orientation topic"
            )
        if at_frame is not None:
            here = cells[at_frame].lstrip("/")
            if frame is None:
                frame = here
            elif here != frame.lstrip("/"):
                raise InputError(
                    f"{name}: line {line}: header.frame_id {here!r} after {frame!r}: the frame "
                    "changes mid-stream, and samples in two frames are not one motion; keep the "
                    "rows of one frame (e.g. grep ',FRAME,')"
                )
        for j, i in enumerate(order):
            q[k, j] = _number(cells[i])
        if p is not None:
            for j, i in enumerate(layout.p_xyz):  # type: ignore[arg-type]
                p[k, j] = _number(cells[i])
    return t, q, p, frame


def _number(cell: str) -> float:
    try:
        return float(cell)
    except ValueError:
        return float("nan")


def detected_note(layout: EchoLayout) -> Message:
    """The note for a headerless file read by a detected layout."""
    return Message(
        f"no header: read the rows as CSV output of ros2 topic echo, {layout.msgtype} "
        f"({len(layout.fields)} fields, the only known layout that fits); "
        f"{option('msg_type')} says so"
    )
