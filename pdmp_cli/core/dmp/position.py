"""The position part of a pose model: a classic periodic DMP per axis on the orientation's phase.

The demonstration's positions are smoothed by the same truncated Fourier series as the tangent
signal (all samples, exact phase derivatives), the forcing target of
:func:`~pdmp_cli.core.dmp.periodic_dmp.forcing_target` is fitted with the same kernels, and the
rollout uses the same exact integrator, so position and orientation stay in step under every
generation change (speed, amplitude, start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pdmp_cli.core.dmp import periodic_dmp
from pdmp_cli.core.dmp.linear import LinearDmp
from pdmp_cli.core.dmp.regression import fit_weights
from pdmp_cli.core.rhythm import fourier

__all__ = ["PositionPart", "fit_position"]


@dataclass
class PositionPart:
    """Learned position DMP (metres).

    Attributes
    ----------
    weights : ndarray, shape (N, 3)
    goal : ndarray, shape (3,), the cycle's mean position
    p0, velocity0 : ndarray, shape (3,), state at phase 0 (``velocity = p_dot / Omega``)
    scale : ndarray, shape (3,), forcing scale per axis (the excursion, so weights stay O(1))
    """

    weights: np.ndarray
    goal: np.ndarray
    p0: np.ndarray
    velocity0: np.ndarray
    scale: np.ndarray

    def rollout(
        self,
        hp: dict,
        *,
        big_omega: float,
        dt: float,
        n_samples: int,
        substeps: int,
        amplitude: float = 1.0,
        start_position: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        first_step: int = 0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Positions at ``t = k dt`` from phase 0 and their phase velocities ``p_dot / Omega``,
        shapes (n_samples, 3). ``amplitude`` scales the excursion about the goal exactly (and the
        default start with it). ``start_velocity`` (phase units) and ``first_step`` continue a
        rollout (see :func:`periodic_dmp.rollout`)."""
        linear = LinearDmp.of(hp, self.weights, self.goal, self.scale, integrator="exact")
        y0, z0 = linear.start(self.p0, self.velocity0, amplitude)
        if start_position is not None:
            y0 = np.asarray(start_position, dtype=float)
        if start_velocity is not None:
            z0 = np.asarray(start_velocity, dtype=float)
        return linear.rollout(
            y0,
            z0,
            big_omega=big_omega,
            dt=dt,
            n_samples=n_samples,
            substeps=substeps,
            amplitude=amplitude,
            first_step=first_step,
        )


def fit_position(
    phi: np.ndarray, p_xyz: np.ndarray, harmonics: int, grid: np.ndarray, hp: dict
) -> PositionPart:
    """Fit the position DMP to samples ``p_xyz`` (n, 3) at phases ``phi`` (n,), its forcing
    term on the uniform phase ``grid`` (m,), ``2 pi j / m``."""
    coef = fourier.fit(phi, p_xyz, harmonics)
    y, dy, ddy = (fourier.evaluate_grid(coef, len(grid), j) for j in range(3))
    goal = y.mean(axis=0)
    scale = np.maximum(np.abs(y - goal).max(axis=0), 1e-9)
    target = periodic_dmp.forcing_target(y, dy, ddy, goal, hp["alpha_z"], hp["beta_z"])
    method = "lstsq" if hp["regression"] == "rls" else hp["regression"]
    weights = fit_weights(
        grid, target / scale, hp["n_basis"], hp["h"], method=method, ridge=hp["ridge"]
    )
    return PositionPart(
        weights=weights, goal=goal, p0=y[0].copy(), velocity0=dy[0].copy(), scale=scale
    )
