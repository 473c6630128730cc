"""Truncated Fourier series of a periodic signal, fitted by least squares over all samples.

The demonstration's tangent signal is smoothed this way before differentiating: the fit averages
every cycle of a multi-cycle demo, closes a one-cycle demo smoothly at the wrap, and gives exact
phase derivatives (``d/dphi``) of the smoothed signal.
"""

from __future__ import annotations

import numpy as np

from pdmp_cli.core import native

__all__ = [
    "design",
    "evaluate",
    "evaluate_grid",
    "fit",
    "fit_selected",
    "normal_equations",
    "residual",
    "select_harmonics",
    "solve_normal",
]

_CHUNK = 8192  # rows of the design at a time: 3 MB at K = 25 (a 1e6-sample fit stays small)


def design(phi: np.ndarray, harmonics: int) -> np.ndarray:
    """Columns ``[1, cos phi, sin phi, ..., cos K phi, sin K phi]``, shape (n, 2K + 1).

    Harmonics beyond the first come from the angle-addition recurrence (a few multiplications
    instead of two trigonometric calls per entry); its rounding grows like ``k`` ulps, about
    1e-14 at K = 50.
    """
    phi = np.asarray(phi, dtype=float)
    fast = native.kernels() if phi.ndim == 1 and len(phi) >= 16 else None
    if fast is not None:
        return fast.fourier_design(phi, harmonics).T  # the loop below in C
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


