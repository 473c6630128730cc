"""Several demonstrations of one task, made one set of phased samples to fit.

Each demonstration gets its own period (the period rule, or the one given) and, when estimated,
its steady rhythmic part (the segment rule). Periods that differ by more than
:data:`MAX_PERIOD_SPREAD` are refused: one model replays one period. The phases are then aligned
to the first demonstration's: each one's mean cycle (a Fourier series of its tangent signal at
the common centre, the path mean of all samples) is circularly cross-correlated with the first
one's, and its samples are moved by the best shift. The model's period is the sample-weighted
mean of the periods; every sample keeps the phase of its own demonstration, so the Fourier fit
averages all their cycles.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.options import FitOptions
from pdmp_cli.core.rhythm import fourier
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import Trajectory, resample_uniform

__all__ = [
    "MAX_PERIOD_SPREAD",
    "Combined",
    "best_shift",
    "combine_demonstrations",
    "combined_period",
    "mean_cycle_on_grid",
    "stitched_phases",
]

MAX_PERIOD_SPREAD = 0.05
"""Largest relative difference between the demonstrations' periods (max / min - 1)."""

_GRID = 1024  # phase grid of the cross-correlation
_HARMONICS = 10  # of each demonstration's mean cycle (its shape, for the alignment)


@dataclass(frozen=True)
class Combined:
    """Samples of several demonstrations on one time grid, with aligned phases.

    Attributes
    ----------
    traj : Trajectory, the samples one demonstration after another (uniform step; its times only
        order the samples, the phases carry the motion)
    phase : ndarray, shape (n,), each sample's aligned phase (rad, increasing)
    period_s : float, the model's period (sample-weighted mean of the demonstrations')
    periods_s : list of float, each demonstration's period
    shifts_rad : list of float, the phase each demonstration was moved by (0 for the first)
    source : str, "estimated" or "given"
    inputs : list of (name, sha256, samples) per demonstration
    harmonics : the order to fit them at (see :func:`combine_demonstrations`), or None
    duration_s, cycles : what the demonstrations span together (seconds, whole cycles each)
    """

    traj: Trajectory
    phase: np.ndarray
    period_s: float
    periods_s: list[float]
    shifts_rad: list[float]
    source: str
    inputs: list[tuple[str, str, int]]
    harmonics: int | None = None
    duration_s: float | None = None
    cycles: int | None = None


def _period_and_part(demo: Trajectory, options: FitOptions):
    """A demonstration's part to use, its period, and the notes: fit's rules
    (:func:`~pdmp_cli.core.rhythm.steady.period_and_part`; one closed cycle is a cycle, as
    alone)."""
    from pdmp_cli.core.rhythm.steady import period_and_part

    part, note, choice = period_and_part(demo, options)
    notes = [] if note is None else [note]
    return part, choice.period_s, notes + list(choice.notes)


def _mean_cycle(demo: Trajectory, period: float, mu: np.ndarray) -> np.ndarray:
    """The demonstration's mean cycle in the tangent space at ``mu`` on the phase grid (m, 3)."""
    phi = 2.0 * np.pi * demo.t_s / period
    return mean_cycle_on_grid(phi, quat.log_mu(demo.q_wxyz, mu), period / demo.median_step_s)


def agreed_periods(
    names: list[str], find: Callable[[int], tuple[float, list]]
) -> tuple[list[float], list[Message]]:
    """Each demonstration's period, ``find(i) -> (period_s, notes)`` for demonstration ``i``
    (its refusal and its notes prefixed with ``names[i]``), refused when they differ by more
    than :data:`MAX_PERIOD_SPREAD` (one model replays one period): the step every kind of
    demonstration combines by."""
    periods, notes = [], []
    for i, name in enumerate(names):
        try:
            p, more = find(i)
        except InputError as exc:
            raise exc.prefixed(f"{name}: ") from None
        periods.append(p)
        notes.extend(Message(f"{name}: {getattr(n, 'template', n)}") for n in more)
    spread = max(periods) / min(periods) - 1.0
    if spread > MAX_PERIOD_SPREAD:
        listed = ", ".join(f"{n} {p:.4g} s" for n, p in zip(names, periods, strict=True))
        raise InputError(
            f"the demonstrations' periods differ by {100 * spread:.0f} % ({listed}), more than "
            f"{100 * MAX_PERIOD_SPREAD:.0f} %: one model replays one period; fit them "
            f"separately, or give {option('period')} to fit them all at one"
        )
    return periods, notes


