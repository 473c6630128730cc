"""Trajectories and rollouts written as CSV and TUM text."""

from __future__ import annotations

from typing import Any

import numpy as np

from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import Trajectory
from pdmp_cli.io.fastcsv import format_table


def rollouts_csv_bytes(rolls: list) -> bytes:
    """Many rollouts as one CSV: ``rollout,t,qw,qx,qy,qz,wx,wy,wz[,x,y,z]``, rollout by rollout."""
    n = len(rolls[0].t_s)
    index = np.repeat(np.arange(len(rolls), dtype=float), n)
    t = np.concatenate([r.t_s for r in rolls])
    q = np.concatenate([r.q_wxyz for r in rolls])
    w = np.concatenate([r.omega for r in rolls])
    cols = [index, t, *q.T, *w.T]
    header = "rollout,t,qw,qx,qy,qz,wx,wy,wz"
    decimals = [0, 9, 15, 15, 15, 15, 9, 9, 9]
    if rolls[0].p_xyz is not None:
        cols += list(np.concatenate([r.p_xyz for r in rolls]).T)
        header += ",x,y,z"
        decimals += [9, 9, 9]
    return format_table(cols, decimals, header)


def rollout_csv_bytes(
    t_s: np.ndarray,
    q_wxyz: np.ndarray,
    omega: np.ndarray,
    p_xyz: np.ndarray | None = None,
    *,
    header: bool = True,
    stiffness: Any = None,
) -> bytes:
    """The generated trajectory as CSV ``t,qw,qx,qy,qz,wx,wy,wz[,x,y,z][,k11,...,l1..ln]``
    (seconds, w x y z, rad/s, metres, and a carried stiffness profile: the upper triangle and
    the eigenvalues ascending, from :class:`~pdmp_cli.core.methods.spd.SpdRollout`);
    ``header=False`` for the rows of a continued piece.

    Fixed point: 9 decimals for time (ns), angular velocity and positions, 15 for quaternion
    components (so ``| |q| - 1 |`` stays ~1e-15), 15 significant digits of the piece's largest
    eigenvalue for the stiffness columns, trailing zeros dropped.
    """
    cols = [t_s, *np.asarray(q_wxyz).T, *np.asarray(omega).T]
    names, decimals = "t,qw,qx,qy,qz,wx,wy,wz", [9, 15, 15, 15, 15, 9, 9, 9]
    if p_xyz is not None:
        cols += list(np.asarray(p_xyz).T)
        names += ",x,y,z"
        decimals += [9, 9, 9]
    if stiffness is not None:
        n = stiffness.k.shape[-1]
        rows, colidx = np.triu_indices(n)
        cols += [stiffness.k[:, i, j] for i, j in zip(rows, colidx, strict=True)]
        cols += list(stiffness.eigenvalues.T)
        names += "".join(f",k{i + 1}{j + 1}" for i, j in zip(rows, colidx, strict=True))
        names += "".join(f",l{i + 1}" for i in range(n))
        top = float(np.max(np.abs(stiffness.eigenvalues)))
        digits = int(np.clip(14 - np.floor(np.log10(top)), 0, 15))
        decimals += [digits] * (len(rows) + n)
    return format_table(cols, decimals, names if header else None)


def trajectory_csv_bytes(traj: Trajectory) -> bytes:
    """The canonical trajectory CSV ``t,qw,qx,qy,qz[,x,y,z]`` (seconds from the first sample;
    9 decimals for time and positions, 15 for quaternion components)."""
    return csv_piece(traj)


def csv_piece(piece: Any, *, first: bool = True, stamp_start_s: float = 0.0) -> bytes:
    """One piece of CSV output (the ``csv`` writer of :data:`pdmp_cli.io.formats.WRITERS`):
    a reproduction (anything with ``omega``) as :func:`rollout_csv_bytes`, a trajectory as
    :func:`trajectory_csv_bytes`; the header only on the ``first`` piece. ``t`` stays seconds
    from the start (``stamp_start_s`` is for the stamped formats)."""
    omega = getattr(piece, "omega", None)
    if omega is not None:
        return rollout_csv_bytes(
            piece.t_s,
            piece.q_wxyz,
            omega,
            piece.p_xyz,
            header=first,
            stiffness=getattr(piece, "stiffness", None),
        )
    cols = [piece.t_s, *piece.q_wxyz.T]
    header, decimals = "t,qw,qx,qy,qz", [9, 15, 15, 15, 15]
    if piece.p_xyz is not None:
        cols += list(piece.p_xyz.T)
        header += ",x,y,z"
        decimals += [9, 9, 9]
    return format_table(cols, decimals, header if first else None)


def tum_piece(piece: Any, *, first: bool = True, stamp_start_s: float = 0.0) -> bytes:
    """One piece of a TUM trajectory file (the ``tum`` writer): ``timestamp tx ty tz qx qy qz
    qw``, space separated, timestamps ``stamp_start_s + t`` in seconds, a ``#`` header line on
    the ``first`` piece; positions zero where the trajectory has none."""
    t = np.asarray(piece.t_s, dtype=float) + stamp_start_s
    q = np.asarray(piece.q_wxyz)
    p = np.zeros((len(t), 3)) if piece.p_xyz is None else np.asarray(piece.p_xyz)
    cols = [t, *p.T, *quat.xyzw_from_wxyz(q).T]
    header = "# timestamp tx ty tz qx qy qz qw" if first else None
    # fixed-point numbers hold no comma: the CSV rows become space separated by one replace
    return format_table(cols, [9, 9, 9, 9, 15, 15, 15, 15], header).replace(b",", b" ")
