"""Weight estimation for the periodic basis: global least squares (optional ridge) and LWR."""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.linalg

from pdmp_cli.core.basis import kernels

__all__ = ["Regression", "fit_weights"]

Regression = Literal["lstsq", "lwr"]


def fit_weights(
    phi: np.ndarray,
    target: np.ndarray,
    n_basis: int,
    h: float,
    *,
    method: Regression = "lstsq",
    ridge: float = 0.0,
) -> np.ndarray:
    """Weights ``w`` (N x d) so that ``sum psi_i w_i / sum psi_i`` matches ``target`` at ``phi``.

    ``lstsq`` solves the global least-squares problem on the normalised basis, with Tikhonov term
    ``ridge * |w|^2`` when ``ridge > 0``; ``lwr`` is classic locally weighted regression
    (``w_i = sum_t psi_i f_t / sum_t psi_i``), ~30x less accurate at the same N (MATH.md).

    Parameters
    ----------
    phi : ndarray, shape (n,), radians
    target : ndarray, shape (n, d), forcing values already divided by the amplitude
    """
    psi = kernels(phi, n_basis, h)
    if method == "lwr":
        return (psi.T @ target) / psi.sum(axis=0)[:, None]
    design = psi / psi.sum(axis=1, keepdims=True)
    if ridge > 0.0:
        gram = design.T @ design + ridge * np.eye(n_basis)
        return scipy.linalg.solve(gram, design.T @ target, assume_a="pos")
    return scipy.linalg.lstsq(design, target, lapack_driver="gelsd")[0]
