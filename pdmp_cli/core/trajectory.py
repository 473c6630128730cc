"""The canonical trajectory every reader produces and every model consumes.

A :class:`Trajectory` holds times in seconds from its first sample (``t_s``, float64, strictly
increasing) and unit quaternions ``q_wxyz`` (w x y z, sign-continuous). Readers hand raw columns to
:func:`trajectory_from_samples`, which validates them and reports what it repaired.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from pdmp_cli.core import stats
from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.rotations import quaternion as quat

__all__ = [
    "MIN_SAMPLES",
    "NEAR_UNIT_TOL",
    "Trajectory",
    "as_trajectory",
    "crop",
    "is_uniform",
    "resample_uniform",
    "trajectory_from_samples",
]

MIN_SAMPLES = 8
"""Fewest samples pdmp fits a periodic movement to."""

NEAR_UNIT_TOL = 1e-2
"""Quaternions with ``| |q| - 1 | <= NEAR_UNIT_TOL`` are normalised; farther ones are refused."""


@dataclass(frozen=True)
class Trajectory:
    """An orientation trajectory.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Seconds from the first sample, strictly increasing, ``t_s[0] == 0``.
    q_wxyz : ndarray, shape (n, 4)
        Unit quaternions, w x y z, sign-continuous (``q_t . q_{t+1} >= 0``).
    notes : list of str
        What was repaired on the way in (normalised rows, dropped rows, sign flips), for the user.
    p_xyz : ndarray, shape (n, 3), or None
        Positions where the source has them (metres, same frame as the orientation).
    source : str
        Where it was read from (a file name, ``-``), or ``""`` for arrays; a model's provenance.
    sha256 : str
        SHA-256 of the source's bytes (``""``: of the arrays, computed when fitted).
    start_s : float
        Recording time of the first sample: seconds from the recording's first sample or message,
        whether or not that one was dropped (what ``--start``/``--end`` count from); 0 unless
        rows were dropped at the start or the trajectory was cropped.
    """

    t_s: np.ndarray
    q_wxyz: np.ndarray
    notes: list[str] = field(default_factory=list)
    p_xyz: np.ndarray | None = None
    source: str = ""
    sha256: str = ""
    start_s: float = 0.0

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, seconds."""
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def median_step_s(self) -> float:
        """Median sample spacing, seconds."""
        return float(stats.median(np.diff(self.t_s)))


def as_trajectory(
    data: Trajectory | tuple | np.ndarray, q_wxyz: np.ndarray | None = None
) -> Trajectory:
    """A :class:`Trajectory` from one, or from arrays validated by
    :func:`trajectory_from_samples`: ``(t_s, q_wxyz)``, ``(t_s, q_wxyz, p_xyz)``, or ``t_s`` with
    ``q_wxyz`` given separately (seconds; w x y z)."""
    if isinstance(data, Trajectory):
        if q_wxyz is not None:
            raise InputError("give a Trajectory or (t_s, q_wxyz) arrays, not both")
        return data
    if q_wxyz is None:
        if not isinstance(data, tuple) or len(data) not in (2, 3):
            raise InputError(
                "expected a Trajectory, (t_s, q_wxyz) or (t_s, q_wxyz, p_xyz); got "
                f"{type(data).__name__}"
            )
        t, q, *rest = data
        p = rest[0] if rest else None
    else:
        t, q, p = data, q_wxyz, None
    t = np.asarray(t)
    q = np.asarray(q, dtype=float)
    if t.ndim != 1 or q.shape != (len(t), 4):
        raise InputError(
            f"expected t_s of shape (n,) and q_wxyz of shape (n, 4), got {t.shape} and {q.shape}"
        )
    return trajectory_from_samples(
        t.astype(float), q, p_xyz=None if p is None else np.asarray(p, dtype=float)
    )


def _rows(idx: np.ndarray, offset: int | np.ndarray, limit: int = 5) -> str:
    labels = idx + offset if np.ndim(offset) == 0 else np.asarray(offset)[idx]
    shown = ", ".join(str(int(i)) for i in labels[:limit])
    more = f" and {len(idx) - limit} more" if len(idx) > limit else ""
    return f"{shown}{more}"