def normal_equations(
    phi: np.ndarray, y: np.ndarray, harmonics: int, weights: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """``A^T W A`` (2K + 1, 2K + 1), ``A^T W y`` (2K + 1, d) and ``sum w y^2`` of the design
    ``A`` of :func:`design` (``W`` the samples' ``weights``, mean 1; None: all 1), accumulated
    in chunks so memory stays O(K^2) for any n."""
    m = 2 * harmonics + 1
    gram = np.zeros((m, m))
    rhs = np.zeros((m, y.shape[1]))
    for s in range(0, len(phi), _CHUNK):
        a = design(phi[s : s + _CHUNK], harmonics)
        aw = a if weights is None else a * weights[s : s + _CHUNK, None]
        gram += aw.T @ a
        rhs += aw.T @ y[s : s + _CHUNK]
    if weights is None:
        return gram, rhs, float(np.sum(np.square(y)))
    return gram, rhs, float(np.sum(weights[:, None] * np.square(y)))


def fit(phi: np.ndarray, y: np.ndarray, harmonics: int) -> np.ndarray:
    """Least-squares coefficients, shape (2K + 1, d), for samples ``y`` (n, d) at phases ``phi``."""
    gram, rhs, _ = normal_equations(phi, y, harmonics)
    return solve_normal(gram, rhs)


def residual(
    phi: np.ndarray, y: np.ndarray, harmonics: int, trend: np.ndarray | None = None
) -> float:
    """``sum |y - A c - t b|^2`` of the least-squares fit of samples ``y`` (n, d) at phases
    ``phi`` by the series' design ``A`` (:func:`design`) and, when given, a ``trend`` column
    ``t`` (n,) with its own coefficients ``b``.

    The trend is projected out of the normal equations (``A' = A - t t^T A / t^T t``) rather
    than appended as a column: the same fit, while the equations of phases spread over whole
    cycles stay nearly diagonal and are solved directly (:func:`solve_normal`). One design for
    both passes when the samples fit in one chunk, else chunk by chunk (memory O(chunk K)).
    """
    chunks = [(s, min(s + _CHUNK, len(phi))) for s in range(0, len(phi), _CHUNK)]
    m = 2 * harmonics + 1
    gram, rhs = np.zeros((m, m)), np.zeros((m, y.shape[1]))
    at, tt, ty = np.zeros(m), 0.0, np.zeros(y.shape[1])
    kept = None
    for s, e in chunks:
        a = design(phi[s:e], harmonics)
        gram += a.T @ a
        rhs += a.T @ y[s:e]
        if trend is not None:
            at += a.T @ trend[s:e]
            tt += float(trend[s:e] @ trend[s:e])
            ty += trend[s:e] @ y[s:e]
        kept = a if len(chunks) == 1 else None
    if trend is not None and tt > 0.0:
        gram -= np.outer(at, at) / tt
        rhs -= np.outer(at, ty) / tt
    coef = solve_normal(gram, rhs)
    total = 0.0
    for s, e in chunks:
        a = kept if kept is not None else design(phi[s:e], harmonics)
        r = y[s:e] - a @ coef
        if trend is not None and tt > 0.0:
            r -= np.outer(trend[s:e], (ty - at @ coef) / tt)
        total += float(np.sum(r**2))
    return total


def select_harmonics(
    gram: np.ndarray, rhs: np.ndarray, yy: float, n: int
) -> tuple[int, np.ndarray] | None:
    """The number of harmonics ``K`` (1 to the normal equations' own) minimising generalised
    cross-validation, ``GCV(K) = RSS_K / (n d) / (1 - (2K + 1) / n)^2``, and the GCV of every
    ``K``; None when the normal equations are too ill-conditioned to tell (then keep them all).

    The series are nested (the design's columns are ordered by harmonic), so one Cholesky factor
    ``L`` of ``A^T A`` gives every residual: ``RSS_K = y^T y - |L_K^-1 (A^T y)_K|^2``.
    """
    try:
        chol = np.linalg.cholesky(gram)
    except np.linalg.LinAlgError:
        return None
    z = np.linalg.solve(chol, rhs)  # lower triangular: L z = A^T y
    explained = np.cumsum(np.sum(z**2, axis=1))
    ks = np.arange(1, (len(gram) - 1) // 2 + 1)
    m = 2 * ks + 1
    if not np.all(m < n):
        return None
    rss = np.maximum(yy - explained[m - 1], 0.0)
    gcv = rss / (n * rhs.shape[1]) / (1.0 - m / n) ** 2
    return int(ks[int(np.argmin(gcv))]), gcv


SOLVE_CONDITION = 1e6
"""Bound on the condition number of normal equations below which they are solved directly (LU)
rather than by the SVD's least squares: rounding ~cond x 1e-16 either way."""


def solve_normal(gram: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``gram^-1 rhs`` for symmetric positive semi-definite normal equations: by LU when
    Gershgorin's discs bound the condition number by :data:`SOLVE_CONDITION` (the design of
    phases spread over whole cycles is nearly orthogonal: ``A^T A ~ n/2 I``), else the SVD's
    least squares (rank-deficient or ill-conditioned equations get the minimum-norm answer)."""
    diag = np.diag(gram)
    radius = np.abs(gram).sum(axis=1) - np.abs(diag)
    low, high = float(np.min(diag - radius)), float(np.max(diag + radius))
    if low > 0.0 and high <= SOLVE_CONDITION * low:
        return np.linalg.solve(gram, rhs)
    return np.linalg.lstsq(gram, rhs, rcond=None)[0]


def fit_selected(gram: np.ndarray, rhs: np.ndarray, harmonics: int) -> np.ndarray:
    """Coefficients of the first ``harmonics`` harmonics from larger normal equations."""
    m = 2 * harmonics + 1
    return solve_normal(gram[:m, :m], rhs[:m])


def _derivative(coef: np.ndarray, derivative: int) -> np.ndarray:
    """Coefficients (2K + 1, d) of the ``derivative``-th phase derivative of the series."""
    if derivative == 0:
        return coef
    # d/dphi maps (cos, sin) of harmonic k to k * (-sin, cos); apply it `derivative` times.
    k = np.arange(1, (len(coef) - 1) // 2 + 1, dtype=float)[:, None]
    c, s = coef[1::2], coef[2::2]
    for _ in range(derivative):
        c, s = k * s, -k * c
    d = np.zeros_like(coef)
    d[1::2], d[2::2] = c, s
    return d


def evaluate(coef: np.ndarray, phi: np.ndarray, derivative: int = 0) -> np.ndarray:
    """The series or its ``derivative``-th derivative in phase, shape (len(phi), d)."""
    return design(phi, (len(coef) - 1) // 2) @ _derivative(coef, derivative)


def evaluate_grid(coef: np.ndarray, m: int, derivative: int = 0) -> np.ndarray:
    """:func:`evaluate` on the uniform grid ``phi_j = 2 pi j / m`` (j = 0..m-1), shape (m, d).

    One inverse real FFT: ``X_k = m/2 (a_k - i b_k)`` for harmonic ``k`` of ``a_k cos + b_k
    sin``. Within ~4e-16 relative of an 80-bit evaluation at the exact grid phases for K = 25,
    m = 1024 (the design's recurrence: up to 7e-15 for the second derivative). Needs ``m > 2K``
    (else :func:`evaluate`).
    """
    harmonics = (len(coef) - 1) // 2
    if m <= 2 * harmonics:
        return evaluate(coef, 2.0 * np.pi * np.arange(m) / m, derivative)
    d = _derivative(np.asarray(coef, dtype=float), derivative)
    spec = np.zeros((m // 2 + 1, d.shape[1]), dtype=complex)
    spec[0] = m * d[0]
    spec[1 : harmonics + 1].real = (0.5 * m) * d[1::2]
    spec[1 : harmonics + 1].imag = (-0.5 * m) * d[2::2]
    return np.fft.irfft(spec, n=m, axis=0)
