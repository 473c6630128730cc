"""What a method supplies to be stepped one input row at a time: :class:`PhaseStepping` for
``pdmp follow`` (the DMP advanced in phase on plain floats, and its compiled twin) and
:class:`OnlineLearning` for ``pdmp follow --learn`` and ``pdmp fit --online`` (forcing targets
from tangent derivatives, the learned centre, goal and phase-0 state set as learning goes).

Both are optional: a method's estimator lists them among its bases, and the method table checks
at registration that every hook is there
(:meth:`~pdmp_cli.core.methods.MethodSpec.estimator_class`).
The concrete methods here read the estimator's fitted state (``weights_``, ``hp_``,
``position_``), so they mix into a :class:`~pdmp_cli.core.dmp.estimator.Estimator`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from pdmp_cli.core.dmp.basis import forcing as basis_forcing
from pdmp_cli.core.dmp.periodic_dmp import phase_rk4

__all__ = ["OnlineLearning", "PhaseStepping"]


class PhaseStepping(ABC):
    """A model a follower drives one input row at a time, stepped in phase."""

    weights_: np.ndarray
    hp_: dict[str, Any]
    position_: Any
    _check_fitted: Callable[[], None]

    def phase_state(self) -> list[float]:
        """The model's state at phase 0 of its limit cycle, as the flat list of floats that
        :meth:`phase_step` advances (the method's own state, then the position DMP's)."""
        self._check_fitted()
        state = self._phase_state()
        if self.position_ is not None:
            state += [*map(float, self.position_.p0), *map(float, self.position_.velocity0)]
        return state

    def phase_forcing(self, phases: np.ndarray) -> np.ndarray:
        """The forcing terms (amplitude included) at ``phases`` (rad), shape (n, 3) or (n, 6) for
        a pose model (the position DMP's after the method's): what :meth:`phase_step` reads."""
        hp = self.hp_
        f = basis_forcing(phases, self.weights_, hp["h"], np.asarray(hp["amplitude"]))
        if self.position_ is None:
            return f
        pos = self.position_
        return np.hstack([f, basis_forcing(phases, pos.weights, hp["h"], pos.scale)])

    def phase_step(
        self, state: list[float], forcing: list[list[float]], step: float
    ) -> list[float]:
        """Advance ``state`` by ``S`` integration steps of ``step`` radians of phase.

        Every term of both DMPs is proportional to ``Omega``, so in phase they are the same
        system at any speed: a rhythm whose frequency changes from row to row is followed by
        stepping the phase it advanced. ``forcing`` holds ``2 S + 1`` rows of
        :meth:`phase_forcing` at ``phi0 + j step / 2`` (or at any other phases: a follower
        shifts them to stay aligned).
        """
        hp = self.hp_
        n = self.PHASE_SIZE
        head = self._phase_step(state[:n], forcing, step)
        if self.position_ is None:
            return head
        y, z = phase_rk4(
            state[n : n + 3],
            state[n + 3 : n + 6],
            [row[3:] for row in forcing],
            hp["alpha_z"],
            hp["beta_z"],
            self.position_.goal.tolist(),
            step,
        )
        return head + y + z

    def phase_stepper(
        self, state: np.ndarray, table: np.ndarray
    ) -> Callable[[float, float, int, float], None] | None:
        """The compiled twin of :meth:`phase_step` for a follower: a function ``step(first,
        spacing, n, h)`` that advances ``state`` (a float64 array of a :meth:`phase_state`) in
        place by ``n`` steps of ``h`` rad, the forcing interpolated linearly in ``table``
        (:meth:`phase_forcing` at ``2 pi i / T``, ``i = 0..T``) at ``first + j spacing``. None
        without the compiled kernels (the caller then uses :meth:`phase_step`)."""
        from pdmp_cli.core import native

        fast = native.kernels()
        if fast is None:
            return None
        t_rows, width = len(table) - 1, table.shape[1]
        tp = native.pointer(table)
        n = self.PHASE_SIZE
        head = self._phase_stepper(fast, state[:n], tp, t_rows, width)
        if self.position_ is None:
            return head
        hp, pos = self.hp_, self.position_
        y, z = state[n : n + 3], state[n + 3 : n + 6]
        goal = np.ascontiguousarray(pos.goal, dtype=float)
        yp, zp, gp = native.pointer(y), native.pointer(z), native.pointer(goal)
        alpha, beta = float(hp["alpha_z"]), float(hp["beta_z"])

        def step(first: float, spacing: float, count: int, h: float) -> None:
            head(first, spacing, count, h)
            fast.phase_linear(
                yp, zp, 3, gp, alpha, beta, tp, t_rows, width, 3, first, spacing, count, h
            )
            step.keep = (y, z, goal, table)  # type: ignore[attr-defined]

        return step

    @abstractmethod
    def _phase_stepper(
        self, fast: Any, part: np.ndarray, table: Any, t_rows: int, width: int
    ) -> Callable[[float, float, int, float], None]:
        """The method's part of :meth:`phase_stepper` (``part`` the method's slice of the state,
        ``table`` a pointer to the forcing table)."""

    def phase_output(
        self, state: list[float], big_omega: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Orientation (4,) w x y z, world angular velocity (3,) rad/s at ``big_omega`` rad/s, and
        position (3,) m or None, of a :meth:`phase_state`."""
        n = self.PHASE_SIZE
        q, omega = self._phase_output(state[:n], big_omega)
        p = None if self.position_ is None else np.array(state[n : n + 3])
        return q, omega, p

    PHASE_SIZE: ClassVar[int]
    """Length of the method's part of a :meth:`phase_state` (checked at registration)."""

    @abstractmethod
    def _phase_state(self) -> list[float]:
        """The method's part of :meth:`phase_state`: its phase-0 state on the limit cycle."""

    @abstractmethod
    def _phase_step(
        self, state: list[float], forcing: list[list[float]], step: float
    ) -> list[float]:
        """The method's part of :meth:`phase_step` (forcing rows may carry more columns)."""

    @abstractmethod
    def _phase_output(self, state: list[float], big_omega: float) -> tuple[np.ndarray, np.ndarray]:
        """Orientation (4,) and world angular velocity (3,) rad/s of the method's part."""


class OnlineLearning(PhaseStepping):
    """A model whose weights, centre and goal are learned row by row (RLS in phase)."""

    @staticmethod
    @abstractmethod
    def _tangent_target(
        zeta: np.ndarray,
        dzeta: np.ndarray,
        ddzeta: np.ndarray,
        mu: np.ndarray,
        goal: np.ndarray,
        hp: dict,
    ) -> np.ndarray:
        """Forcing targets (amplitude divided out), shape (n, 3), of samples given by their
        tangent coordinates at ``mu`` and phase derivatives (n, 3) each; ``goal`` as
        :meth:`_online_goal` gives it. Batch RLS fits and the online learner use it."""

    @abstractmethod
    def _online_goal(self, mu: np.ndarray, zeta_mean: np.ndarray) -> np.ndarray:
        """The method's goal for a cycle of mean tangent coordinates ``zeta_mean`` at ``mu``."""

    @abstractmethod
    def _online_set(self, mu: np.ndarray, goal: np.ndarray) -> None:
        """Set the learned centre and goal attributes."""

    @abstractmethod
    def _online_start(self, mu: np.ndarray, zeta0: np.ndarray, dzeta0: np.ndarray) -> None:
        """Set ``q0_`` and ``velocity0_`` from the phase-0 tangent state."""
