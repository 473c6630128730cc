"""Choosing one frame's orientation out of a TF tree.

Transforms ``parent -> child`` come from a TF topic (moving edges) and ``/tf_static`` (fixed edges).
The orientation of ``frame`` in ``parent`` is the product of the edges on the path between them; at
most one edge on the path may move, and the fixed ones are composed onto every sample of it, as in
``odom -> base_footprint -> base_link`` with the second edge static. Without ``parent`` the root of
the tree above ``frame`` is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.io.messages import TfEdge

__all__ = ["FrameStream", "select_frame"]


@dataclass(frozen=True)
class FrameStream:
    """Samples of ``frame`` in ``parent``: times (ns), quaternions w x y z, positions."""

    parent: str
    frame: str
    header_ns: np.ndarray
    log_ns: np.ndarray
    q_wxyz: np.ndarray
    p_xyz: np.ndarray


def select_frame(
    moving: list[TfEdge], static: list[TfEdge], frame: str, parent: str | None, name: str
) -> FrameStream:
    """The orientation (and position) of ``frame`` relative to ``parent`` over time.

    Raises
    ------
    InputError
        The frame is not in the tree (the message lists the frames), the parent is not above it,
        or more than one edge of the path moves.
    """
    frame = frame.lstrip("/")
    parent = None if parent is None else parent.lstrip("/")
    parents: dict[str, dict[str, int]] = {}  # child -> {parent: transforms}, first seen first
    for e in [*moving, *static]:
        seen = parents.setdefault(e.child, {})
        seen[e.parent] = seen.get(e.parent, 0) + 1
    frames = sorted(set(parents) | {p for ps in parents.values() for p in ps})

    def parent_of(child: str) -> str:
        """The parent of ``child``: its only one, or the one ``--parent`` names; a frame on the
        path published under several parents is refused."""
        seen = parents[child]
        if len(seen) == 1:
            return next(iter(seen))
        if parent is not None and parent in seen:
            return parent
        listed = ", ".join(f"{p!r} ({n} transforms)" for p, n in seen.items())
        raise InputError(
            f"{name}: frame {child!r} is published under {len(seen)} parents ({listed}), whose "
            f"transforms would interleave into one stream; choose one with "
            f"{option('parent', next(iter(seen)))}"
        )

    if frame not in frames:
        raise InputError(
            f"{name}: frame {frame!r} is not in the TF tree; frames: {', '.join(frames)}"
        )
    if parent is not None and parent not in frames:
        raise InputError(
            f"{name}: parent frame {parent!r} is not in the TF tree; frames: {', '.join(frames)}"
        )
    path = [frame]
    while path[-1] in parents and path[-1] != parent:
        path.append(parent_of(path[-1]))
        if len(path) > len(frames) + 1:
            raise InputError(f"{name}: the TF tree has a cycle through {frame!r}")
    root = path[-1]
    if parent is not None and root != parent:
        raise InputError(
            f"{name}: {parent!r} is not above {frame!r} in the TF tree (its chain is "
            f"{' <- '.join(path)})"
        )
    if len(path) == 1:
        raise InputError(f"{name}: {frame!r} is a root of the TF tree; give a child frame")
    children = path[:-1]  # each child's edge goes to the next element
    above = dict(zip(children, path[1:], strict=True))
    moving_edges: dict[str, list[TfEdge]] = {}
    for e in moving:
        if above.get(e.child) == e.parent:
            moving_edges.setdefault(e.child, []).append(e)
    static_edge: dict[str, TfEdge] = {}
    for e in static:
        if above.get(e.child) == e.parent:
            static_edge[e.child] = e
    movers = [c for c in children if c in moving_edges and c not in static_edge]
    if len(movers) > 1:
        raise InputError(
            f"{name}: {len(movers)} edges between {root!r} and {frame!r} move "
            f"({', '.join(f'{above[c]}->{c}' for c in movers)}); pdmp composes one moving "
            f"edge with static ones: choose {option('parent')} nearer the frame"
        )
    if not movers:
        raise InputError(f"{name}: nothing moves between {root!r} and {frame!r} (all edges static)")
    mover = movers[0]
    edges = moving_edges[mover]
    header = np.array([e.header_ns for e in edges], dtype=np.int64)
    log = np.array([e.log_ns for e in edges], dtype=np.int64)
    q = np.array([e.q_wxyz for e in edges], dtype=float)
    p = np.array([e.p_xyz for e in edges], dtype=float)
    # T(root <- frame) = T(root <- ... <- mover's parent) T(mover) T(mover <- ... <- frame)
    idx = children.index(mover)
    for c in reversed(children[:idx]):  # below the mover: compose on the right
        e = static_edge[c]
        qe, pe = np.array(e.q_wxyz), np.array(e.p_xyz)
        p = p + quat.rotate_vectors(q, np.broadcast_to(pe, p.shape))
        q = quat.multiply(q, qe)
    for c in children[idx + 1 :]:  # above the mover: compose on the left
        e = static_edge[c]
        qe, pe = np.array(e.q_wxyz), np.array(e.p_xyz)
        p = pe + quat.rotate_vectors(np.broadcast_to(qe, q.shape), p)
        q = quat.multiply(qe, q)
    return FrameStream(root, frame, header, log, q, p)
