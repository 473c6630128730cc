"""Brent's minimisation of a function of one variable on an interval, without derivatives.

Golden-section steps, replaced by parabolic interpolation through the three best points whenever
the parabola's minimum falls well inside the bracket and the step shrinks fast enough (R. P.
Brent, *Algorithms for Minimization without Derivatives*, 1973, ch. 5). In numpy-free Python: the
period refinement calls it with a Fourier fit as the function, and importing ``scipy.optimize``
for it would cost more than the work.
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["minimize_bounded"]

_GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))  # 0.381966...
_SQRT_EPS = math.sqrt(2.220446049250313e-16)


def minimize_bounded(
    f: Callable[[float], float], lo: float, hi: float, *, xatol: float, max_evals: int = 500
) -> float:
    """The ``x`` in ``[lo, hi]`` where ``f`` is least (a local minimum for a multimodal ``f``),
    to within ``xatol`` (plus a relative ``sqrt(eps)``)."""
    if not lo < hi:
        raise ValueError(f"expected lo < hi, got {lo}, {hi}")
    a, b = lo, hi
    x = w = v = a + _GOLDEN * (b - a)  # best, second best, previous second best
    fx = fw = fv = f(x)
    step = last = 0.0  # the step taken, and the one before it
    evals = 1
    while evals < max_evals:
        mid = 0.5 * (a + b)
        tol = _SQRT_EPS * abs(x) + xatol / 3.0
        if abs(x - mid) <= 2.0 * tol - 0.5 * (b - a):
            break
        parabolic = False
        if abs(last) > tol:
            # Parabola through (x, fx), (w, fw), (v, fv): its vertex is x + p / q.
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            if abs(p) < abs(0.5 * q * last) and q * (a - x) < p < q * (b - x):
                last, step = step, p / q
                parabolic = True
                u = x + step
                if u - a < 2.0 * tol or b - u < 2.0 * tol:  # too near an end: a minimal step
                    step = tol if mid >= x else -tol
        if not parabolic:
            last = (a - x) if x >= mid else (b - x)
            step = _GOLDEN * last
        u = x + (step if abs(step) >= tol else math.copysign(tol, step if step else 1.0))
        fu = f(u)
        evals += 1
        if fu <= fx:
            if u >= x:
                a = x
            else:
                b = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu
    return x
