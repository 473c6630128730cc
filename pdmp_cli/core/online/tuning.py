"""A follower's tuning: every rate, bound and threshold of :mod:`.follow` (what it estimates,
how fast it may play, when ``locked`` holds), each with the reason for its value."""

from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi

ON_STOP = ("hold", "continue")
"""What the output does when the input stops moving: come to rest, or keep the last rhythm."""

FORCING_TABLE = 16384
"""Phase samples per cycle of the forcing table a follower interpolates."""

STIFFNESS_TABLE = 4096
"""Phase samples per cycle of a carried stiffness profile's limit cycle (tangent coordinates,
linearly interpolated: within ~1e-6, affine-invariant, of the cycle for the sample profile)."""

PHASE_STEP = 0.02
"""Largest DMP integration step in phase (rad): ``sqrt(alpha_z beta_z) * 0.02 = 0.48`` at the
defaults, where classical Runge-Kutta is accurate to ~1e-6 of the step's motion."""

STIFF_STEP = 0.48
"""... and in general ``STIFF_STEP / sqrt(alpha_z beta_z)`` (stiffer gains, shorter steps)."""


def phase_step_for(hp: dict) -> float:
    """The DMP's largest integration step in phase (rad) for its gains ``hp``."""
    stiff = math.sqrt(max(float(hp["alpha_z"]) * float(hp["beta_z"]), 1e-300))
    return min(PHASE_STEP, STIFF_STEP / stiff)


MAX_GAP_CYCLES = 4.0
"""A phase advance longer than this many cycles is stepped as this many cycles plus the
remainder: the DMP is on its limit cycle, so whole cycles change nothing."""

FREQUENCY_RANGE = (0.25, 4.0)
"""The estimate and the played rate are held within this range of multiples of the model's
frequency (the played rate may also slow to 0)."""

UPDATES_PER_CYCLE = 16
"""Estimates per cycle of the rhythm (at most one per input row)."""

GLOBAL_EVERY = 8
"""Every this many estimates, all frequencies are searched again (else five around the last)."""

PLAY_SUBSTEPS = 64
"""Integration substeps of the played phase per cycle (rows further apart are split)."""

LOOP_GAIN = 3.0 / math.pi
"""Phase correction rate per radian of phase error, in units of the rhythm's Omega: a time
constant of a sixth of a cycle."""

SLEW = 0.5
"""Largest change of the played rate per second, in units of ``Omega^2``: from rest to a rhythm
(or back) in ``2 / Omega`` s, a third of a cycle."""

BLEND_MIN_CYCLES = 0.5
"""The start's blend from the input to the model's cycle lasts at least this many model periods."""

BLEND_SPEED = 0.5
"""... and adds at most this share of the model's largest angular speed."""

USE_R2 = 0.7
DRIVE_GAIN = (0.1, 10.0)
"""A whole-cycle estimate drives the phase when it explains this share of the input's motion,
the input's amplitude within this range of the model's (a model fitted to cycles that spread has
a mean cycle several times smaller than each of them)."""

START_CYCLES = 1.25
"""Start-up estimates are tried until the input has lasted this many model periods."""

START_RESIDUAL = 0.3
"""A start-up estimate drives the phase when its residual is below this share of the model's
spread."""

LOCK_R2 = 0.9
LOCK_GAIN = (0.5, 2.0)
LOCK_RESIDUAL = 0.35
LOCK_SAMPLES = 8.0
LOCK_STEADY = 0.05
LOCK_PHASE = 0.15
"""``locked`` needs: R^2, amplitude gain, residual (share of the model's spread), samples per
cycle, the last half cycle's frequency estimates within this share of their straight line,
played phase within this of the estimate (rad; the played rate then differs from the estimate by
at most ``LOOP_GAIN`` times it)."""

LOCK_AFTER = 0.25
"""``locked`` is gained once every condition has held for this many cycles, and lost at once."""

LOCK_MISFIT = 0.5
MISFIT_CYCLES = 0.125
MISFIT_SAMPLES = 256
"""... and the input's RMS misfit to the model at the estimated phase, over about this many
cycles (relative to the model's spread at the window's gain, sampled at most ``MISFIT_SAMPLES``
times a cycle), below ``LOCK_MISFIT``."""

STILL = 0.05
"""The input is still when its spread over half a period is below this share of the model's (or
half the model's own least spread over half a period, if that is smaller)."""

MAX_STEP_S = 1e6
"""Longest time between two rows (s, 11.6 days): a later stamp is a bad row, not a gap."""

TREND_PHASE = 1.0 / 12.0
"""A window's phase lags its end by this times ``dOmega/dt W^2`` on a steadily changing rhythm."""

TREND_SCATTER = 0.01
"""The trend is used while the last cycle's frequency estimates lie within this share of a
straight line (a settling estimate is not a drift)."""

LEAD_SLEW = 0.5
"""The lead's phase offset changes at most at this share of the rhythm's rate."""

RATE_ROWS = 16
MIN_ROWS_PER_PERIOD = 4
"""The median step of the first ``RATE_ROWS`` rows must give at least this many rows per model
period: slower, the model's cycle cannot be followed (refused)."""

NORM_TOLERANCE = 0.01
"""An input quaternion whose norm is farther than this from 1 is refused."""
