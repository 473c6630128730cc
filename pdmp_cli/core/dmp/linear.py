"""The linear periodic DMP on coordinates that RMP-DMP, the SPD-DMP and the position part of a
pose model each are, on their own chart.

RMP-DMP rolls it out in the tangent coordinates ``Log(q * conj(mu))`` at its centre (S^3), the
SPD-DMP in the whitened Mandel coordinates at its Karcher mean, a pose model's position part in
R^3 itself; each method maps the coordinates back to its data. A method keeps its learned
state in its own attributes (the model file's names: ``weights_``, ``goal_``, ...) and builds a
:class:`LinearDmp` of them to roll out, so the integration, the amplitude scaling and the
default start are written once.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pdmp_cli.core.dmp import periodic_dmp
from pdmp_cli.core.dmp.periodic_dmp import LinearIntegrator

__all__ = ["LinearDmp"]


@dataclass(frozen=True)
class LinearDmp:
    """One periodic DMP per coordinate on a common phase (docs/equations.md, eq. 1-5).

    Attributes
    ----------
    weights : ndarray, shape (N, d), the forcing weights of each coordinate
    goal : ndarray, shape (d,), the attractor ``g`` (the cycle mean of the coordinates)
    gain : ndarray, shape (d,), the forcing amplitude ``r`` of each coordinate (the method's
        amplitude modulation ``A_r``, or the excursion the weights were scaled by)
    alpha_z, beta_z, h : the gains and the kernel width
    integrator : ``"exact"`` or ``"euler"`` (:mod:`pdmp_cli.core.dmp.periodic_dmp`)
    """

    weights: np.ndarray
    goal: np.ndarray
    gain: np.ndarray
    alpha_z: float
    beta_z: float
    h: float
    integrator: LinearIntegrator

    @classmethod
    def of(
        cls,
        hp: Mapping[str, Any],
        weights: np.ndarray,
        goal: np.ndarray,
        gain: Any = None,
        integrator: LinearIntegrator | None = None,
    ) -> LinearDmp:
        """The DMP of a method's resolved hyperparameters ``hp`` and learned state; ``gain``
        defaults to 1 for every coordinate, ``integrator`` to ``hp["integrator"]``."""
        d = weights.shape[1]
        gain = np.ones(d) if gain is None else np.asarray(gain, dtype=float)
        return cls(
            weights,
            goal,
            gain,
            hp["alpha_z"],
            hp["beta_z"],
            hp["h"],
            hp["integrator"] if integrator is None else integrator,
        )

    def tiled(self, copies: int) -> LinearDmp:
        """``copies`` independent copies side by side (``copies * d`` coordinates): several
        rollouts of one model as one integration."""
        return LinearDmp(
            np.tile(self.weights, (1, copies)),
            np.tile(self.goal, copies),
            np.tile(self.gain, copies),
            self.alpha_z,
            self.beta_z,
            self.h,
            self.integrator,
        )

    def start(
        self, y: np.ndarray, velocity: np.ndarray, amplitude: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The state at the phase-0 point ``(y, velocity)`` of the cycle scaled by ``amplitude``
        about the goal: the linear DMP scales exactly, so its cycle is that one."""
        return self.goal + amplitude * (y - self.goal), amplitude * velocity

    def substeps(self, period_s: float, dt: float) -> int:
        """Integration steps per output sample of ``dt`` seconds at period ``period_s``
        (:func:`~pdmp_cli.core.dmp.periodic_dmp.auto_substeps`)."""
        return periodic_dmp.auto_substeps(self.integrator, self.alpha_z, self.beta_z, period_s, dt)

    def rollout(
        self,
        y0: np.ndarray,
        z0: np.ndarray,
        *,
        big_omega: float,
        dt: float,
        n_samples: int,
        substeps: int = 1,
        amplitude: float = 1.0,
        first_step: int = 0,
        progress: Callable[[int, int], None] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates ``y`` and phase velocities ``z = dy/dphi`` at ``n_samples`` output
        samples ``dt`` apart from the state ``(y0, z0)``, each (n_samples, d); the forcing
        scaled by ``amplitude``; ``first_step`` continues a run
        (:func:`~pdmp_cli.core.dmp.periodic_dmp.rollout`)."""
        return periodic_dmp.rollout(
            weights=self.weights,
            h_width=self.h,
            amplitude=amplitude * self.gain,
            goal=self.goal,
            alpha_z=self.alpha_z,
            beta_z=self.beta_z,
            big_omega=big_omega,
            dt=dt,
            n_samples=n_samples,
            y0=y0,
            z0=z0,
            substeps=substeps,
            integrator=self.integrator,
            progress=progress,
            first_step=first_step,
        )
