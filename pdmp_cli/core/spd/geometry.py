"""The affine-invariant geometry of symmetric positive-definite matrices (docs/equations.md,
"SPD profiles").

With ``S = Sigma^1/2`` the square root of a point ``Sigma`` (a demonstration's Frechet, or
Karcher, mean), a matrix ``K`` has the whitened tangent coordinates::

    xi = vec(logm(S^-1 K S^-1))        K = S expm(mat(xi)) S

where ``vec`` is Mandel's notation (the upper triangle row by row, off-diagonal entries times
sqrt 2), so that ``|xi|`` is the affine-invariant distance from ``Sigma`` to ``K``. Matrix
functions use symmetric eigendecompositions, batched over samples (no general
``expm``/``logm``). Matrices are ``(..., n, n)`` arrays, ``2 <= n <= 6``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pdmp_cli.core import native

__all__ = [
    "MAX_CONDITION",
    "MAX_SIZE",
    "SYMMETRY_TOL",
    "check_spd",
    "distance",
    "distance_of_coordinates",
    "exp_at",
    "expm",
    "from_mandel",
    "from_upper",
    "inv_sqrtm",
    "karcher_mean",
    "log_at",
    "logm",
    "mandel_size",
    "matrices_at",
    "matrix_size",
    "sqrtm",
    "to_mandel",
]

MAX_SIZE = 6
"""Largest matrix size n (21 tangent coordinates)."""

MAX_CONDITION = 1e8
"""Largest condition number of a demonstrated matrix (beyond it the logarithm is noise)."""


SYMMETRY_TOL = 1e-9
"""Largest ``|K - K^T| / |K|`` (Frobenius) of a matrix given in full."""


def mandel_size(n: int) -> int:
    """Tangent coordinates of an n x n symmetric matrix: n (n + 1) / 2."""
    return n * (n + 1) // 2


def matrix_size(d: int) -> int:
    """The n with n (n + 1) / 2 = d."""
    n = round(float(np.sqrt(8 * d + 1) - 1) / 2)
    if mandel_size(n) != d:
        raise ValueError(f"{d} is not n (n + 1) / 2 for any n")
    return n


def _upper(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows, cols = np.triu_indices(n)
    return rows, cols, np.where(rows == cols, 1.0, np.sqrt(2.0))


def to_mandel(s: np.ndarray) -> np.ndarray:
    """Symmetric ``(..., n, n)`` to Mandel coordinates ``(..., n (n + 1) / 2)``: the upper
    triangle row by row (``s11, s12, ..., s1n, s22, ...``), off-diagonals times sqrt 2."""
    rows, cols, scale = _upper(s.shape[-1])
    return s[..., rows, cols] * scale


def from_upper(values: np.ndarray, n: int) -> np.ndarray:
    """The symmetric n x n matrix of its upper triangle given row by row (``k11, k12, ...``,
    as pdmp's SPD files write it), shape (n, n)."""
    scale = _upper(n)[2]
    return from_mandel(scale * np.asarray(values, dtype=float))


def from_mandel(v: np.ndarray) -> np.ndarray:
    """Mandel coordinates ``(..., d)`` to the symmetric matrix ``(..., n, n)``."""
    n = matrix_size(v.shape[-1])
    rows, cols, scale = _upper(n)
    out = np.empty((*v.shape[:-1], n, n))
    out[..., rows, cols] = v / scale
    out[..., cols, rows] = v / scale
    return out


def _symmetric(m: np.ndarray) -> np.ndarray:
    return 0.5 * (m + np.swapaxes(m, -1, -2))


def _eigh_apply(s: np.ndarray, fn: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """``V diag(fn(w)) V^T`` of symmetric ``s = V diag(w) V^T``, batched."""
    w, v = np.linalg.eigh(s)
    return _symmetric((v * fn(w)[..., None, :]) @ np.swapaxes(v, -1, -2))


def sqrtm(s: np.ndarray) -> np.ndarray:
    """Principal square root of SPD ``s``."""
    return _eigh_apply(s, np.sqrt)


def inv_sqrtm(s: np.ndarray) -> np.ndarray:
    """Inverse principal square root of SPD ``s``."""
    return _eigh_apply(s, lambda w: 1.0 / np.sqrt(w))


def logm(s: np.ndarray) -> np.ndarray:
    """Principal logarithm of SPD ``s`` (symmetric)."""
    return _eigh_apply(s, np.log)


def expm(s: np.ndarray) -> np.ndarray:
    """Exponential of symmetric ``s`` (SPD)."""
    return _eigh_apply(s, np.exp)


def log_at(root: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Whitened tangent coordinates ``vec(logm(S^-1 K S^-1))`` of ``k`` (..., n, n) at the
    point with square root ``root = S`` (n, n); shape (..., n (n + 1) / 2)."""
    inv_root = _symmetric(np.linalg.inv(root))
    return to_mandel(logm(_symmetric(inv_root @ k @ inv_root)))


def exp_at(root: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``S expm(mat(xi)) S`` for coordinates ``xi`` (..., d) at the point with square root
    ``root = S``; symmetric (exactly) and positive definite."""
    w, v = np.linalg.eigh(from_mandel(xi))
    b = root @ (v * np.exp(0.5 * w)[..., None, :])  # K = B B^T
    return _symmetric(b @ np.swapaxes(b, -1, -2))


def distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Affine-invariant distance ``|logm(A^-1/2 B A^-1/2)|_F``, batched (shape (...))."""
    r = inv_sqrtm(a)
    w = np.linalg.eigvalsh(_symmetric(r @ b @ r))
    return np.sqrt(np.sum(np.log(w) ** 2, axis=-1))


def karcher_mean(k: np.ndarray, *, tol: float = 1e-13, max_iter: int = 100) -> np.ndarray:
    """Frechet mean of SPD matrices ``k`` (m, n, n) under the affine-invariant metric, by the
    fixed-point iteration ``Sigma <- S expm(mean_j logm(S^-1 K_j S^-1)) S`` (``S = Sigma^1/2``)
    from the log-Euclidean mean; returns ``Sigma`` (n, n)."""
    sigma = expm(np.mean(logm(k), axis=0))
    for _ in range(max_iter):
        root = sqrtm(sigma)
        step = np.mean(log_at(root, k), axis=0)
        sigma = exp_at(root, step)
        if float(np.linalg.norm(step)) < tol:
            break
    return sigma


def check_spd(
    k: np.ndarray, *, max_condition: float = MAX_CONDITION
) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues ``(m, n)`` of symmetric ``k`` (m, n, n) and a mask of the rows that are
    positive definite with condition number at most ``max_condition`` (finite entries)."""
    finite = np.all(np.isfinite(k), axis=(-2, -1))
    safe = np.where(finite[:, None, None], k, np.eye(k.shape[-1]))
    lam = np.linalg.eigvalsh(safe)
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = finite & (lam[:, 0] > 0.0) & (lam[:, -1] <= max_condition * lam[:, 0])
    return np.where(finite[:, None], lam, np.nan), ok


def distance_of_coordinates(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Affine-invariant distance between the matrices of coordinates ``a`` and ``b`` (..., d)
    at one point (it does not depend on the point)."""
    return distance(expm(from_mandel(a)), expm(from_mandel(b)))


def matrices_at(root: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Matrices ``exp_at(root, xi)`` (m, n, n) of coordinates ``xi`` (m, d) and their eigenvalues
    (m, n), ascending: by the compiled Jacobi kernel when there is one (the same to 1e-14
    relative; about 5 times faster for 3 x 3)."""
    fast = native.kernels()
    if fast is not None:
        # The kernel's Jacobi sweeps square the entries: at 1e-160 and below the squares
        # underflow to 0 and read as converged. K scales as root^2, so it runs at unit scale.
        c = float(np.max(np.abs(root)))
        if not 1e-50 < c < 1e50:
            k, lam = fast.spd_output(xi, root / c)
            return k * (c * c), lam * (c * c)
        return fast.spd_output(xi, root)
    k = exp_at(root, xi)
    return k, np.linalg.eigvalsh(k)
