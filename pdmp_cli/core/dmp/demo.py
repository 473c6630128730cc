"""A demonstration made ready to fit: checked, on a uniform grid, phased and smoothed.

:func:`build_profile` is the first step of every fit, shared by all methods: the demonstration's
samples get the phase ``phi = Omega t`` (``Omega = 2 pi / period``, the period given, estimated
by :func:`resolve_period`, or the adaptive oscillator's phase); their tangent coordinates at the
centre, ``zeta = Log(q * conj(mu))``, are smoothed by a truncated Fourier series fitted over *all*
samples (so noise in a multi-cycle demo averages out and a one-cycle demo closes smoothly), and the
smoothed cycle and its exact phase derivatives are evaluated on a uniform phase grid, where each
method builds its forcing target and solves for the weights. The result is a :class:`DemoProfile`,
passed explicitly to the method (no state kept between the steps of a fit).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from pdmp_cli.core import native, stats
from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.options import FitOptions
from pdmp_cli.core.rhythm import fourier
from pdmp_cli.core.rhythm.period_rule import (
    CLEAR_CONFIDENCE,
    CLOSED_FRACTION,
    MIN_CYCLES,
    PeriodChoice,
)
from pdmp_cli.core.rhythm.steady import period_and_part
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import Trajectory, is_uniform, resample_uniform

__all__ = [
    "CLEAR_CONFIDENCE",
    "CLOSED_FRACTION",
    "MAX_GAP_STEPS",
    "MAX_REACH_DEG",
    "MIN_CYCLES",
    "DemoProfile",
    "FitReport",
    "PeriodChoice",
    "build_profile",
    "reach_problem",
    "revolution_lag_dot",
]


@dataclass(frozen=True)
class DemoProfile:
    """The smoothed demonstration cycle on a uniform phase grid.

    Attributes
    ----------
    phi : ndarray, shape (m,), the uniform grid ``2 pi j / m`` (radians)
    zeta, dzeta, ddzeta : ndarray, shape (m, 3), tangent coordinates at ``mu`` and their first and
        second derivatives in phase (per radian)
    mu : ndarray, shape (4,), tangent-space centre, w x y z
    demo : Trajectory, the demonstration on a uniform time grid (resampled where it was not)
    sample_phase : ndarray, shape (n,), the phase of each of its samples (rad, from 0)
    harmonics : int, Fourier harmonics of the smoothing
    period_s, step_s : float, the period and the sample step, seconds
    """

    phi: np.ndarray
    zeta: np.ndarray
    dzeta: np.ndarray
    ddzeta: np.ndarray
    mu: np.ndarray
    demo: Trajectory
    sample_phase: np.ndarray
    harmonics: int
    period_s: float
    step_s: float

    @property
    def q_wxyz(self) -> np.ndarray:
        """The smoothed cycle as unit quaternions, shape (m, 4)."""
        return quat.exp_mu(self.zeta, self.mu)

    @property
    def omega_phase(self) -> np.ndarray:
        """World-frame angular velocity per radian of phase, shape (m, 3)."""
        return quat.angular_velocity_from_tangent(self.zeta, self.dzeta)

    def cycle_and_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """:attr:`q_wxyz` and :attr:`omega_phase` (one compiled pass where installed)."""
        fast = native.kernels()
        if fast is not None:
            return fast.tangent_output(self.zeta, self.dzeta, self.mu, 1.0)
        return self.q_wxyz, self.omega_phase

    def at_samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The demonstration as it goes, sample by sample: tangent coordinates at ``mu`` and
        their first and second phase derivatives at every sample, shapes (n, 3).

        Each quarter cycle of samples takes its values from the truncated Fourier series (the
        profile's harmonics) fitted to the one cycle of samples around it: exact for a steady
        rhythm, noise averaged over a cycle, and a change (an amplitude that switches) seen
        within about a cycle. What a learner that takes the samples in time order (recursive
        least squares with forgetting) learns from; the smoothed cycle averages the record.
        """
        zeta = quat.log_mu(self.demo.q_wxyz, self.mu)
        phi = self.sample_phase
        out = [np.empty_like(zeta) for _ in range(3)]
        quarter = 0.5 * np.pi
        lo, hi = float(phi[0]), float(phi[-1])
        for start in np.arange(lo, hi + quarter, quarter):
            block = (phi >= start) & ((phi < start + quarter) | (start + quarter > hi))
            if not np.any(block):
                continue
            centre = min(max(start + 0.5 * quarter, lo + np.pi), hi - np.pi)
            window = (phi >= centre - np.pi) & (phi < centre + np.pi)
            if hi - lo < 2.0 * np.pi or np.count_nonzero(window) <= 2 * self.harmonics + 1:
                window = np.ones(len(phi), dtype=bool)  # a cycle or less: the whole record
            coef = fourier.fit(phi[window], zeta[window], self.harmonics)
            for k in range(3):
                out[k][block] = fourier.evaluate(coef, phi[block], k)
        return out[0], out[1], out[2]


