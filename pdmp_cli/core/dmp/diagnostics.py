"""How far a model's cycle is from its demonstration: the fit's training errors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.rotations import quaternion as quat

if TYPE_CHECKING:
    from pdmp_cli.core.dmp.demo import DemoProfile
    from pdmp_cli.core.dmp.quaternion_dmp import PeriodicQuaternionDmp
    from pdmp_cli.core.dmp.rollout import Rollout
    from pdmp_cli.core.trajectory import Trajectory

__all__ = [
    "SPREAD_WARNING_RAD",
    "CycleSpread",
    "cycle_errors",
    "cycle_spread",
    "distances_to_cycle",
    "fit_warnings",
]

_CHUNK = 65536

SPREAD_WARNING_RAD = 0.1
"""Cycle spread, and model-to-mean-cycle error, from which a fit ends in a warning (rad)..."""

SPREAD_WARNING_SHARE = 0.25
"""... or from this share of the motion's own RMS rotation about its mean, if that is less (a
0.098 rad spread is small for a wide swing and most of a small one)."""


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


@dataclass(frozen=True)
class CycleSpread:
    """The demonstration's cycles against their phase-binned mean.

    Attributes
    ----------
    cycles : int, whole cycles the demonstration holds
    spread_rms_rad : float, RMS geodesic distance of the samples from the mean cycle at their
        phase: the floor no fixed-period model can go below
    phase : ndarray, shape (b,), the centres of the phase bins that hold samples (rad)
    mean_q_wxyz : ndarray, shape (b, 4), the mean cycle there (w x y z)
    """

    cycles: int
    spread_rms_rad: float
    phase: np.ndarray
    mean_q_wxyz: np.ndarray


def cycle_spread(profile: DemoProfile) -> CycleSpread:
    """Bin the demonstration's samples by phase (one bin per sample of a cycle, 16 to 1024
    bins), average each bin in the tangent space at the centre, and measure how far the samples
    are from the mean cycle at their phase.

    Each bin's mean sits at its samples' mean phase; a sample is compared with the mean moved to
    its own phase along the smoothed cycle's slope, so the bins' width adds no spread of its own
    (an exact one-cycle demonstration has a spread at rounding level).
    """
    per_cycle = profile.period_s / profile.step_s
    bins = min(max(round(per_cycle), 16), 1024)
    n = len(profile.demo)
    starts = range(0, n, _CHUNK)  # in chunks: a long demonstration needs no large temporaries

    def bin_of(s: int) -> tuple[np.ndarray, np.ndarray]:
        phase = np.mod(profile.sample_phase[s : s + _CHUNK], 2.0 * np.pi)
        return phase, np.minimum((phase / (2.0 * np.pi) * bins).astype(int), bins - 1)

    binned = [bin_of(s) for s in starts] if n <= _CHUNK else None  # one chunk: bin it once
    counts = np.zeros(bins)
    sums = np.zeros((bins, 3))
    phase_sums = np.zeros(bins)
    for c, s in enumerate(starts):
        phase, index = binned[c] if binned is not None else bin_of(s)
        zeta = quat.log_mu(profile.demo.q_wxyz[s : s + _CHUNK], profile.mu)
        counts += np.bincount(index, minlength=bins)
        phase_sums += np.bincount(index, phase, minlength=bins)
        for j in range(3):
            sums[:, j] += np.bincount(index, zeta[:, j], minlength=bins)
    held = counts > 0
    safe = np.maximum(counts, 1.0)
    mean = sums / safe[:, None]
    centre = phase_sums / safe
    # The smoothed cycle's slope at the bin centres, linear between its uniform grid's points.
    m = len(profile.phi)
    at = centre * (m / (2.0 * np.pi))
    below = np.minimum(np.floor(at).astype(int), m - 1)
    frac = (at - below)[:, None]
    slope = profile.dzeta[below] * (1.0 - frac) + profile.dzeta[(below + 1) % m] * frac
    squares = 0.0
    for c, s in enumerate(starts):
        phase, index = binned[c] if binned is not None else bin_of(s)
        q = profile.demo.q_wxyz[s : s + _CHUNK]
        local = mean[index] + slope[index] * (phase - centre[index])[:, None]
        squares += float(np.sum(quat.geodesic_distance(q, quat.exp_mu(local, profile.mu)) ** 2))
    dist_rms = np.sqrt(squares / n)
    cycles = (profile.demo.duration_s + profile.step_s) / profile.period_s  # (any stamps)
    # Whole cycles to half a sample: an estimated period a few 1e-6 long must not make a
    # recording of exactly 8 cycles read as 7.
    slack = max(1e-6, 0.5 * profile.step_s / profile.period_s)
    return CycleSpread(
        cycles=max(1, int(np.floor(cycles + slack))),
        spread_rms_rad=float(dist_rms),
        phase=centre[held],
        mean_q_wxyz=quat.exp_mu(mean[held], profile.mu),
    )


def motion_amplitude(q_wxyz: np.ndarray) -> float:
    """A demonstration's RMS rotation about its mean orientation (rad), ``q_wxyz`` (n, 4)."""
    mean = quat.path_mean(q_wxyz)
    return float(np.sqrt(np.mean(quat.geodesic_distance(q_wxyz, mean) ** 2)))


