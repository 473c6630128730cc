"""Weight estimation for the periodic basis: global least squares (optional ridge), LWR, and
recursive least squares with forgetting."""

from __future__ import annotations

import functools
from typing import Literal

import numpy as np

from pdmp_cli.core.dmp.basis import kernels, normalized_kernels

__all__ = ["RecursiveLeastSquares", "Regression", "fit_weights", "rls_weights"]

Regression = Literal["lstsq", "lwr", "rls"]


def fit_weights(
    phi: np.ndarray,
    target: np.ndarray,
    n_basis: int,
    h: float,
    *,
    method: Regression = "lstsq",
    ridge: float = 0.0,
    forgetting: float = 1.0,
) -> np.ndarray:
    """Weights ``w`` (N x d) so that ``sum psi_i w_i / sum psi_i`` matches ``target`` at ``phi``.

    ``lstsq`` solves the global least-squares problem on the normalised basis, with Tikhonov term
    ``ridge * |w|^2`` when ``ridge > 0``; ``lwr`` is classic locally weighted regression
    (``w_i = sum_t psi_i f_t / sum_t psi_i``), ~30x less accurate at the same N (docs/equations.md).
    On the uniform grid a fit is made on (``phi = 2 pi k / m``), ``lstsq`` solves the normal
    equations with the grid's Gram matrix, computed once per process and shared by every fit
    on that grid, when the design is well conditioned (:data:`GRID_CONDITION`; within 3e-12 of
    the SVD's weights up to N = 100); elsewhere LAPACK's SVD.

    Parameters
    ----------
    phi : ndarray, shape (n,), radians
    target : ndarray, shape (n, d), forcing values already divided by the amplitude
    """
    if method == "rls":
        return rls_weights(phi, target, n_basis, h, forgetting=forgetting, ridge=ridge)
    if method == "lstsq" and ridge == 0.0:
        cycle = _cycle_grid(phi)
        if cycle is not None:
            design, gram = _grid_normal_matrix(n_basis, float(h), cycle)
            if gram is not None:
                return np.linalg.solve(gram, design.T @ target)
    psi = kernels(phi, n_basis, h)
    if method == "lwr":
        return (psi.T @ target) / psi.sum(axis=0)[:, None]
    design = psi / psi.sum(axis=1, keepdims=True)
    if ridge > 0.0:
        gram = design.T @ design + ridge * np.eye(n_basis)
        chol = np.linalg.cholesky(gram)  # positive definite: ridge > 0
        return np.linalg.solve(chol.T, np.linalg.solve(chol, design.T @ target))
    # LAPACK's gelsd (SVD), as numpy calls it: minimum-norm where the kernels are redundant.
    return np.linalg.lstsq(design, target, rcond=None)[0]


def _cycle_grid(phi: np.ndarray) -> int | None:
    """``m`` when ``phi`` is the uniform grid ``2 pi k / m`` (k < m) a fit is made on."""
    m = len(phi)
    if m < 16 or phi[0] != 0.0 or phi[1] != 2.0 * np.pi / m:
        return None
    return m if np.array_equal(phi, 2.0 * np.pi * np.arange(m) / m) else None


GRID_CONDITION = 1e3
"""Largest condition number of a grid's design for the normal equations (squared: 1e6): up to
N = 100 at h = 2.5 N (condition 104; the weights within 3e-12 of the SVD's); beyond, the SVD."""


@functools.lru_cache(maxsize=16)
def _grid_normal_matrix(n_basis: int, h: float, m: int) -> tuple[np.ndarray, np.ndarray | None]:
    """The normalised design on the grid of ``m`` phases over a cycle and its Gram matrix
    ``D^T D`` (None when the design is too ill-conditioned for the normal equations), computed
    once per process: every fit on that grid (an orientation, its positions, the next
    recording) solves ``D^T D w = D^T f`` with them. Read-only."""
    phi = 2.0 * np.pi * np.arange(m) / m
    psi = kernels(phi, n_basis, h)
    design = psi / psi.sum(axis=1, keepdims=True)
    gram = design.T @ design
    eig = np.linalg.eigvalsh(gram)
    ok = eig[0] > 0.0 and eig[-1] <= GRID_CONDITION**2 * eig[0]
    design.flags.writeable = False
    gram.flags.writeable = False
    return design, (gram if ok else None)


RLS_MIN_RIDGE = 1e-6
"""The prior of recursive least squares: ``P0 = I / ridge`` with at least this ridge (a vague
prior: with ``lambda = 1`` the result is the global least squares with this ridge)."""


