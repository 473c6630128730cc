"""The rhythm of SPD profiles: the period rule on their whitened tangent coordinates, the
adaptive oscillator's phase, and several profiles combined on one phase (the orientation rules,
on the SPD chart)."""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING

import numpy as np

from pdmp_cli.core import stats
from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.spd.geometry import distance_of_coordinates, karcher_mean, log_at, sqrtm

if TYPE_CHECKING:
    from pdmp_cli.core.methods.spd import SpdDemo

__all__ = ["combine_profiles", "digest", "profile_period", "sample_phase"]


def profile_period(t: np.ndarray, xi: np.ndarray, step: float):
    """``(period, source, confidence, notes)`` of a profile given without a period: the
    period rule (:mod:`pdmp_cli.core.rhythm.period_rule`) on its whitened tangent coordinates
    ``xi``, distances affine-invariant."""
    from pdmp_cli.core.rhythm.period_rule import Chart, choose_period
    from pdmp_cli.core.rhythm.phase import estimate_signal_period

    extent = float(np.max(np.linalg.norm(xi, axis=1)))  # |xi|: the distance from the mean
    still = "no change: the matrix is constant, so there is no cycle to learn"
    if not extent > 1e-12:
        raise InputError(still)

    def estimate():
        uniform = np.arange(len(t)) * step
        resampled = np.column_stack(
            [np.interp(uniform + t[0], t, xi[:, j]) for j in range(xi.shape[1])]
        )
        # The mean removed but no linear trend: over a whole number of cycles the trend fit of
        # a periodic signal is not zero, and removing it biased the period (7e-5 relative on
        # the sample profile, against 1e-8 without).
        return estimate_signal_period(uniform, resampled - resampled.mean(axis=0), detrend=False)

    choice = choose_period(
        Chart(
            estimate=estimate,
            closure=lambda: (float(distance_of_coordinates(xi[0], xi[-1])), extent),
            span_s=float(t[-1] - t[0]),
            step_s=step,
            unit="(affine-invariant)",
            subject="profile",
            thing="profile",
            still=still,
            crop=False,
        )
    )
    return choice.period_s, choice.source, choice.confidence, choice.notes


def sample_phase(demo: SpdDemo, period_s: float | None = None) -> tuple[np.ndarray, float]:
    """The adaptive oscillator's phase at every sample of an SPD profile (rad, unwrapped) and
    the period it settled on (s): what ``fit --method spd --phase oscillator`` fits with.

    The oscillator (:func:`pdmp_cli.core.rhythm.phase.signal_oscillator_phase`) is driven by the
    profile's tangent coordinates at its Karcher mean, resampled to a uniform grid, from
    ``period_s`` (default: the estimate of :meth:`SpdDmp.fit`, which must come from several
    cycles), twice (:func:`pdmp_cli.core.rhythm.phase.fitting_phase`: the second pass starts
    locked); the replay period is its mean frequency over the second half of the record.
    """
    from pdmp_cli.core.rhythm.phase import fitting_phase

    t = np.asarray(demo.t_s, dtype=float)
    k = np.asarray(demo.k, dtype=float)
    if len(t) < 16 or not np.all(np.diff(t) > 0):
        raise InputError("time: expected at least 16 strictly increasing timestamps")
    xi = log_at(sqrtm(karcher_mean(k)), k)
    step = stats.median(np.diff(t))
    if period_s is None:
        period_s, source, _, _ = profile_period(t, xi, step)
        if source != "estimated":
            raise InputError(
                "the oscillator needs a start period and the profile reads as one closed "
                f"cycle: give {option('period')}"
            )
    uniform = t[0] + np.arange(max(2, int((t[-1] - t[0]) / step) + 1)) * step
    signal = np.column_stack([np.interp(uniform, t, xi[:, j]) for j in range(xi.shape[1])])
    phase, settled = fitting_phase(uniform - t[0], signal - signal.mean(axis=0), period_s)
    return np.interp(t, uniform, phase), settled


def digest(demo: SpdDemo) -> str:
    """The demonstration's file digest, else one of its arrays."""
    if demo.sha256:
        return demo.sha256
    t, k = np.asarray(demo.t_s, dtype=float), np.asarray(demo.k, dtype=float)
    return hashlib.sha256(t.tobytes() + k.tobytes()).hexdigest()


def combine_profiles(
    demos: list[SpdDemo],
    times: list[np.ndarray],
    xis: list[np.ndarray],
    steps: list[float],
    period: float | None,
) -> tuple[float, np.ndarray, list[Message]]:
    """The model period and every sample's aligned phase (increasing over the demonstrations,
    one after another) of several profiles, by the orientation rule
    (:func:`pdmp_cli.core.dmp.combine.combine_demonstrations`): each one's period (estimated, or
    ``period``; one closed cycle refused), periods within ``MAX_PERIOD_SPREAD``, phases
    aligned to the first's by the cross-correlation of the mean cycles, the period the
    sample-weighted mean."""
    from pdmp_cli.core.dmp.combine import (
        agreed_periods,
        aligned_shifts,
        combined_period,
        mean_cycle_on_grid,
        stitched_phases,
    )

    def find(i: int) -> tuple[float, list]:
        if period is not None:
            return float(period), []
        p, source, _, more = profile_period(times[i], xis[i], steps[i])
        if source == "one-cycle":
            raise InputError(
                "no period estimate (it reads as one closed cycle): to combine "
                f"demonstrations each must hold several cycles, or give {option('period')}"
            )
        return p, more

    periods, notes = agreed_periods([d.source for d in demos], find)
    shifts = aligned_shifts(
        [
            mean_cycle_on_grid(2.0 * np.pi * (t - t[0]) / p, xi, p / step)
            for t, xi, p, step in zip(times, xis, periods, steps, strict=True)
        ]
    )
    phases = stitched_phases(
        [
            2.0 * np.pi * (t - t[0]) / p - shift  # its phase psi is the first one's psi - s
            for t, p, shift in zip(times, periods, shifts, strict=True)
        ]
    )
    model_period, note = combined_period(
        [d.source for d in demos], [len(t) for t in times], periods, shifts
    )
    notes.append(note)
    return model_period, np.concatenate(phases), notes
