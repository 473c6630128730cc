"""Periodic von Mises basis of the forcing term (paper eq. 4-5).

``psi_i(phi) = exp(h (cos(phi - c_i) - 1))`` with centres ``c_i = 2 pi i / N``; the forcing term
is the normalised combination ``f(phi) = r sum_i psi_i w_i / sum_i psi_i``.
"""

from __future__ import annotations

import numpy as np

from pdmp_cli.core import native

__all__ = ["centres", "default_width", "forcing", "kernels", "normalized_kernels"]


def centres(n_basis: int) -> np.ndarray:
    """Kernel centres ``2 pi i / N``, ``i = 0..N-1``, radians, shape (N,)."""
    return 2.0 * np.pi * np.arange(n_basis) / n_basis


def default_width(n_basis: int) -> float:
    """The width ``h = 2.5 N`` that docs/equations.md measures as accurate."""
    return 2.5 * n_basis


def kernels(phi: np.ndarray, n_basis: int, h: float) -> np.ndarray:
    """Unnormalised kernels ``psi_i(phi)``, shape (len(phi), N); ``phi`` in radians, any range."""
    phi = np.asarray(phi, dtype=float)
    return np.exp(h * (np.cos(phi[:, None] - centres(n_basis)[None, :]) - 1.0))


def normalized_kernels(phi: np.ndarray, n_basis: int, h: float) -> np.ndarray:
    """Kernels divided by their sum at each phase, shape (len(phi), N); rows sum to 1."""
    psi = kernels(phi, n_basis, h)
    return psi / psi.sum(axis=1, keepdims=True)


def forcing(phi: np.ndarray, weights: np.ndarray, h: float, amplitude: np.ndarray) -> np.ndarray:
    """Forcing term ``A_r sum psi_i w_i / sum psi_i``.

    Parameters
    ----------
    phi : ndarray, shape (n,), radians
    weights : ndarray, shape (N, d)
    h : float, kernel width
    amplitude : ndarray, shape (d,), per-dimension amplitude ``r`` (diagonal of ``A_r``)

    Returns
    -------
    ndarray, shape (n, d)
    """
    return (normalized_kernels(phi, len(weights), h) @ weights) * amplitude


class StepForcing:
    """The forcing term at phases ``k * delta`` (k = 0, 1, ...), in chunks.

    When ``2 pi / delta`` is an integer ``m`` (the usual case: a rollout at the demonstration's rate
    takes a whole number of steps per cycle), the values repeat every ``m`` steps and are computed
    once; otherwise each chunk is evaluated directly. Both by the compiled kernel when there is
    one (``native.Kernels.forcing_steps``: within 5e-14 of the exact sums, ~20 times faster).
    """

    def __init__(self, delta: float, weights: np.ndarray, h: float, amplitude: np.ndarray) -> None:
        self.delta = delta
        self.weights = weights
        self.h = h
        self.amplitude = amplitude
        m = 2.0 * np.pi / delta
        # Whole steps per cycle to 1e-12: the phase then drifts < 1e-11 rad per cycle from tiling.
        self.period_steps = round(m) if abs(m - round(m)) < 1e-12 * m and m < 1e7 else None
        self._table: np.ndarray | None = None

    def __call__(self, first: int, count: int) -> np.ndarray:
        """Forcing at steps ``first .. first + count - 1``, shape (count, d)."""
        if self.period_steps is None:
            fast = native.kernels()
            if fast is not None and self.weights.shape[1] <= 64:
                return fast.forcing_steps(
                    first, count, self.delta, self.weights, self.h, self.amplitude
                )
            phi = np.arange(first, first + count) * self.delta
            return forcing(phi, self.weights, self.h, self.amplitude)
        if self._table is None:
            fast = native.kernels()
            if fast is not None and self.weights.shape[1] <= 64:
                self._table = fast.forcing_steps(
                    0, self.period_steps, self.delta, self.weights, self.h, self.amplitude
                )
            else:
                phi = np.arange(self.period_steps) * self.delta
                self._table = forcing(phi, self.weights, self.h, self.amplitude)
        # The table rolled to start at `first`, repeated: copies, no per-row index arithmetic.
        start = first % self.period_steps
        rolled = np.concatenate([self._table[start:], self._table[:start]])
        return np.tile(rolled, (-(-count // self.period_steps), 1))[:count]