def rls_weights(
    phi: np.ndarray,
    target: np.ndarray,
    n_basis: int,
    h: float,
    *,
    forgetting: float = 0.994,
    ridge: float = 0.0,
) -> np.ndarray:
    """Recursive least squares with exponential forgetting on the normalised basis, in sample
    order: the paper's online learner, written for the global problem ``lstsq`` solves::

        k = P x / (lambda + x' P x),   w <- w + k (f_t - x' w),   P <- (P - k x' P) / lambda

    with ``x`` the normalised kernels at the sample's phase and ``P0 = I / max(ridge,
    RLS_MIN_RIDGE)``. With ``lambda = 1`` it is ``lstsq`` with that ridge, to rounding. With
    ``lambda < 1`` a sample ``k`` samples old weighs ``lambda^k`` (the paper's 0.994: the last
    ~170 samples), so the weights follow a demonstration that changes. The trace of ``P`` is held
    at most its start, against wind-up in the directions a cycle's later samples do not excite;
    beyond about 2000 samples per cycle the memory is a small part of a cycle and the weights
    drift from the batch solution (measured on a two-harmonic cycle, N = 50: 4e-5 at 200
    samples per cycle, 1e-3 at 1000, 3e-3 at 2000, 7e-2 at 5000; ``pdmp fit`` says so).

    Per-kernel RLS (Gams et al. 2009; each kernel a running weighted mean, what the C++ periodic
    DMP library's ``incrementalLearn`` runs) is locally weighted regression with forgetting and
    shares its bias: measured with lambda = 0.994 on the peer demonstrations, 16 to 3700 times
    less accurate than this (``bench/rls.py``).

    Parameters
    ----------
    phi : ndarray, shape (n,), sample phases in time order, radians
    target : ndarray, shape (n, d), each sample's own forcing target
    forgetting : float in (0, 1], the paper's lambda = 0.994
    ridge : float, the prior's ridge (see above)
    """
    learner = RecursiveLeastSquares(n_basis, h, target.shape[1], forgetting=forgetting, ridge=ridge)
    x_all = normalized_kernels(phi, n_basis, h)
    for t in range(len(phi)):
        learner.update_regressor(x_all[t], target[t])
    return learner.weights


class RecursiveLeastSquares:
    """The state of :func:`rls_weights`, one sample at a time (an online learner's).

    ``update(phi, f)`` takes a sample's phase (rad) and forcing target (d,); ``weights`` (N, d)
    are the current estimate.
    """

    def __init__(
        self, n_basis: int, h: float, d: int, *, forgetting: float = 0.994, ridge: float = 0.0
    ) -> None:
        if not (0.0 < forgetting <= 1.0):
            raise ValueError(f"forgetting factor: expected 0 < lambda <= 1, got {forgetting!r}")
        self.n_basis, self.h = n_basis, h
        self.weights = np.zeros((n_basis, d))
        p0 = 1.0 / max(float(ridge), RLS_MIN_RIDGE)
        self._p = np.eye(n_basis) * p0
        self._p0 = p0
        self._lam = float(forgetting)

    def update(self, phi: float, target: np.ndarray, forgetting: float | None = None) -> None:
        """Learn from one sample at phase ``phi`` (rad) with forcing ``target`` (d,)."""
        x = normalized_kernels(np.array([phi]), self.n_basis, self.h)[0]
        self.update_regressor(x, target, forgetting)

    def update_regressor(
        self, x: np.ndarray, target: np.ndarray, forgetting: float | None = None
    ) -> None:
        """Learn from one sample given its normalised kernels ``x`` (N,), forgetting by
        ``forgetting`` (default: the factor given at construction)."""
        p, lam = self._p, self._lam if forgetting is None else forgetting
        k = p @ x
        k /= lam + x @ k
        self.weights += np.outer(k, target - x @ self.weights)
        p -= np.outer(k, x @ p)
        p /= lam
        if lam < 1.0:
            # Bound each kernel's variance by its start (a kernel the input does not excite
            # would grow by 1/lambda a step, and its first sample after a pause overwrite it),
            # scaling its row and column so that P stays positive definite.
            diag = np.diagonal(p)
            if diag.max() > self._p0:
                scale = np.sqrt(np.minimum(1.0, self._p0 / np.maximum(diag, 1e-300)))
                p *= scale[:, None]
                p *= scale[None, :]
