"""Vectorised decoding of fixed-layout ROS messages straight from their serialised bytes.

A PoseStamped, Imu, Odometry, ... message is a header (stamp and a frame id string), maybe another
string, and then blocks of float64 at offsets that depend only on the string lengths. Instead of
deserialising message by message, all messages of a topic are joined into one byte array and every
field is gathered for all messages at once with numpy. Both ROS1 serialisation and little-endian
CDR (ROS2) are handled. Anything unexpected (big-endian CDR, offsets past the end of a message)
returns ``None`` and the caller falls back to rosbags' full deserialisation, which is also the
oracle the tests compare against.

ROS quaternions are ``x, y, z, w``; this module returns ``w, x, y, z``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pdmp_cli.core.rotations.quaternion import wxyz_from_xyzw

__all__ = ["LAYOUTS", "Decoded", "decode"]

# Steps after the header: ("str",) a string to skip, ("f64", k, name) k float64 values
# (name "p" for a position, "q" for a quaternion x y z w, "-" to skip), in declaration order.
LAYOUTS: dict[str, tuple[tuple, ...]] = {
    "geometry_msgs/msg/PoseStamped": (("f64", 3, "p"), ("f64", 4, "q")),
    "geometry_msgs/msg/PoseWithCovarianceStamped": (("f64", 3, "p"), ("f64", 4, "q")),
    "geometry_msgs/msg/QuaternionStamped": (("f64", 4, "q"),),
    "geometry_msgs/msg/TransformStamped": (("str",), ("f64", 3, "p"), ("f64", 4, "q")),
    "sensor_msgs/msg/Imu": (("f64", 4, "q"), ("f64", 1, "cov0")),
    "nav_msgs/msg/Odometry": (("str",), ("f64", 3, "p"), ("f64", 4, "q")),
}


@dataclass(frozen=True)
class Decoded:
    """Fields of n messages: header stamps (int64 ns), quaternions (n, 4) w x y z, positions or
    None, the first orientation covariance entry (Imu only, else None), and the header frame ids:
    the distinct ones in order of first appearance and each message's index into them."""

    stamp_ns: np.ndarray
    q_wxyz: np.ndarray
    p_xyz: np.ndarray | None
    cov0: np.ndarray | None
    frame_names: tuple[str, ...] = ()
    frame_index: np.ndarray | None = None


_MAX_FRAME_ID = 256  # longer header frame ids take the slow path


def _frame_ids(
    buf: np.ndarray, pos: np.ndarray, length: np.ndarray
) -> tuple[tuple[str, ...], np.ndarray] | None:
    """The distinct strings of ``length`` bytes at ``pos`` (in order of first appearance) and
    each message's index into them; None when one is too long for this path."""
    width = int(length.max()) if len(length) else 0
    if width > _MAX_FRAME_ID:
        return None
    if width == 0:
        return ("",), np.zeros(len(pos), dtype=np.int64)
    cells = _gather(buf, pos, width)
    cells[np.arange(width)[None, :] >= length[:, None]] = 0
    rows, first, inverse = np.unique(cells, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # first appearance, not byte order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    names = tuple(bytes(rows[k]).rstrip(b"\x00").decode("utf-8", "replace") for k in order)
    return names, rank[inverse.reshape(-1)]


def _gather(buf: np.ndarray, pos: np.ndarray, nbytes: int) -> np.ndarray:
    """Bytes ``pos[i] .. pos[i] + nbytes`` of every message, shape (n, nbytes), contiguous."""
    return buf[pos[:, None] + np.arange(nbytes)]


def decode(raws: Sequence[bytes], msgtype: str, *, cdr: bool) -> Decoded | None:
    """Decode the messages of one fixed-layout type, or ``None`` when the fast path cannot.

    Parameters
    ----------
    raws : serialised messages (ROS1, or CDR with its 4-byte encapsulation header)
    msgtype : normalised type name, e.g. ``geometry_msgs/msg/PoseStamped``
    cdr : whether the bytes are CDR (ROS2)
    """
    layout = LAYOUTS.get(msgtype)
    if layout is None or not raws:
        return None
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    ends = starts + lengths
    buf = np.frombuffer(b"".join(raws), dtype=np.uint8)
    pad = np.zeros(64, dtype=np.uint8)  # reads past the last message stay in bounds, then refused
    buf = np.concatenate([buf, pad])

    def u32(pos: np.ndarray) -> np.ndarray:
        return _gather(buf, pos, 4).view("<u4")[:, 0].astype(np.int64)

    if cdr:
        if np.any(lengths < 4) or np.any(buf[starts + 1] != 1):  # CDR_LE / PL_CDR_LE only
            return None
        base = starts + 4

        def align(pos: np.ndarray, a: int) -> np.ndarray:
            return base + ((pos - base + a - 1) // a) * a

        sec = _gather(buf, base, 4).view("<i4")[:, 0].astype(np.int64)
        nsec = u32(base + 4)
        pos = base + 8
        frame_len = u32(pos)  # frame_id: length (with NUL) then bytes
        if np.any(pos + 4 + frame_len > ends):
            return None
        frames = _frame_ids(buf, pos + 4, np.maximum(frame_len - 1, 0))
        pos = pos + 4 + frame_len
    else:
        if np.any(lengths < 16):
            return None

        def align(pos: np.ndarray, a: int) -> np.ndarray:
            return pos

        sec = u32(starts + 4)
        nsec = u32(starts + 8)
        pos = starts + 12
        frame_len = u32(pos)
        if np.any(pos + 4 + frame_len > ends):
            return None
        frames = _frame_ids(buf, pos + 4, frame_len)
        pos = pos + 4 + frame_len
    if frames is None or np.any(pos > ends):
        return None

    fields: dict[str, np.ndarray] = {}
    for step in layout:
        if np.any(pos > ends):
            return None
        if step[0] == "str":
            pos = align(pos, 4)
            if np.any(pos + 4 > ends):
                return None
            pos = pos + 4 + u32(pos)
            continue
        _, k, name = step
        pos = align(pos, 8)
        if np.any(pos + 8 * k > ends):
            return None
        fields[name] = _gather(buf, pos, 8 * k).view("<f8")
        pos = pos + 8 * k
    q_xyzw = fields["q"]
    return Decoded(
        stamp_ns=sec * 1_000_000_000 + nsec,
        q_wxyz=wxyz_from_xyzw(q_xyzw),
        p_xyz=fields["p"].copy() if "p" in fields else None,
        cov0=fields["cov0"][:, 0].copy() if "cov0" in fields else None,
        frame_names=frames[0],
        frame_index=frames[1],
    )
