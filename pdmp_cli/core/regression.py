"""Weight estimation for the periodic basis: global least squares (optional ridge) and LWR."""

from __future__ import annotations

from typing import Literal

import numpy as np

from pdmp_cli.core.basis import kernels

__all__ = ["Regression", "fit_weights", "rls_weights"]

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

    Parameters
    ----------
    phi : ndarray, shape (n,), radians
    target : ndarray, shape (n, d), forcing values already divided by the amplitude
    """
    if method == "rls":
        return rls_weights(phi, target, n_basis, h, forgetting=forgetting)
    psi = kernels(phi, n_basis, h)
    if method == "lwr":
        return (psi.T @ target) / psi.sum(axis=0)[:, None]
    design = psi / psi.sum(axis=1, keepdims=True)
    import scipy.linalg  # here: rollouts and --help never need it

    if ridge > 0.0:
        gram = design.T @ design + ridge * np.eye(n_basis)
        return scipy.linalg.solve(gram, design.T @ target, assume_a="pos")
    return scipy.linalg.lstsq(design, target, lapack_driver="gelsd")[0]


def rls_weights(
    phi: np.ndarray,
    target: np.ndarray,
    n_basis: int,
    h: float,
    *,
    forgetting: float = 0.994,
    p0: float = 1e4,
) -> np.ndarray:
    """Per-kernel recursive least squares with forgetting (Gams et al. 2009), in sample order::

        P_i <- (P_i - P_i^2 / (lambda / psi_i + P_i)) / lambda
        w_i <- w_i + psi_i P_i (f_t - w_i)

    Each kernel tracks an exponentially weighted mean of the targets it covers; with
    ``lambda = 1`` it converges to locally weighted regression on the same samples.

    Parameters
    ----------
    phi : ndarray, shape (n,), sample phases in time order, radians
    target : ndarray, shape (n, d)
    forgetting : float in (0, 1], the paper's lambda = 0.994
    p0 : float, initial inverse confidence of every kernel: a weak prior towards w = 0 (Gams et
        al. start at 1, which biases the weights of a short demonstration towards zero)
    """
    if not (0.0 < forgetting <= 1.0):
        raise ValueError(f"forgetting factor: expected 0 < lambda <= 1, got {forgetting!r}")
    psi = kernels(phi, n_basis, h)
    w = np.zeros((n_basis, target.shape[1]))
    p = np.full(n_basis, float(p0))
    lam = float(forgetting)
    tiny = 1e-300
    for t in range(len(phi)):
        ps = psi[t]
        p = (p - p * p / (lam / np.maximum(ps, tiny) + p)) / lam
        w += (ps * p)[:, None] * (target[t] - w)
    return w
