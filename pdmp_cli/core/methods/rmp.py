"""RMP-DMP: a classic periodic DMP in the tangent space at the centre ``mu`` (paper §IV-A).

``zeta_t = Log(q_t * conj(mu))`` is encoded with one periodic DMP per axis on a common phase; a
rollout maps back with ``q = Exp(zeta) * mu``, so every output quaternion has unit norm by
construction.
The tangent goal ``g`` is the cycle mean of ``zeta`` (zero when ``mu`` is the Karcher mean).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pdmp_cli.core import native
from pdmp_cli.core.dmp import periodic_dmp
from pdmp_cli.core.dmp.linear import LinearDmp
from pdmp_cli.core.dmp.quaternion_dmp import MAX_REACH_DEG, DemoProfile, PeriodicQuaternionDmp
from pdmp_cli.core.dmp.rollout import Rollout, RolloutSpec
from pdmp_cli.core.dmp.stepping import OnlineLearning
from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.rotations import scalar

__all__ = ["RmpDmp"]


class RmpDmp(PeriodicQuaternionDmp, OnlineLearning):
    """Riemannian-metric periodic DMP.

    Hyperparameters: the ``rmp`` schema of :data:`pdmp_cli.core.methods.METHODS` (listed below).

    Attributes (after ``fit``)
    --------------------------
    weights_ : ndarray, shape (N, 3)
    mu_ : ndarray, shape (4,), centre, w x y z
    goal_ : ndarray, shape (3,), tangent goal
    period_ : float, seconds
    q0_, velocity0_ : phase-0 orientation (4,) and ``z = zeta_dot / Omega`` (3,)
    """

    method = "rmp"

    def _centre(self, q: np.ndarray) -> np.ndarray:
        centre = self.hp_["centre"]
        if centre == "mean":
            return quat.path_mean(q)
        if centre == "first":
            return q[0].copy()
        mu = np.asarray(centre, dtype=float)
        return mu if float(np.sum(q @ mu)) >= 0.0 else -mu  # the chart beside the path, not across

    def _fit_profile(self, profile: DemoProfile) -> None:
        hp = self.hp_
        goal = profile.zeta.mean(axis=0)
        self.weights_ = self._solve_weights(
            profile,
            self._tangent_target(profile.zeta, profile.dzeta, profile.ddzeta, profile.mu, goal, hp),
            lambda z, dz, ddz: self._tangent_target(z, dz, ddz, profile.mu, goal, hp),
        )
        self.mu_ = profile.mu
        self.goal_ = goal
        self.q0_ = quat.exp_mu(profile.zeta[0], profile.mu)
        self.velocity0_ = profile.dzeta[0].copy()

    @staticmethod
    def _tangent_target(
        zeta: np.ndarray,
        dzeta: np.ndarray,
        ddzeta: np.ndarray,
        mu: np.ndarray,
        goal: np.ndarray,
        hp: dict,
    ) -> np.ndarray:
        """Forcing targets (amplitude divided out) of tangent coordinates and their phase
        derivatives (n, 3); ``goal`` is the tangent goal."""
        f = periodic_dmp.forcing_target(zeta, dzeta, ddzeta, goal, hp["alpha_z"], hp["beta_z"])
        return f / np.asarray(hp["amplitude"])

    def _online_goal(self, mu: np.ndarray, zeta_mean: np.ndarray) -> np.ndarray:
        return zeta_mean

    def _online_set(self, mu: np.ndarray, goal: np.ndarray) -> None:
        self._forget()
        self.mu_, self.goal_ = mu, goal

    def _online_start(self, mu: np.ndarray, zeta0: np.ndarray, dzeta0: np.ndarray) -> None:
        self._forget()
        self.q0_ = quat.exp_mu(zeta0, mu)
        self.velocity0_ = np.asarray(dzeta0, dtype=float).copy()

    STATE = {  # noqa: RUF012 (read-only table)
        **PeriodicQuaternionDmp.STATE,
        "mu": ((4,), "quaternion"),
        "goal": ((3,), "vector"),
    }

    PHASE_SIZE = 6  # the tangent coordinates y (at mu) and z = dy/dphi

    def _phase_state(self) -> list[float]:
        return [*map(float, quat.log_mu(self.q0_, self.mu_)), *map(float, self.velocity0_)]

    def _phase_step(
        self, state: list[float], forcing: list[list[float]], step: float
    ) -> list[float]:
        hp = self.hp_
        y, z = periodic_dmp.phase_rk4(
            state[:3], state[3:6], forcing, hp["alpha_z"], hp["beta_z"], self.goal_.tolist(), step
        )
        return y + z

    def _phase_stepper(
        self, fast: Any, part: np.ndarray, table: Any, t_rows: int, width: int
    ) -> Callable[[float, float, int, float], None]:
        from pdmp_cli.core import native

        y, z = part[:3], part[3:6]
        goal = np.ascontiguousarray(self.goal_, dtype=float)
        yp, zp, gp = native.pointer(y), native.pointer(z), native.pointer(goal)
        alpha, beta = float(self.hp_["alpha_z"]), float(self.hp_["beta_z"])

        def step(first: float, spacing: float, count: int, h: float) -> None:
            fast.phase_linear(
                yp, zp, 3, gp, alpha, beta, table, t_rows, width, 0, first, spacing, count, h
            )
            step.keep = (y, z, goal)  # type: ignore[attr-defined]

        return step

    def _phase_output(self, state: list[float], big_omega: float) -> tuple[np.ndarray, np.ndarray]:
        y, z = state[:3], state[3:]
        q = scalar.exp_times(y, self.mu_.tolist())  # type: ignore[arg-type]
        w = scalar.tangent_angular_velocity(
            y, (big_omega * z[0], big_omega * z[1], big_omega * z[2])
        )  # type: ignore[arg-type]
        return np.array(q), np.array(w)

    def _linear(self) -> LinearDmp:
        """The tangent-space DMP of the learned state (A_r the forcing gain of each axis)."""
        return LinearDmp.of(self.hp_, self.weights_, self.goal_, self.hp_["amplitude"])

    def _auto_substeps(self, dt: float, period: float) -> int:
        return self._linear().substeps(period, dt)

    def _frame_reference(self) -> np.ndarray:
        return self.mu_

    def _sign_reference(self) -> np.ndarray:
        return self.mu_

    def _start_state(
        self, q0: np.ndarray | None, v0: np.ndarray | None, amplitude: float
    ) -> tuple[np.ndarray, np.ndarray]:
        # The linear DMP scales exactly: the default start moves onto the scaled cycle.
        self._check_reach(amplitude)
        # A model file holds q0 of either sign: its coordinates are those within 180 deg.
        q_near = self.q0_ if float(self.q0_ @ self.mu_) >= 0.0 else -self.q0_
        zeta0, z0 = self._linear().start(quat.log_mu(q_near, self.mu_), self.velocity0_, amplitude)
        if q0 is None:
            self._remember(zeta0)
            q0 = quat.exp_mu(zeta0, self.mu_)
        return q0, (z0 if v0 is None else v0)

    def _check_reach(self, amplitude: float) -> None:
        """Refuse an amplitude whose scaled cycle ``g + A (zeta - g)`` turns farther from the
        centre than :data:`MAX_REACH_DEG` (as a fit refuses such a demonstration): near the
        centre's antipode ``Log`` jumps, so a start or a continued piece there would land on
        another point of the tangent space. Names the largest amplitude that fits."""
        if amplitude == 1.0:
            return
        cycle = self.__dict__.get("_cache_tangent_cycle")
        if cycle is None:  # one settled cycle in tangent coordinates, at 256 samples
            dt = self.period_ / 256
            cycle = self._linear().rollout(
                quat.log_mu(self.q0_, self.mu_),
                self.velocity0_,
                big_omega=2.0 * np.pi / self.period_,
                dt=dt,
                n_samples=257,
                substeps=self._auto_substeps(dt, self.period_),
            )[0]
            self._cache_tangent_cycle = cycle
        d = cycle - self.goal_
        reach = 2.0 * float(np.max(np.linalg.norm(self.goal_ + amplitude * d, axis=1)))
        limit = np.radians(MAX_REACH_DEG)
        if reach <= limit:
            return
        # Largest A with |g + A d| <= limit / 2 at every sample (the positive root of each).
        a2, b = np.sum(d * d, axis=1), 2.0 * d @ self.goal_
        c = float(self.goal_ @ self.goal_) - (limit / 2.0) ** 2
        moving = a2 > 1e-300
        roots = (-b[moving] + np.sqrt(b[moving] ** 2 - 4.0 * a2[moving] * c)) / (2.0 * a2[moving])
        raise InputError(
            f"{option('amplitude', amplitude)}: RMP-DMP's cycle would turn "
            f"{np.degrees(reach):.0f} deg from its centre, past the {MAX_REACH_DEG:.0f} deg its "
            f"tangent space holds (near 360 deg Log jumps); the largest amplitude that fits is "
            f"{float(np.min(roots)):.3g}"
        )

    def _rollout_batch(
        self, starts_q: np.ndarray, spec: RolloutSpec, goal: np.ndarray | None
    ) -> list[Rollout] | None:
        # The tangent-space DMP is linear and per axis: R rollouts are 3R independent axes of one
        # recurrence, with the weights, goal and amplitude repeated.
        self._check_reach(spec.amplitude)
        r = len(starts_q)
        rotation = self._goal_rotation(goal)
        q0 = starts_q if rotation is None else quat.multiply(quat.conjugate(rotation), starts_q)
        signs = np.where(q0 @ self.mu_ < 0.0, -1.0, 1.0)
        y0 = quat.log_mu(q0 * signs[:, None], self.mu_).reshape(-1)
        z0 = np.tile(spec.amplitude * self.velocity0_, r)
        zeta, z = (
            self._linear()
            .tiled(r)
            .rollout(
                y0,
                z0,
                big_omega=spec.big_omega,
                dt=spec.dt,
                n_samples=spec.n_samples,
                substeps=spec.substeps,
                amplitude=spec.amplitude,
            )
        )
        zeta = zeta.reshape(spec.n_samples, r, 3)
        z = z.reshape(spec.n_samples, r, 3)
        q = quat.exp_mu(zeta, self.mu_) * signs[None, :, None]
        w = quat.angular_velocity_from_tangent(zeta, spec.big_omega * z)
        if rotation is not None:
            q, w = self._rotated(rotation, q, w, starts_q)
        t = spec.t_s
        return [Rollout(t_s=t, q_wxyz=q[:, i], omega=w[:, i], velocity=z[:, i]) for i in range(r)]

    def _integrate(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        spec: RolloutSpec,
        progress: Callable[[int, int], None] | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        big_omega = spec.big_omega
        zeta, z = self._linear().rollout(
            self._lift(q0),
            v0,
            big_omega=big_omega,
            dt=spec.dt,
            n_samples=spec.n_samples,
            substeps=spec.substeps,
            amplitude=spec.amplitude,
            first_step=spec.first_step,
            progress=progress,
        )
        if len(zeta):
            self._remember(zeta[-1])
        fast = native.kernels()
        if fast is not None:
            q, w = fast.tangent_output(zeta, z, self.mu_, big_omega)
        else:
            q = quat.exp_mu(zeta, self.mu_)
            w = quat.angular_velocity_from_tangent(zeta, big_omega * z)
        if len(q) and float(q[0] @ q0) < 0.0:  # a lift past 180 deg is -q0's: start at q0
            q = -q
        return q, w, z

    def _remember(self, zeta: np.ndarray) -> None:
        """Keep the tangent coordinates of a point this model rolled out to or started from
        (the last few), so that a rollout continued from it starts at the same coordinates."""
        known = self.__dict__.setdefault("_cache_known_points", [])
        known.append((quat.exp_mu(zeta, self.mu_), np.array(zeta, dtype=float)))
        del known[:-4]

    def _lift(self, q0: np.ndarray) -> np.ndarray:
        """Tangent coordinates at the centre of a start orientation: those of a point this
        model produced (its default start, the end of a rollout a stream continues) when ``q0``
        is that point, either sign; else ``Log(q0 * conj(mu))``. Past 180 deg from the centre
        ``q0`` and ``-q0`` have different coordinates and ``Log`` takes the nearer, so only the
        point's own coordinates continue a cycle that turns that far."""
        for q, zeta in reversed(self.__dict__.get("_cache_known_points", ())):
            if abs(float(q @ q0)) > 1.0 - 1e-12:
                return zeta
        return quat.log_mu(q0, self.mu_)
