"""Truncated Fourier series of a periodic signal, fitted by least squares over all samples.

The demonstration's tangent signal is smoothed this way before differentiating: the fit averages
every cycle of a multi-cycle demo, closes a one-cycle demo smoothly at the wrap, and gives exact
phase derivatives (``d/dphi``) of the smoothed signal.
"""

from __future__ import annotations

import numpy as np

__all__ = ["design", "evaluate", "fit"]

_CHUNK = 65536


def design(phi: np.ndarray, harmonics: int) -> np.ndarray:
    """Columns ``[1, cos phi, sin phi, ..., cos K phi, sin K phi]``, shape (n, 2K + 1).

    Harmonics beyond the first come from the angle-addition recurrence (a few multiplications
    instead of two trigonometric calls per entry); its rounding grows like ``k`` ulps, about
    1e-14 at K = 50.
    """
    phi = np.asarray(phi, dtype=float)
    rows = np.empty((2 * harmonics + 1, len(phi)))  # one contiguous row per column
    rows[0] = 1.0
    if harmonics:
        c1, s1 = np.cos(phi), np.sin(phi)
        rows[1], rows[2] = c1, s1
        tmp = np.empty_like(phi)
        for k in range(2, harmonics + 1):
            c, s = rows[2 * k - 3], rows[2 * k - 2]
            np.multiply(c, c1, out=rows[2 * k - 1])
            rows[2 * k - 1] -= np.multiply(s, s1, out=tmp)
            np.multiply(s, c1, out=rows[2 * k])
            rows[2 * k] += np.multiply(c, s1, out=tmp)
    return rows.T


def fit(phi: np.ndarray, y: np.ndarray, harmonics: int) -> np.ndarray:
    """Least-squares coefficients, shape (2K + 1, d), for samples ``y`` (n, d) at phases ``phi``.

    Normal equations are accumulated in chunks so memory stays O(K^2) for any n.
    """
    m = 2 * harmonics + 1
    gram = np.zeros((m, m))
    rhs = np.zeros((m, y.shape[1]))
    for s in range(0, len(phi), _CHUNK):
        a = design(phi[s : s + _CHUNK], harmonics)
        gram += a.T @ a
        rhs += a.T @ y[s : s + _CHUNK]
    return np.linalg.lstsq(gram, rhs, rcond=None)[0]


def evaluate(coef: np.ndarray, phi: np.ndarray, derivative: int = 0) -> np.ndarray:
    """The series or its ``derivative``-th derivative in phase, shape (len(phi), d)."""
    harmonics = (len(coef) - 1) // 2
    k = np.arange(1, harmonics + 1, dtype=float)
    a = design(phi, harmonics)
    if derivative == 0:
        return a @ coef
    # d/dphi maps (cos, sin) of harmonic k to k * (-sin, cos); apply it `derivative` times.
    c, s = coef[1::2], coef[2::2]
    for _ in range(derivative):
        c, s = k[:, None] * s, -k[:, None] * c
    d = np.zeros_like(coef)
    d[1::2], d[2::2] = c, s
    return a @ d