def aligned_shifts(cycles: list[np.ndarray]) -> list[float]:
    """The phase (rad) each demonstration's mean cycle (on the alignment grid, see
    :func:`mean_cycle_on_grid`) is moved by to match the first's (0 for the first)."""
    return [0.0] + [best_shift(cycles[0], c) for c in cycles[1:]]


def mean_cycle_on_grid(phi: np.ndarray, y: np.ndarray, per_cycle: float) -> np.ndarray:
    """The mean cycle of samples ``y`` (n, d) at phases ``phi`` (rad) on the alignment's phase
    grid (m, d): a Fourier series of at most ten harmonics (its shape, for the alignment)."""
    k = max(1, min(_HARMONICS, int((per_cycle - 1) // 2)))
    coef = fourier.fit(phi, y, k)
    return fourier.evaluate_grid(coef, _GRID)


def stitched_phases(phases: list[np.ndarray]) -> list[np.ndarray]:
    """Each demonstration's phase (rad, its own ``2 pi t / T`` less its shift) moved by whole
    turns so that the demonstrations follow one another, every phase increasing."""
    out, turn = [], 0.0
    for phi in phases:
        phi = phi + turn - 2.0 * np.pi * np.floor(phi[0] / (2.0 * np.pi))
        turn = 2.0 * np.pi * np.ceil(phi[-1] / (2.0 * np.pi) + 1.0)
        out.append(phi)
    return out


def combined_period(
    names: list[str],
    samples: list[int],
    periods: list[float],
    shifts: list[float],
    weights: list[float] | None = None,
) -> tuple[float, Message]:
    """The period a combined model replays (the mean of the demonstrations', weighted by
    ``weights``: their spans; else their samples) and the note that says how each was
    combined."""
    weights = np.array(samples if weights is None else weights, dtype=float)
    model_period = float(np.sum(weights * np.array(periods)) / np.sum(weights))
    note = Message(
        f"combined {len(names)} demonstrations ("
        + ", ".join(
            f"{name}: {n} samples, period {T:.6g} s, phase {np.degrees(s):+.1f} deg"
            for name, n, T, s in zip(names, samples, periods, shifts, strict=True)
        )
        + f"), aligned to the first; replayed at {model_period:.6g} s"
    )
    return model_period, note


def best_shift(reference: np.ndarray, cycle: np.ndarray) -> float:
    """The phase ``s`` (rad) maximising ``sum <reference(phi), cycle(phi + s)>`` (parabolic
    refinement of the best grid shift)."""
    spec = np.conj(np.fft.rfft(reference, axis=0)) * np.fft.rfft(cycle, axis=0)
    corr = np.fft.irfft(spec, n=len(reference), axis=0).sum(axis=1)
    k = int(np.argmax(corr))
    y0, y1, y2 = corr[k - 1], corr[k], corr[(k + 1) % len(corr)]
    denom = y0 - 2.0 * y1 + y2
    frac = 0.5 * (y0 - y2) / denom if denom < 0 else 0.0
    return 2.0 * np.pi * (k + float(np.clip(frac, -0.5, 0.5))) / len(reference)


def _own_order(
    phase: np.ndarray, zeta: np.ndarray, period: float, part: Trajectory, most: int
) -> int:
    """The harmonics generalised cross-validation chooses for one demonstration alone (at
    most ``most``, and half its samples a cycle)."""
    cap = max(1, min(most, int((period / part.median_step_s - 1) // 2)))
    gram, rhs, yy = fourier.normal_equations(phase, zeta, cap)
    selected = fourier.select_harmonics(gram, rhs, yy, len(phase))
    return cap if selected is None else int(selected[0])


def combine_demonstrations(
    demos: list[Trajectory],
    options: FitOptions | None = None,
    *,
    max_harmonics: int | None = None,
) -> Combined:
    """Several demonstrations of one rhythmic task as one set of phased samples.

    Parameters
    ----------
    demos : two or more validated trajectories (each sign-continuous)
    options : the fit's :class:`~pdmp_cli.core.options.FitOptions`: ``period`` (seconds for all
        of them, or None to estimate each one's) and ``segment`` (the segment rule, applied to
        each; see :mod:`pdmp_cli.core.rhythm.segment`) are read
    max_harmonics : when given, ``harmonics`` of the result is the most that cross-validation
        chooses for any one demonstration alone (up to this): the order of the combined fit
        (cross-validation over all the samples would take the demonstrations' differences,
        alike within each, for signal)

    Raises
    ------
    InputError
        A demonstration without a clear period; periods that differ by more than
        :data:`MAX_PERIOD_SPREAD` (each one named with its period).
    """
    if len(demos) < 2:
        raise InputError("expected two or more demonstrations to combine")
    names = [d.source or f"#{i + 1}" for i, d in enumerate(demos)]
    parts: list[Trajectory] = []

    def find(i: int) -> tuple[float, list]:
        part, p, more = _period_and_part(resample_uniform(demos[i]), options or FitOptions())
        parts.append(part)
        return p, more

    periods, notes = agreed_periods(names, find)
    # One hemisphere and one centre for all: a demonstration recorded as -q is the same motion.
    reference = quat.path_mean(parts[0].q_wxyz)
    for i, part in enumerate(parts):
        if float(quat.path_mean(part.q_wxyz) @ reference) < 0.0:
            parts[i] = replace(part, q_wxyz=-part.q_wxyz)
    mu = quat.path_mean(np.concatenate([p.q_wxyz for p in parts]))
    shifts = aligned_shifts([_mean_cycle(p, T, mu) for p, T in zip(parts, periods, strict=True)])
    from pdmp_cli.core.dmp.demo import own_samples

    pieces_q, pieces_p, own, orders, spans = [], [], [], [], []
    for demo, part, T, shift in zip(demos, parts, periods, shifts, strict=True):
        # Each demonstration's own samples at the phases of their own stamps: no slerp between
        # jittered stamps, and no interpolated samples from a slower demonstration (alike
        # neighbours that cross-validation would take for a cleaner signal).
        samples = own_samples(demo, part)
        if float(quat.path_mean(samples.q_wxyz) @ quat.path_mean(part.q_wxyz)) < 0.0:
            samples = replace(samples, q_wxyz=-samples.q_wxyz)
        phase = 2.0 * np.pi * samples.t_s / T - shift  # its phase psi is the first one's psi - s
        own.append(phase)
        spans.append(samples.duration_s + samples.median_step_s)
        pieces_q.append(samples.q_wxyz)
        pieces_p.append(samples.p_xyz)
        if max_harmonics is not None:
            zeta = quat.log_mu(samples.q_wxyz, mu)
            orders.append(_own_order(phase, zeta, T, part, max_harmonics))
    phases = stitched_phases(own)
    q = quat.make_continuous(np.concatenate(pieces_q))
    p_all = None
    if all(p is not None for p in pieces_p):
        p_all = np.concatenate(pieces_p)
    elif any(p is not None for p in pieces_p):
        notes.append("not every demonstration has positions: the model is orientation-only")
    model_period, note = combined_period(
        names, [len(x) for x in phases], periods, shifts, weights=spans
    )
    notes.append(note)
    combined = Trajectory(
        # Uniform, so that nothing resamples them: the times only order the samples, the
        # phases carry the motion (``duration_s`` and ``cycles`` say what they span).
        t_s=np.arange(len(q)) * min(p.median_step_s for p in parts),
        q_wxyz=q,
        notes=[n for d in demos for n in d.notes] + notes,
        p_xyz=p_all,
        source=" + ".join(d.source or f"#{i + 1}" for i, d in enumerate(demos)),
        sha256=hashlib.sha256("+".join(d.sha256 for d in demos).encode()).hexdigest(),
    )
    return Combined(
        harmonics=max(orders) if orders else None,
        duration_s=float(sum(spans)),
        cycles=int(sum(max(1, round(span / T)) for span, T in zip(spans, periods, strict=True))),
        traj=combined,
        phase=np.concatenate(phases),
        period_s=model_period,
        periods_s=periods,
        shifts_rad=shifts,
        source="given" if options is not None and options.period is not None else "estimated",
        inputs=[(d.source, d.sha256, len(d)) for d in demos],
    )
