"""How far a model's cycle is from its demonstration: the fit's training errors."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pdmp_cli.core import quaternion as quat
from pdmp_cli.core.errors import InputError

if TYPE_CHECKING:
    from pdmp_cli.core.quaternion_dmp import PeriodicQuaternionDmp
    from pdmp_cli.core.rollout import Rollout
    from pdmp_cli.core.trajectory import Trajectory

__all__ = ["cycle_errors", "distances_to_cycle"]

_CHUNK = 65536


def cycle_errors(
    roll: Rollout, t_model: np.ndarray, demo: Trajectory
) -> tuple[float, float, float | None, float | None]:
    """Errors of a rollout against a demonstration, sample by sample.

    Parameters
    ----------
    roll : a rollout covering ``t_model``
    t_model : ndarray, shape (n,), the rollout's time (s) at the phase of each demonstration
        sample (e.g. in the last of a few rolled-out cycles)
    demo : the demonstration, n samples

    Returns
    -------
    ``(max, rms)`` geodesic errors (rad) and ``(max, rms)`` position errors (m, or None without
    positions). Computed in chunks, so a long demonstration needs no large temporaries.
    """
    worst, squares = 0.0, 0.0
    for s in range(0, len(t_model), _CHUNK):
        q_model = quat.slerp_resample(roll.t_s, roll.q_wxyz, t_model[s : s + _CHUNK])
        err = quat.geodesic_distance(q_model, demo.q_wxyz[s : s + _CHUNK])
        worst, squares = max(worst, float(np.max(err))), squares + float(np.sum(err**2))
    rms = float(np.sqrt(squares / len(t_model)))
    if roll.p_xyz is None or demo.p_xyz is None:
        return worst, rms, None, None
    p_model = np.column_stack([np.interp(t_model, roll.t_s, c) for c in roll.p_xyz.T])
    perr = np.linalg.norm(p_model - demo.p_xyz, axis=1)
    return worst, rms, float(np.max(perr)), float(np.sqrt(np.mean(perr**2)))


def distances_to_cycle(
    model: PeriodicQuaternionDmp, ids: np.ndarray, t_s: np.ndarray, q_wxyz: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray], list[int]]:
    """Geodesic distance (rad) of each of many rollouts to the model's limit cycle over time.

    Parameters
    ----------
    model : the fitted model the rollouts came from
    ids, t_s : ndarray, shape (m,), the rollout of each row and its time (s, uniform steps)
    q_wxyz : ndarray, shape (m, 4), the rows' orientations

    Returns
    -------
    ``(t, distances, rollout ids)``: the common times (n,) and one (n,) array per rollout.
    """
    ids = ids.astype(int)
    t = t_s[ids == ids[0]]
    if len(t) < 2:
        raise InputError("expected at least 2 samples per rollout")
    cycle = model.rollout(n_samples=len(t), dt=float(t[1] - t[0])).q_wxyz
    distances, order = [], []
    for r in np.unique(ids):
        rows = q_wxyz[ids == r]
        if len(rows) != len(t):
            raise InputError(f"rollout {r} has {len(rows)} rows, expected {len(t)}")
        distances.append(quat.geodesic_distance(rows, cycle))
        order.append(int(r))
    return t, distances, order
