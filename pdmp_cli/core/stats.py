"""Order statistics of 1-D arrays: median and quantile, as numpy computes them.

``np.median`` and ``np.quantile`` import ``numpy.ma`` on their first call (~23 ms, a sixth of a
short ``pdmp phase``). These give numpy's results bit for bit for 1-D float input
(numpy's default ``linear`` quantile, its two-sided interpolation formula; NaN in, NaN out),
which ``tests/core/test_stats.py`` checks against numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["median", "quantile"]


def median(x: np.ndarray) -> float:
    """The median of a 1-D array (mean of the two middle values for an even count; NaN for an
    empty array, as numpy gives, without its warning)."""
    a = np.asarray(x, dtype=float).ravel()
    n = a.size
    if n == 0:
        return float("nan")
    k = n // 2
    part = np.partition(a, [k - 1, k, n - 1] if n % 2 == 0 and n > 1 else [k, n - 1])
    if np.isnan(part[-1]):
        return float("nan")
    if n % 2:
        return float(part[k])
    return float(np.mean(part[k - 1 : k + 1]))


def quantile(x: np.ndarray, q: float) -> float:
    """The ``q`` quantile (0 <= q <= 1) of a 1-D array, by linear interpolation between the
    order statistics at ``(n - 1) q`` (numpy's default method)."""
    a = np.asarray(x, dtype=float).ravel()
    n = a.size
    if n == 0:
        return float("nan")
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"quantile: q must be in [0, 1], got {q!r}")
    virtual = (n - 1) * q
    below = int(np.floor(virtual))
    above = min(below + 1, n - 1)
    below = min(below, n - 1)
    part = np.partition(a, sorted({0, below, above, n - 1}))
    if np.isnan(part[-1]):
        return float("nan")
    gamma = virtual - below
    lo, hi = part[below], part[above]
    diff = hi - lo
    return float(hi - diff * (1.0 - gamma) if gamma >= 0.5 else lo + diff * gamma)
