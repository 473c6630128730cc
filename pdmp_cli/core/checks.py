"""Checks of a generated (or any) orientation trajectory: unit norm, sign continuity, time order."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CheckReport", "CheckResult", "check_trajectory"]


@dataclass(frozen=True)
class CheckResult:
    """One check: its name, whether it passed, and the worst row (0-based) with its value."""

    name: str
    ok: bool
    worst_row: int | None
    worst_value: float
    expected: str


@dataclass(frozen=True)
class CheckReport:
    """All checks of one trajectory; ``ok`` only when every check passed."""

    samples: int
    results: tuple[CheckResult, ...]

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.results)


def check_trajectory(t: np.ndarray, q_wxyz: np.ndarray, *, tol: float = 1e-9) -> CheckReport:
    """Check unit norm (``| |q| - 1 | <= tol``), sign continuity (``q_t . q_{t+1} >= 0``), finite
    values and strictly increasing time.

    Parameters
    ----------
    t : ndarray, shape (n,), seconds (any numeric dtype)
    q_wxyz : ndarray, shape (n, 4), w x y z, as read (not normalised)
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q_wxyz, dtype=float)
    results = []

    finite = np.all(np.isfinite(q), axis=1) & np.isfinite(t)
    bad = np.flatnonzero(~finite)
    results.append(
        CheckResult(
            "finite",
            len(bad) == 0,
            int(bad[0]) if len(bad) else None,
            float(len(bad)),
            "no NaN or infinite values",
        )
    )
    dev = np.abs(np.linalg.norm(np.where(np.isfinite(q), q, 0.0), axis=1) - 1.0)
    dev[~finite] = np.inf
    worst = int(np.argmax(dev)) if len(dev) else None
    results.append(
        CheckResult(
            "unit norm",
            bool(np.all(dev <= tol)),
            worst,
            float(dev[worst]) if worst is not None else 0.0,
            f"| |q| - 1 | <= {tol:g}",
        )
    )
    if len(q) >= 2:
        dots = np.einsum("ij,ij->i", q[1:], q[:-1])
        dots = np.where(np.isfinite(dots), dots, -np.inf)
        w = int(np.argmin(dots))
        results.append(
            CheckResult(
                "sign continuity",
                bool(np.all(dots >= 0.0)),
                w + 1,
                float(dots[w]),
                "q_t . q_t+1 >= 0",
            )
        )
        dt = np.diff(t)
        dt = np.where(np.isfinite(dt), dt, -np.inf)
        w = int(np.argmin(dt))
        results.append(
            CheckResult(
                "monotonic time",
                bool(np.all(dt > 0.0)),
                w + 1,
                float(dt[w]),
                "time strictly increasing",
            )
        )
    return CheckReport(samples=len(q), results=tuple(results))
