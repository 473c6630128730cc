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
    """Columns ``[1, cos phi, sin phi, ..., cos K phi, sin K phi]``, shape (n, 2K + 1)."""
    k = np.arange(1, harmonics + 1)
    arg = np.asarray(phi, dtype=float)[:, None] * k[None, :]
    out = np.empty((len(arg), 2 * harmonics + 1))
    out[:, 0] = 1.0
    out[:, 1::2] = np.cos(arg)
    out[:, 2::2] = np.sin(arg)
    return out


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