@dataclass
class FitReport:
    """Facts about a fit, for the model's diagnostics and the user."""

    samples: int
    duration_s: float
    step_s: float
    harmonics: int
    resampled: bool
    max_error_rad: float = float("nan")
    rms_error_rad: float = float("nan")
    notes: list[str] = field(default_factory=list)
    period_source: str = "given"
    period_confidence: float | None = None
    position_max_error_m: float | None = None
    position_rms_error_m: float | None = None
    cycles: int | None = None
    cycle_spread_rms_rad: float | None = None
    mean_cycle_error_max_rad: float | None = None
    window_s: tuple[float, float] | None = None  # recording time fitted, when a part was kept
    stiffness_max_error: float | None = None  # affine-invariant, of a carried stiffness profile
    stiffness_rms_error: float | None = None
    stiffness_spread: float | None = None  # its samples' RMS distance from their mean


def smoothed_cycle(
    phi: np.ndarray,
    y: np.ndarray,
    harmonics: int | None,
    n_basis: int,
    per_cycle: float,
    notes: list[Message],
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """Fourier coefficients (2K + 1, d) of the cycle of samples ``y`` (n, d) at phases ``phi``
    and their ``K``: ``harmonics`` when given, else at most ``min(N / 2, (samples per cycle -
    1) / 2)``, lowered by generalised cross-validation (the data's own order: noise must not
    leak into the cycle) with a note appended to ``notes``."""
    chosen = harmonics is None
    if chosen:
        harmonics = max(1, min(n_basis // 2, int((per_cycle - 1) // 2)))
    gram, rhs, yy = fourier.normal_equations(phi, y, harmonics, weights)
    if chosen:
        selected = fourier.select_harmonics(gram, rhs, yy, len(phi))
        if selected is not None and selected[0] < harmonics:
            notes.append(
                Message(
                    f"smoothed with {selected[0]} harmonics, chosen by generalised "
                    f"cross-validation (of up to {harmonics}); {option('harmonics')} sets them"
                )
            )
            harmonics = selected[0]
    return fourier.fit_selected(gram, rhs, harmonics), harmonics


def _covers(t_s: np.ndarray, period: float, n_basis: int, step: float) -> bool:
    """Whether samples at times ``t_s`` leave no gap in phase (over all their cycles) wider
    than half a wave of the most harmonics a fit may choose: else, between samples, a series
    fitted to them alone is free to swing (a 9 s gap in a 100 s cycle, at 24 harmonics)."""
    most = max(1, min(n_basis // 2, int((period / step - 1) // 2)))
    phases = np.sort(np.mod(2.0 * np.pi * t_s / period, 2.0 * np.pi))
    gaps = np.diff(np.concatenate([phases, phases[:1] + 2.0 * np.pi]))
    return float(gaps.max()) <= np.pi / most


def time_weights(t_s: np.ndarray) -> np.ndarray:
    """Each sample's share of the time it stands for (half the steps to its neighbours), mean 1:
    samples bunched in time weigh no more, together, than the time they cover."""
    steps = np.diff(t_s)
    w = np.empty(len(t_s))
    w[0], w[-1] = steps[0], steps[-1]
    w[1:-1] = 0.5 * (steps[:-1] + steps[1:])
    return w / w.mean()


def own_samples(traj: Trajectory, part: Trajectory) -> Trajectory:
    """The samples of ``traj`` within ``part``'s span of recording time, with ``part``'s start
    (its ``t_s`` from ``part``'s first sample, which ``traj``'s first kept one may follow)."""
    rec = traj.start_s + traj.t_s
    lo, hi = part.start_s, part.start_s + part.duration_s
    inside = (rec >= lo - 1e-9) & (rec <= hi + 1e-9)
    return replace(
        traj,
        t_s=rec[inside] - lo,
        q_wxyz=traj.q_wxyz[inside],
        p_xyz=None if traj.p_xyz is None else traj.p_xyz[inside],
        start_s=lo,
    )


def build_profile(
    traj: Trajectory,
    *,
    n_basis: int,
    harmonics: int | None,
    centre: Callable[[np.ndarray], np.ndarray],
    sample_phase: np.ndarray | None = None,
    options: FitOptions | None = None,
) -> tuple[DemoProfile, FitReport]:
    """Phase, centre and smoothed cycle of a demonstration, and the report a fit starts from.

    Parameters
    ----------
    traj : the demonstration (validated, sign-continuous)
    n_basis : kernels of the model (the phase grid has ``max(16 N, 1024)`` points)
    harmonics : Fourier harmonics, or None for ``min(N / 2, (samples per cycle - 1) / 2)``
    centre : the tangent-space centre of the samples ``(n, 4) -> (4,)``
    sample_phase : the phase of every sample (rad, unwrapped), or None for
        ``2 pi t / period``
    options : the fit's :class:`~pdmp_cli.core.options.FitOptions` (default: the defaults).
        ``period``: seconds, or None (estimated, or from ``sample_phase``); ``segment``, the
        segment rule (:func:`~pdmp_cli.core.rhythm.steady.period_and_part`; not with
        ``sample_phase``); ``force``: fit a demonstration reaching past
        :data:`MAX_REACH_DEG` anyway, with a note.

    Raises
    ------
    InputError
        Time gaps, no motion, too few samples per cycle, no period, beyond reach.
    """
    options = options or FitOptions()
    phase, period = sample_phase, options.period
    steps = np.diff(traj.t_s)
    gap = float(steps.max())
    if gap > MAX_GAP_STEPS * float(stats.median(steps)):
        at = float(traj.t_s[int(np.argmax(steps))])
        raise InputError(
            f"a time gap of {gap:.6g} s at t = {at:.6g} s ({gap / stats.median(steps):.0f}x the "
            f"median step): one demonstration must be sampled throughout; crop with "
            f"{option('start')}/{option('end')}"
        )
    still = quat.geodesic_distance(traj.q_wxyz, traj.q_wxyz[0]).max()
    if still < 1e-9:
        raise InputError("no motion: the orientation is constant, so there is no cycle to learn")
    resampled = not is_uniform(traj.t_s)
    demo = resample_uniform(traj) if resampled else traj
    step = demo.median_step_s
    notes = list(traj.notes)
    if resampled and phase is not None:
        notes.append(f"resampled non-uniform timestamps to a uniform {step:.6g} s grid (slerp)")
        phase = np.interp(demo.t_s, traj.t_s, phase)
    source, confidence, kept = "given", None, None
    uniform = demo  # what the checks that count samples as time read
    if phase is not None:
        phase = np.asarray(phase, dtype=float)
        turns = (phase[-1] - phase[0]) / (2.0 * np.pi)
        if not (np.all(np.isfinite(phase)) and turns > 0):
            raise InputError("phase: expected finite phases that advance over the record")
        if period is None:
            period = demo.duration_s / turns
        source = "oscillator"
    else:
        demo, kept, choice = period_and_part(demo, options)
        period, source, confidence = choice.period_s, choice.source, choice.confidence
        if kept is not None:
            notes.append(kept)
        notes.extend(choice.notes)
        uniform = demo
        own = own_samples(traj, demo) if resampled else None
        if own is not None and _covers(own.t_s, period, n_basis, step):
            # The period and the part were found on a uniform copy; the cycle is fitted on the
            # samples themselves, each at the phase of its own stamp (slerp between jittered
            # stamps would bend the motion by up to a tenth of a step's rotation).
            demo = own
            resampled = False
            notes.append(
                f"non-uniform timestamps: the period was estimated on a uniform {step:.6g} s "
                "grid; the cycle is fitted on every sample at its own time"
            )
        elif own is not None:
            notes.append(
                f"resampled non-uniform timestamps to a uniform {step:.6g} s grid (slerp): "
                "their phases leave a gap the cycle's harmonics would swing through"
            )
    per_cycle = period / step
    if per_cycle < 16:
        raise InputError(
            f"period: expected at least 16 samples per cycle, got {per_cycle:.3g} "
            f"({period:.6g} s at a {step:.6g} s step)"
        )
    omega = 2.0 * np.pi / period
    phi = omega * demo.t_s if phase is None else phase - phase[0]
    mu = centre(demo.q_wxyz)
    zeta = quat.log_mu(demo.q_wxyz, mu)
    problem = reach_problem(
        uniform.q_wxyz,
        mu,
        per_cycle if phase is None else None,
        zeta=zeta if uniform is demo else None,
    )
    if problem is not None:
        if not options.force:
            raise InputError(f"{problem}; crop it, or {option('force', True)} to fit anyway")
        notes.append(Message(f"{option('force', True)}: {problem}"))
    # One record's samples weigh the time they cover; given phases (several records combined,
    # the oscillator's) keep one weight a sample: each record's noise is its own.
    weights = None if phase is not None or is_uniform(demo.t_s) else time_weights(demo.t_s)
    coef, harmonics = smoothed_cycle(phi, zeta, harmonics, n_basis, per_cycle, notes, weights)
    m = max(16 * n_basis, 1024)
    grid = 2.0 * np.pi * np.arange(m) / m
    profile = DemoProfile(
        phi=grid,
        zeta=fourier.evaluate_grid(coef, m),
        dzeta=fourier.evaluate_grid(coef, m, 1),
        ddzeta=fourier.evaluate_grid(coef, m, 2),
        mu=mu,
        demo=demo,
        sample_phase=phi,
        harmonics=harmonics,
        period_s=float(period),
        step_s=step,
    )
    report = FitReport(
        samples=len(demo) if kept is not None else len(traj),
        duration_s=demo.duration_s if kept is not None else traj.duration_s,
        step_s=step,
        harmonics=harmonics,
        resampled=resampled,
        notes=notes,
        period_source=source,
        period_confidence=confidence,
        window_s=None if kept is None else (demo.start_s, demo.start_s + demo.duration_s),
    )
    return profile, report


MAX_GAP_STEPS = 50.0
"""Largest time gap, in median sample steps, inside a demonstration that pdmp fits."""

MAX_REACH_DEG = 350.0
"""Farthest rotation (deg) from the tangent centre, along the sign-continuous path, that pdmp fits
without ``force``. The chart ``Log(q * conj(mu))`` holds every orientation but the antipode
``-mu``, 360 deg along the path from the centre, where ``Log`` jumps; a back-and-forth turn of up
to about 2 x 350 deg, centred on its path (:func:`~pdmp_cli.core.rotations.quaternion.path_mean`),
fits."""

CRANK_DOT = 0.5
"""A crank's sign-continuous quaternion is about ``-q`` one period on: below ``-CRANK_DOT``;
between that and 0 the record does not repeat at the period at all (noise, a wrong period)."""


def revolution_lag_dot(q_wxyz: np.ndarray, samples_per_cycle: float) -> float:
    """Median ``<q(t), q(t + T)>`` of a sign-continuous demonstration one period ``T`` apart
    (``samples_per_cycle`` samples); the last against the first sample when the record is not
    longer than a cycle. About 1 for a cycle that returns, about -1 for full revolutions (a
    crank's sign-continuous quaternion ends each turn at ``-q``)."""
    lag = round(samples_per_cycle)
    n = len(q_wxyz)
    if lag >= n or lag < 1:
        return float(q_wxyz[-1] @ q_wxyz[0])
    return float(stats.median(np.einsum("ij,ij->i", q_wxyz[:-lag], q_wxyz[lag:])))


def reach_problem(
    q_wxyz: np.ndarray,
    mu: np.ndarray,
    samples_per_cycle: float | None = None,
    zeta: np.ndarray | None = None,
) -> str | None:
    """Why the sign-continuous demonstration ``q_wxyz`` (n, 4) cannot be held in the tangent
    space at the centre ``mu`` (4,), or None.

    Two things break it. Full revolutions: the cycle ends at ``-q`` of its start
    (:func:`revolution_lag_dot` < 0 at the period, when ``samples_per_cycle`` is known), so its
    tangent coordinates do not close. And a path that comes farther than :data:`MAX_REACH_DEG`
    from the centre, near ``-mu``, where the chart jumps (a path that winds around S^3, as two
    revolutions or more of a crank do, always does).
    """
    dot = None if samples_per_cycle is None else revolution_lag_dot(q_wxyz, samples_per_cycle)
    if dot is not None and -CRANK_DOT <= dot < 0.0:
        return (
            f"the demonstration does not repeat at the period: one period apart its orientations "
            f"are unrelated (median <q(t), q(t + T)> = {dot:.2f}; a rhythm's is near 1, a "
            "crank's near -1)"
        )
    if dot is not None and dot < 0.0:
        return (
            "the demonstration is a crank turning full revolutions: over one cycle its "
            "sign-continuous quaternion ends at -q of where it started, which neither the "
            "tangent space at one centre (RMP-DMP) nor QP-DMP's spring can hold"
        )
    if zeta is None:
        zeta = quat.log_mu(q_wxyz, mu)
    reach = float(np.degrees(2.0 * np.sqrt(np.max(np.einsum("ij,ij->i", zeta, zeta)))))
    if reach <= MAX_REACH_DEG:
        return None
    wound = float(np.linalg.norm(q_wxyz.mean(axis=0))) <= quat.PATH_MEAN_FLOOR
    why = (
        " (its path winds around the sphere of unit quaternions, as a crank turning full "
        "revolutions does)"
        if wound
        else ""
    )
    return (
        f"the demonstration turns {reach:.0f} deg away from its centre along its path{why}: "
        f"the tangent space at one centre holds up to {MAX_REACH_DEG:.0f} deg (at 360 deg the "
        "path meets the centre's antipode, where Log jumps)"
    )