def fit_warnings(
    cycles: int,
    spread_rms_rad: float,
    mean_cycle_error_max_rad: float,
    train_max_rad: float,
    *,
    tracked: bool = False,
    amplitude_rad: float | None = None,
) -> list[str]:
    """What a user must hear about a fit's quality (empty for a good fit).

    - The model's cycle far from the demonstration's mean cycle (above the limit and 3x the
      spread; the limit is :data:`SPREAD_WARNING_RAD`, or :data:`SPREAD_WARNING_SHARE` of
      ``amplitude_rad``, the motion's RMS rotation about its mean, if less): more than the
      kernels should leave, so the period is likely wrong or the motion too sharp for them.
    - The cycles themselves spread about their mean (above the limit, RMS): no
      fixed-period model can do better, whatever the training error says. ``tracked``: the
      samples' phases came from the adaptive oscillator, so the cycles vary in shape, not only
      in speed (the note does not suggest the oscillator).
    """
    out = []
    limit = SPREAD_WARNING_RAD
    if amplitude_rad is not None and amplitude_rad > 0.0:
        limit = min(limit, SPREAD_WARNING_SHARE * amplitude_rad)
    if mean_cycle_error_max_rad > max(limit, 3.0 * spread_rms_rad):
        out.append(
            Message(
                f"the model's cycle is up to {mean_cycle_error_max_rad:.3g} rad from the "
                f"demonstration's mean cycle, while its {cycles} cycle(s) spread only "
                f"{spread_rms_rad:.3g} rad RMS about it: the period is likely wrong "
                f"({option('period')}), or the motion too sharp for the kernels "
                f"({option('n_basis')})"
            )
        )
    if spread_rms_rad > limit and tracked:
        out.append(
            Message(
                f"the demonstration's {cycles} cycles spread {spread_rms_rad:.3g} rad RMS about "
                f"their mean cycle at the oscillator's phase (training error max "
                f"{train_max_rad:.3g} rad): they differ in shape, not only in speed, and no "
                f"single cycle does better; for a non-rhythmic head or tail crop with "
                f"{option('start')}/{option('end')}"
            )
        )
    elif spread_rms_rad > limit:
        out.append(
            Message(
                f"the demonstration's {cycles} cycles spread {spread_rms_rad:.3g} rad RMS about "
                f"their mean cycle (training error max {train_max_rad:.3g} rad): no fixed-period "
                "model does better; for a drifting rhythm try "
                f"{option('phase', 'oscillator')}, for a non-rhythmic head or tail crop with "
                f"{option('start')}/{option('end')}"
            )
        )
    return out


def profile_warning(rms_error: float, spread: float, *, carried: bool) -> str | None:
    """The warning for an SPD profile whose cycle misses its samples by more than
    :data:`SPREAD_WARNING_SHARE` of their own spread about their mean (affine-invariant), or
    None. ``carried``: the profile rides on an orientation model's phase and period."""
    if not (spread > 0.0 and rms_error > SPREAD_WARNING_SHARE * spread):
        return None
    if carried:
        return Message(
            f"the stiffness profile misses its samples by {rms_error:.3g} RMS against their own "
            f"spread of {spread:.3g} (affine-invariant): it does not repeat at the motion's "
            f"period; fit it alone ({option('method', 'spd')}) to see its own"
        )
    return Message(
        f"the model misses the samples by {rms_error:.3g} RMS against their own spread of "
        f"{spread:.3g} (affine-invariant): the profile does not repeat at this period; check "
        f"{option('period')}, or {option('phase', 'oscillator')} for a drifting rhythm"
    )
