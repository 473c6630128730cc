"""Synthetic periodic orientation demonstrations with a known truth (sample data and tests).

``q(t) = Exp(zeta(2 pi t / period)) * base`` with a smooth tangent cycle ``zeta`` made of a few
harmonics, so the exact orientation is known at every time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pdmp_cli.core.rotations import quaternion as quat

__all__ = ["PeriodicMotion", "StiffnessProfile", "shaking", "stiffness", "wiping"]


@dataclass(frozen=True)
class PeriodicMotion:
    """A smooth periodic orientation: tangent harmonics around a base orientation.

    Attributes
    ----------
    base_wxyz : ndarray, shape (4,), w x y z
    coefficients : ndarray, shape (K, 3, 2), cosine and sine amplitudes (rad) of harmonic k+1
    period_s : float
    """

    base_wxyz: np.ndarray
    coefficients: np.ndarray
    period_s: float

    def tangent(self, t_s: np.ndarray) -> np.ndarray:
        """Tangent coordinates at the base, shape (n, 3)."""
        return self.tangent_at_phase(2.0 * np.pi * np.asarray(t_s, dtype=float) / self.period_s)

    def tangent_at_phase(self, phi: np.ndarray) -> np.ndarray:
        """Tangent coordinates at the base at phases ``phi`` (rad), shape (n, 3)."""
        phi = np.asarray(phi, dtype=float)
        k = np.arange(1, len(self.coefficients) + 1)
        arg = phi[:, None] * k[None, :]
        return np.cos(arg) @ self.coefficients[:, :, 0] + np.sin(arg) @ self.coefficients[:, :, 1]

    def q_wxyz(self, t_s: np.ndarray) -> np.ndarray:
        """Orientation at times ``t_s``, shape (n, 4), w x y z."""
        return quat.exp_mu(self.tangent(t_s), self.base_wxyz)

    def q_at_phase(self, phi: np.ndarray) -> np.ndarray:
        """Orientation at phases ``phi`` (rad), shape (n, 4), w x y z: a rhythm of any speed."""
        return quat.exp_mu(self.tangent_at_phase(phi), self.base_wxyz)


def wiping(base_wxyz: np.ndarray | None = None, period_s: float = 2.0) -> PeriodicMotion:
    """A wiping-like tilt: a figure-of-eight of about +-0.35 rad, smooth (3 harmonics)."""
    base = np.array([0.0, 1.0, 0.0, 0.0]) if base_wxyz is None else np.asarray(base_wxyz, float)
    coef = np.zeros((3, 3, 2))
    coef[0] = [[0.30, 0.05], [0.02, 0.25], [0.0, 0.04]]
    coef[1] = [[0.0, 0.06], [0.08, 0.0], [0.03, 0.0]]
    coef[2] = [[0.02, 0.0], [0.0, 0.015], [0.01, 0.01]]
    return PeriodicMotion(base_wxyz=quat.normalize(base), coefficients=coef, period_s=period_s)


def shaking(base_wxyz: np.ndarray | None = None, period_s: float = 0.8) -> PeriodicMotion:
    """A shaking-like back-and-forth rotation about one axis with sharper turns (5 harmonics)."""
    if base_wxyz is None:
        base_wxyz = quat.exp(np.array([0.2, -0.4, 0.9]))
    coef = np.zeros((5, 3, 2))
    coef[0] = [[0.0, 0.45], [0.0, 0.05], [0.02, 0.0]]
    coef[2] = [[0.0, 0.08], [0.0, 0.01], [0.0, 0.0]]
    coef[4] = [[0.0, 0.02], [0.0, 0.0], [0.0, 0.0]]
    coef[1] = [[0.03, 0.0], [0.04, 0.0], [0.0, 0.03]]
    return PeriodicMotion(base_wxyz=quat.normalize(base_wxyz), coefficients=coef, period_s=period_s)


@dataclass(frozen=True)
class StiffnessProfile:
    """A smooth periodic 3 x 3 stiffness (N/m): ``K = R diag(lambda) R^T`` with eigenvalues
    ``lambda_i(phi)`` between about 150 and 1950 N/m and principal axes ``R(phi)`` rotating with
    the phase, so the exact matrix is known at every time."""

    period_s: float = 2.0

    def at_phase(self, phi: np.ndarray) -> np.ndarray:
        """Matrices at phases ``phi`` (rad), shape (n, 3, 3)."""
        phi = np.asarray(phi, dtype=float)
        lam = np.column_stack(
            [
                300.0 * (1.0 + 0.5 * np.sin(phi)),
                800.0 * (1.0 + 0.4 * np.cos(phi)),
                1500.0 * (1.0 + 0.3 * np.sin(2.0 * phi)),
            ]
        )
        axes = quat.exp(np.column_stack([0.3 * np.cos(phi), 0.1 * np.sin(phi), 0.5 * np.sin(phi)]))
        r = np.stack([quat.rotate_vectors(axes, e) for e in np.eye(3)], axis=-1)
        k = (r * lam[:, None, :]) @ np.swapaxes(r, -1, -2)
        return 0.5 * (k + np.swapaxes(k, -1, -2))

    def k(self, t_s: np.ndarray) -> np.ndarray:
        """Matrices at times ``t_s`` (s), shape (n, 3, 3)."""
        return self.at_phase(2.0 * np.pi * np.asarray(t_s, dtype=float) / self.period_s)


def stiffness(period_s: float = 2.0) -> StiffnessProfile:
    """The sample stiffness profile (variable impedance while wiping)."""
    return StiffnessProfile(period_s)