def trajectory_from_samples(
    t: np.ndarray,
    q_wxyz: np.ndarray,
    *,
    drop_invalid: bool = False,
    row_offset: int | np.ndarray = 0,
    min_samples: int = MIN_SAMPLES,
    p_xyz: np.ndarray | None = None,
    origin: float | int | None = None,
) -> Trajectory:
    """Validate raw samples and build a :class:`Trajectory`.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Timestamps: int64 nanoseconds, or float seconds. Subtracted from the first kept sample
        before any conversion to float, so int64 nanoseconds keep their precision.
    q_wxyz : ndarray, shape (n, 4)
        Quaternions, w x y z, any sign, near unit norm.
    drop_invalid : bool
        Drop rows with non-finite values, zero or far non-unit norms, and non-increasing time,
        instead of refusing them.
    row_offset : int or ndarray of shape (n,)
        Added to row indices in messages so they match the user's file (e.g. 2 for a CSV with a
        header line, counting from 1), or the line number of every row.
    min_samples : int
        Fewest samples accepted after dropping.
    p_xyz : ndarray, shape (n, 3), or None
        Positions, validated (finite) and kept alongside.
    origin : float or int or None
        The recording's first time (in ``t``'s unit), kept or dropped: the trajectory's
        ``start_s`` is its first kept sample's time from there (:func:`crop` counts from it).
        None: the first kept sample is the origin.

    Raises
    ------
    InputError
        Naming the offending rows and what was expected.
    """
    t = np.asarray(t)
    q = np.asarray(q_wxyz, dtype=float)
    notes: list[str] = []
    if q.ndim != 2 or q.shape[1] != 4 or t.shape != (len(q),):
        raise InputError(
            f"expected n timestamps and n x 4 quaternions, got {t.shape} and {q.shape}"
        )
    if len(t) == 0:
        raise InputError("no samples")
    keep = np.ones(len(t), dtype=bool)

    def reject(mask: np.ndarray, what: str) -> None:
        bad = np.flatnonzero(mask & keep)
        if len(bad) == 0:
            return
        if not drop_invalid:
            raise InputError(
                f"{len(bad)} row(s) with {what} (row {_rows(bad, row_offset)}); "
                f"use {option('drop_invalid', True)} to drop them"
            )
        keep[bad] = False
        notes.append(f"dropped {len(bad)} row(s) with {what} (row {_rows(bad, row_offset)})")

    p = None if p_xyz is None else np.asarray(p_xyz, dtype=float)
    if p is not None and p.shape != (len(q), 3):
        raise InputError(f"expected n x 3 positions, got {p.shape}")
    t_float_ok = np.isfinite(t) if np.issubdtype(t.dtype, np.floating) else np.ones(len(t), bool)
    finite = np.all(np.isfinite(q), axis=1) & t_float_ok
    if p is not None:
        finite &= np.all(np.isfinite(p), axis=1)
    reject(~finite, "missing, NaN or infinite values")
    # (No zero-filled copy of a clean recording: the same norms, one array less at 1e6 rows.)
    norms = np.linalg.norm(q if finite.all() else np.where(np.isfinite(q), q, 0.0), axis=1)
    reject(norms < 1e-9, "a zero-norm quaternion")
    reject(
        np.abs(norms - 1.0) > NEAR_UNIT_TOL,
        f"a quaternion norm farther than {NEAR_UNIT_TOL:g} from 1",
    )
    # Time must increase strictly; with dropping, keep each row that is later than all kept ones.
    kept_idx = np.flatnonzero(keep)
    if len(kept_idx):
        tk = t[kept_idx]
        prev_max = np.maximum.accumulate(tk)
        bad_time = np.zeros(len(t), dtype=bool)
        bad_time[kept_idx[1:]] = tk[1:] <= prev_max[:-1]
        what = "time not after the previous row (non-monotonic or duplicate)"
        if 2 * int(np.count_nonzero(tk[1:] == tk[:-1])) > len(tk):
            example = float(tk[len(tk) // 2])
            what += (
                f"; most repeat the one before (e.g. {example:.10g}): times written with too few "
                "digits for the steps between them?"
            )
        reject(bad_time, what)

    if not keep.all():  # (a clean recording is not copied)
        q = q[keep]
        t = t[keep]
        p = None if p is None else p[keep]
    if np.issubdtype(t.dtype, np.integer) and len(t) >= 2:
        # In Python integers: int64 ``t - t[0]`` would wrap around beyond 292 years.
        span = int(t[-1]) - int(t[0])
        if span > MAX_SPAN_NS:
            rows = np.flatnonzero(keep)
            raise InputError(
                f"time stamps span {span / 3.15576e16:.3g} years (row {_rows(rows[:1], row_offset)}"
                f" to row {_rows(rows[-1:], row_offset)}): not one recording; a stamp is "
                "corrupt, or the time column is not nanoseconds"
            )
    if len(t) < min_samples:
        raise InputError(f"too few samples: expected at least {min_samples}, got {len(t)}")
    norms = norms if len(norms) == len(q) else norms[keep]
    # Every row is normalised; only deviations beyond text rounding are worth a note.
    off_unit = np.abs(norms - 1.0) > 1e-6
    if np.any(off_unit):
        notes.append(
            f"normalised {int(off_unit.sum())} quaternion(s) with norms up to "
            f"{np.max(np.abs(norms - 1.0)):.2g} from 1"
        )
    continuous = q / norms[:, None]
    signs = quat.continuity_signs(continuous)
    continuous *= signs[:, None]  # in place: the values of quat.make_continuous
    flips = int(np.count_nonzero(signs < 0.0))
    if flips:
        notes.append(f"flipped the sign of {flips} quaternion(s) for continuity (q and -q agree)")
    # Times from the first kept sample, subtracted in the raw unit (int64 ns keep precision).
    scale = 1e-9 if np.issubdtype(t.dtype, np.integer) else 1.0
    t_s = (t - t[0]).astype(float) * scale
    start_s = 0.0 if origin is None else float(t[0] - t.dtype.type(origin)) * scale
    if len(t_s) >= 2:
        step = float(stats.median(np.diff(t_s)))
        if not step >= MIN_STEP_S:  # subnormal stamps, or a unit read wrong
            raise InputError(
                f"time steps of {step:.3g} s (the median): below {MIN_STEP_S:g} s no recording "
                f"is sampled, so these times are not seconds; say their unit with "
                f"{option('time_unit')}"
            )
    return Trajectory(t_s=t_s, q_wxyz=continuous, notes=notes, p_xyz=p, start_s=start_s)


MAX_SPAN_NS = 100 * 31_557_600 * 10**9
"""Longest span of integer (nanosecond) stamps one trajectory may have: a century."""

MIN_STEP_S = 1e-9
"""The smallest median sample step (s) a trajectory may have: one nanosecond."""


def is_uniform(t_s: np.ndarray, rtol: float = 1e-3) -> bool:
    """Whether sample spacing deviates from its median by at most ``rtol`` (relative)."""
    d = np.diff(t_s)
    med = stats.median(d)
    return bool(np.max(np.abs(d - med)) <= rtol * med)


def resample_uniform(traj: Trajectory, step_s: float | None = None) -> Trajectory:
    """Resample by slerp onto a uniform grid from ``t_s[0]`` with the median (or given) step."""
    step = traj.median_step_s if step_s is None else step_s
    n = int(np.floor(traj.duration_s / step + 1e-9)) + 1
    t_new = np.arange(n) * step
    q_new = quat.slerp_resample(traj.t_s, traj.q_wxyz, t_new)
    p_new = None
    if traj.p_xyz is not None:
        p_new = np.column_stack([np.interp(t_new, traj.t_s, c) for c in traj.p_xyz.T])
    return replace(traj, t_s=t_new, q_wxyz=q_new, notes=list(traj.notes), p_xyz=p_new)


def crop(traj: Trajectory, start_s: float | None, end_s: float | None) -> Trajectory:
    """Keep samples with ``start_s <= t <= end_s`` in recording time (seconds from the
    recording's first sample or message: ``traj.start_s + traj.t_s``); time restarts at the first
    kept sample, whose recording time becomes the result's ``start_s``."""
    lo = -np.inf if start_s is None else start_s
    hi = np.inf if end_s is None else end_s
    if lo > hi:
        raise InputError(
            f"{option('start', start_s)} is after {option('end', end_s)}: expected start <= end"
        )
    rec = traj.start_s + traj.t_s
    keep = (rec >= lo - 1e-9) & (rec <= hi + 1e-9)  # 1 ns: bounds given as decimals
    if keep.sum() < MIN_SAMPLES:
        raise InputError(
            f"crop [{start_s}, {end_s}] s keeps {int(keep.sum())} samples of {len(traj)} "
            f"(recording spans {traj.start_s:.6g} to {rec[-1]:.6g} s); expected at least "
            f"{MIN_SAMPLES}"
        )
    t = traj.t_s[keep]
    return replace(
        traj,
        t_s=t - t[0],
        start_s=float(rec[keep][0]),
        q_wxyz=traj.q_wxyz[keep],
        notes=[*traj.notes, f"cropped to {int(keep.sum())} of {len(traj)} samples"],
        p_xyz=None if traj.p_xyz is None else traj.p_xyz[keep],
    )
