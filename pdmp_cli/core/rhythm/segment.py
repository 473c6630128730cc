"""The steady rhythmic part of a recording: where it repeats itself at the period.

Real recordings start still, move rhythmically and stop, or end with something that is not the
rhythm (the walking IMU's last seconds). :func:`rhythmic_segments` marks each sample *steady* when

* it repeats: its orientation is close to the one a period earlier or a period later (the better
  of the two, over lags within 5 % of the period, so a slightly drifting rhythm still repeats;
  a segment's first samples must match the period after them, its last ones the period before).
  Close means a mismatch (geodesic, RMS over a quarter period around the sample) at most
  :data:`MISMATCH_FACTOR` times the record's typical one (its :data:`REFERENCE_QUANTILE` quantile)
  and no larger than :data:`MISMATCH_FLOOR` of the motion's extent; and
* it moves: the rotation over a quarter period, averaged over one period, is at least
  :data:`STILL_FRACTION` of the record's busy level (its 90th percentile), so a still head, which
  repeats trivially, is not rhythm.

Runs of steady samples of at least :data:`MIN_SEGMENT_CYCLES` periods are the segments.
:func:`steady_window` picks the one a fit uses. The work is done on the record decimated to about
64 samples a period, so its cost does not grow with the sample rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pdmp_cli.core import stats
from pdmp_cli.core.rotations import quaternion as quat

__all__ = [
    "MIN_SEGMENT_CYCLES",
    "MISMATCH_FACTOR",
    "MISMATCH_FLOOR",
    "REFERENCE_QUANTILE",
    "STILL_FRACTION",
    "Segment",
    "rhythmic_segments",
    "steady_window",
]

MISMATCH_FACTOR = 3.0
"""A sample repeats when its mismatch with the neighbouring cycles is at most this many times the
record's typical mismatch..."""

MISMATCH_FLOOR = 0.02
"""...or at most this fraction of the motion's extent (its 95th-percentile distance from the path
mean): noise-free recordings have a typical mismatch near zero, which is no scale."""

REFERENCE_QUANTILE = 0.5
"""The typical mismatch: this quantile over the record (the median: most of a recording is its
rhythm; a lower quantile trimmed the walking bag's irregular but genuine gait cycles)."""

STILL_FRACTION = 0.2
"""A sample whose period-averaged quarter-period rotation is below this fraction of the busy level
is still."""

MIN_SEGMENT_CYCLES = 2.0
"""Shortest run of steady samples, in periods, that is a segment."""

BRIDGE_CYCLES = 0.5
"""Unsteady stretches of at most this many periods between two steady ones are bridged (one odd
cycle in a rhythm does not split it)."""

CLEAR_EDGE_CYCLES = 0.25
"""A head or tail left out of the steady window must be at least this many periods long to crop."""

_PER_PERIOD = 64  # decimated samples a period: the scale of the detection is a quarter period


@dataclass(frozen=True)
class Segment:
    """A steady rhythmic stretch of a record.

    Attributes
    ----------
    start_s, end_s : float, seconds on the record's own time axis (``t_s``)
    cycles : float, ``(end_s - start_s) / period_s``
    period_s : float, the period the stretch was found with, seconds
    """

    start_s: float
    end_s: float
    cycles: float
    period_s: float


def _moving_mean(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving mean over ``width`` samples, each edge window averaging what it holds."""
    width = max(1, min(width, len(x)))
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(len(x))
    lo = np.clip(i - width // 2, 0, len(x))
    hi = np.clip(lo + width, 0, len(x))
    lo = np.clip(hi - width, 0, len(x))
    return (c[hi] - c[lo]) / (hi - lo)


def _one_sided_rms(x: np.ndarray, width: int) -> np.ndarray:
    """RMS of ``x[i : i + width]`` (inf counted as pi) for each ``i``."""
    sq = np.where(np.isfinite(x), x, np.pi) ** 2
    c = np.concatenate([[0.0], np.cumsum(sq)])
    i = np.arange(len(x))
    hi = np.minimum(i + max(1, width), len(x))
    return np.sqrt((c[hi] - c[i]) / (hi - i))


def _runs(mask: np.ndarray) -> np.ndarray:
    """``(k, 2)`` start/stop indices of the runs of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return edges.reshape(-1, 2)


def _bridge(steady: np.ndarray, width: int) -> None:
    """Mark steady, in place, the interior unsteady runs of at most ``width`` samples."""
    for lo, hi in _runs(~steady):
        if lo > 0 and hi < len(steady) and hi - lo <= width:
            steady[lo:hi] = True


def _lag_mismatch(q: np.ndarray, lo: int, hi: int, lag: int) -> np.ndarray:
    """Geodesic distance of samples ``lo..hi-1`` to the ones ``lag`` later (``lag`` may be
    negative); pi where that sample is outside the record."""
    idx = np.arange(max(lo, 0), max(min(hi, len(q)), 0))
    other = idx + lag
    inside = (other >= 0) & (other < len(q))
    out = np.full(len(idx), np.pi)
    out[inside] = quat.geodesic_distance(q[idx[inside]], q[other[inside]])
    return out


def _edge(q: np.ndarray, at: int, lo: int, hi: int, lag: int, quarter: int, limit: float) -> int:
    """Where the rhythm starts (``lag > 0``) or ends (``lag < 0``, as an exclusive index) near
    ``at``, searched in ``lo..hi`` at full resolution: the first (last) sample that repeats a
    period on (back) and whose quarter period on (back) does too, in RMS. One sample alone may
    cross the still pose of a back-and-forth motion; the quarter period does not."""
    if lag > 0:
        d = _lag_mismatch(q, lo, hi + quarter, lag)
    else:  # mirror: the end of a run is the start of the reversed record's
        d = _lag_mismatch(q, lo - quarter, hi, lag)[::-1]
    rms = _one_sided_rms(d, quarter)
    ok = (d <= limit) & (rms <= limit)
    ok = ok[: hi - lo]
    if len(ok) == 0:  # no room to search: the edge stays where the run put it
        return min(max(at, lo), hi)
    pos = (at - lo) if lag > 0 else (hi - at)
    pos = min(max(pos, 0), len(ok) - 1)
    if ok[pos]:
        while pos > 0 and ok[pos - 1]:
            pos -= 1
    else:
        while pos < len(ok) - 1 and not ok[pos]:
            pos += 1
    return lo + pos if lag > 0 else hi - pos


def rhythmic_segments(t_s: np.ndarray, q_wxyz: np.ndarray, period_s: float) -> list[Segment]:
    """The steady rhythmic segments of a uniformly sampled record, in time order.

    Parameters
    ----------
    t_s : ndarray, shape (n,), uniform, seconds
    q_wxyz : ndarray, shape (n, 4), unit quaternions, w x y z
    period_s : float, the rhythm's period, seconds

    Returns
    -------
    list of Segment; empty when no stretch of :data:`MIN_SEGMENT_CYCLES` periods is steady (or
    the record is shorter than that).
    """
    n = len(t_s)
    dt = float(stats.median(np.diff(t_s))) if n > 1 else 0.0
    if n < 2 or not dt > 0 or period_s * MIN_SEGMENT_CYCLES > t_s[-1] - t_s[0] + dt:
        return []
    stride = max(1, int((period_s / dt) // _PER_PERIOD))
    q = q_wxyz[::stride]

    lag = period_s / (dt * stride)
    nd = len(q)
    forward = np.full(nd, np.inf)
    backward = np.full(nd, np.inf)
    for k in sorted({round(lag * f) for f in (0.95, 0.975, 1.0, 1.025, 1.05)}):
        if not 1 <= k < nd:
            continue
        d = quat.geodesic_distance(q[:-k], q[k:])
        np.minimum(forward[:-k], d, out=forward[:-k])
        np.minimum(backward[k:], d, out=backward[k:])
    mismatch = np.minimum(forward, backward)
    mismatch[~np.isfinite(mismatch)] = np.pi  # a record shorter than a period on both sides
    error = np.sqrt(_moving_mean(mismatch**2, round(lag / 4)))
    extent = float(stats.quantile(quat.geodesic_distance(q, quat.path_mean(q)), 0.95))
    if extent == 0.0:
        return []
    limit = max(
        MISMATCH_FACTOR * float(stats.quantile(error, REFERENCE_QUANTILE)), MISMATCH_FLOOR * extent
    )
    # How far each sample moves in a quarter period (not the per-step speed, which noise
    # dominates at a high sample rate), averaged over a period.
    quarter = max(1, round(lag / 4))
    travel = np.zeros(nd)
    travel[:-quarter] = quat.geodesic_distance(q[:-quarter], q[quarter:])
    travel[-quarter:] = travel[-2 * quarter : -quarter] if nd > 2 * quarter else 0.0
    activity = _moving_mean(travel, round(lag))
    busy = float(stats.quantile(activity, 0.9))
    moving = activity >= STILL_FRACTION * busy
    steady = (error <= limit) & moving
    _bridge(steady, round(lag * BRIDGE_CYCLES))
    # The smoothing blurs each boundary by up to half a period: place it at full resolution
    # with the exact lag (the 5 % tolerance would let a still sample match a nearby phase).
    runs = _runs(steady) * stride
    full = max(1, round(period_s / dt))
    reach, quarter = max(1, full // 2), max(1, full // 4)
    segments = []
    for r, (lo, hi) in enumerate(runs):
        hi = min(hi - stride + 1, n)  # exclusive, at full resolution
        floor = 0 if r == 0 else int(runs[r - 1][1])
        ceil = n if r + 1 == len(runs) else int(runs[r + 1][0])
        first = _edge(q_wxyz, lo, max(floor, lo - reach), min(hi, lo + reach), full, quarter, limit)
        last = _edge(
            q_wxyz, hi, max(first + 1, hi - reach), min(ceil, hi + reach), -full, quarter, limit
        )
        if last - first < 2:
            continue
        start, end = float(t_s[first]), float(t_s[last - 1])
        if end - start >= MIN_SEGMENT_CYCLES * period_s:
            segments.append(Segment(start, end, (end - start) / period_s, period_s))
    return segments


def steady_window(
    t_s: np.ndarray, q_wxyz: np.ndarray, period_s: float, *, min_cycles: float
) -> Segment | None:
    """The window a fit keeps: the longest steady segment, when the record has a clear
    non-rhythmic head or tail (at least :data:`CLEAR_EDGE_CYCLES` periods) around it and the
    segment holds at least ``min_cycles`` cycles; otherwise None (fit everything)."""
    segments = rhythmic_segments(t_s, q_wxyz, period_s)
    if not segments:
        return None
    best = max(segments, key=lambda s: s.end_s - s.start_s)
    head = best.start_s - float(t_s[0])
    tail = float(t_s[-1]) - best.end_s
    if best.cycles < min_cycles or max(head, tail) < CLEAR_EDGE_CYCLES * period_s:
        return None
    return best
