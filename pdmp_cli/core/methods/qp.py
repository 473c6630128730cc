"""QP-DMP: a periodic DMP written directly on unit quaternions (paper §IV-B, docs/equations.md).

Dynamics (``Omega``, ``A_r`` diagonal; ``omega = Omega eta`` the world-frame angular velocity)::

    eta_dot = Omega (alpha_z (beta_z 2 Log(g * conj(q)) - eta) + A_r f(phi))
    q_dot   = 1/2 (Omega eta) * q,   i.e.  q(t + dt) = Exp(dt/2 Omega eta) * q   (constant eta)

Fitting target (phase units, ``omega' = d omega / d phi / Omega``)::

    f = A_r^-1 (omega'_phi - alpha_z (beta_z 2 Log(g * conj(q)) - omega_phi))

Integrators
-----------
``rkmk4``
    Runge-Kutta-Munthe-Kaas of order 4 on S^3 x R^3: the orientation only ever moves by
    ``Exp(.) * q``, so the norm stays 1 to rounding; default.
``euler``
    The paper's scheme: explicit Euler for ``eta`` and ``q <- Exp(dt/2 Omega eta) * q``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from pdmp_cli.core import native
from pdmp_cli.core.dmp.basis import StepForcing
from pdmp_cli.core.dmp.periodic_dmp import auto_substeps
from pdmp_cli.core.dmp.quaternion_dmp import MAX_REACH_DEG, DemoProfile, PeriodicQuaternionDmp
from pdmp_cli.core.dmp.rollout import Rollout, RolloutSpec
from pdmp_cli.core.dmp.stepping import OnlineLearning
from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.rotations import quaternion as quat

__all__ = ["QpDmp"]

_CHUNK = 32768
_SETTLE_CYCLES = 8  # most cycles integrated to find the limit cycle at another amplitude

MAX_GOAL_ANGLE = np.pi - 0.2
"""Largest rotation (rad) between the goal and any orientation of the cycle that QP-DMP accepts.

The spring ``2 Log(g * conj(q))`` has transverse stiffness ``theta cot theta`` (``theta`` half the
rotation), which vanishes at 180 deg and turns negative beyond: the cycle stops being an attractor.
Measured: a 0.3 rad perturbation converges at 155 deg, and is not removed at 183 deg."""


def _spring(goal: np.ndarray, q: np.ndarray) -> np.ndarray:
    """QP-DMP's spring ``2 Log(g * conj(q))`` at orientations ``q`` (n, 4), shape (n, 3)."""
    return 2.0 * quat.log(quat.multiply(goal, quat.conjugate(q)))


def _target(
    q: np.ndarray,
    w: np.ndarray,
    dw: np.ndarray,
    goal: np.ndarray,
    hp: dict,
    spring: np.ndarray | None = None,
) -> np.ndarray:
    """QP-DMP's forcing target at orientations ``q`` with phase velocities ``w`` and their
    derivatives ``dw`` (all (n, .)), amplitude divided out (``spring``: :func:`_spring` of
    ``q``, when already at hand)."""
    if spring is None:
        spring = _spring(goal, q)
    return (dw - hp["alpha_z"] * (hp["beta_z"] * spring - w)) / np.asarray(hp["amplitude"])


def _spectral_derivative(x: np.ndarray) -> np.ndarray:
    """d/dphi of samples of a smooth periodic signal on a uniform grid over [0, 2 pi), axis 0."""
    m = len(x)
    k = np.fft.rfftfreq(m, d=1.0 / m)
    spec = np.fft.rfft(x, axis=0) * (1j * k)[:, None]
    if m % 2 == 0:
        spec[-1] = 0.0  # the Nyquist term has no well-defined derivative
    return np.fft.irfft(spec, n=m, axis=0)


class QpDmp(PeriodicQuaternionDmp, OnlineLearning):
    """Unit-quaternion periodic DMP.

    Hyperparameters: the ``qp`` schema of :data:`pdmp_cli.core.methods.METHODS` (listed below).

    Attributes (after ``fit``)
    --------------------------
    weights_ : ndarray, shape (N, 3)
    goal_ : ndarray, shape (4,), w x y z
    period_ : float, seconds
    q0_, velocity0_ : phase-0 orientation (4,) and ``eta = omega / Omega`` (3,)
    """

    method = "qp"

    def _fit_profile(self, profile: DemoProfile) -> None:
        hp = self.hp_
        q, w = profile.cycle_and_velocity()
        if hp["goal"] == "mean":
            goal = profile.mu.copy()
        elif hp["goal"] == "identity":
            goal = quat.IDENTITY.copy()
        else:
            goal = np.asarray(hp["goal"], dtype=float)
        if goal @ profile.mu < 0.0:
            goal = -goal  # same rotation, on the demonstration's hemisphere
        spring = _spring(goal, q)
        farthest = float(np.max(np.linalg.norm(spring, axis=1)))
        if farthest > MAX_GOAL_ANGLE:
            other = (
                f"{option('goal', 'mean')} (the middle of its path)"
                if hp["goal"] != "mean"
                else f"{option('method', 'rmp')} (whose chart holds up to {MAX_REACH_DEG:.0f} deg)"
            )
            raise InputError(
                f"goal: the demonstration comes {np.degrees(farthest):.0f} deg from the goal "
                f"along its path; QP-DMP converges only when every orientation of the cycle is "
                f"within {np.degrees(MAX_GOAL_ANGLE):.0f} deg of it (the spring "
                f"2 Log(g * conj(q)) loses its stiffness at 180 deg); use {other}"
            )
        self.weights_ = self._solve_weights(
            profile,
            _target(q, w, _spectral_derivative(w), goal, hp, spring),
            lambda z, dz, ddz: self._tangent_target(z, dz, ddz, profile.mu, goal, hp),
        )
        self.goal_ = goal
        self.q0_ = q[0].copy()
        self.velocity0_ = w[0].copy()

    @staticmethod
    def _tangent_target(
        zeta: np.ndarray,
        dzeta: np.ndarray,
        ddzeta: np.ndarray,
        mu: np.ndarray,
        goal: np.ndarray,
        hp: dict,
    ) -> np.ndarray:
        """Forcing targets (amplitude divided out) at samples given by their tangent coordinates
        at ``mu`` and phase derivatives (n, 3): ``d omega / d phi`` from each sample's local
        expansion ``zeta(phi +- e)``."""
        e = 1e-4
        ahead = quat.angular_velocity_from_tangent(
            zeta + e * dzeta + 0.5 * e * e * ddzeta, dzeta + e * ddzeta
        )
        behind = quat.angular_velocity_from_tangent(
            zeta - e * dzeta + 0.5 * e * e * ddzeta, dzeta - e * ddzeta
        )
        q = quat.exp_mu(zeta, mu)
        w = quat.angular_velocity_from_tangent(zeta, dzeta)
        return _target(q, w, (ahead - behind) / (2.0 * e), goal, hp)

    def _online_goal(self, mu: np.ndarray, zeta_mean: np.ndarray) -> np.ndarray:
        return quat.exp_mu(zeta_mean, mu)

    def _online_set(self, mu: np.ndarray, goal: np.ndarray) -> None:
        self._forget()
        self.goal_ = goal

    def _online_start(self, mu: np.ndarray, zeta0: np.ndarray, dzeta0: np.ndarray) -> None:
        self._forget()
        self.q0_ = quat.exp_mu(zeta0, mu)
        self.velocity0_ = quat.angular_velocity_from_tangent(zeta0, dzeta0)

    STATE = {  # noqa: RUF012 (read-only table)
        **PeriodicQuaternionDmp.STATE,
        "goal": ((4,), "quaternion"),
    }

    @classmethod
    def from_learned_state(cls, hyperparameters: dict, state: dict) -> QpDmp:
        # q and -q are one orientation, but the spring 2 Log(g * conj(q)) takes the long way
        # round when g and q lie in opposite hemispheres: put the goal beside the cycle's start,
        # so a model file whose quaternions were negated generates the same motion.
        est = super().from_learned_state(hyperparameters, state)
        if float(est.goal_ @ est.q0_) < 0.0:
            est.goal_ = -est.goal_
        return est  # type: ignore[return-value]

    PHASE_SIZE = 7  # q (w x y z) and eta = omega / Omega

    def _phase_state(self) -> list[float]:
        return [*map(float, self.q0_), *map(float, self.velocity0_)]

    def _phase_step(
        self, state: list[float], forcing: list[list[float]], step: float
    ) -> list[float]:
        hp = self.hp_
        params = (1.0, float(hp["alpha_z"]), float(hp["beta_z"]), *map(float, self.goal_), step)
        one = _euler_step if hp["integrator"] == "euler" else _rkmk4_step
        f = forcing
        for k in range(0, len(f) - 1, 2):
            state = one(state, f[k], f[k + 1], f[k + 2], params)
        return state

    def _phase_stepper(
        self, fast: Any, part: np.ndarray, table: Any, t_rows: int, width: int
    ) -> Callable[[float, float, int, float], None]:
        from pdmp_cli.core import native

        hp = self.hp_
        params = np.array(
            [1.0, float(hp["alpha_z"]), float(hp["beta_z"]), *map(float, self.goal_), 0.0]
        )
        sp, pp = native.pointer(part), native.pointer(params)
        euler = int(hp["integrator"] == "euler")

        def step(first: float, spacing: float, count: int, h: float) -> None:
            params[7] = h
            fast.phase_qp(sp, pp, euler, table, t_rows, width, first, spacing, count)
            step.keep = (part, params)  # type: ignore[attr-defined]

        return step

    def _phase_output(self, state: list[float], big_omega: float) -> tuple[np.ndarray, np.ndarray]:
        return np.array(state[:4]), big_omega * np.array(state[4:])

    def _request(self, *args: Any, **kwargs: Any) -> RolloutSpec:
        spec = super()._request(*args, **kwargs)
        if spec.amplitude != 1.0:
            self._amplitude_cycle(spec.amplitude)  # refuses an amplitude past the spring's reach
        return spec

    def _start_state(
        self, q0: np.ndarray | None, v0: np.ndarray | None, amplitude: float
    ) -> tuple[np.ndarray, np.ndarray]:
        # The nonlinear spring does not scale: the default start is the phase-0 state of the
        # limit cycle at this amplitude (found by integrating), not the unscaled one.
        if amplitude == 1.0 or (q0 is not None and v0 is not None):
            return super()._start_state(q0, v0, amplitude)
        qa, va, _ = self._amplitude_cycle(amplitude)
        return (qa if q0 is None else q0), (va if v0 is None else v0)

    def _amplitude_cycle(self, amplitude: float) -> tuple[np.ndarray, np.ndarray, float]:
        """The phase-0 orientation and velocity of the limit cycle at ``amplitude`` (times the
        model's ``A_r``) and its farthest angle (rad) from the goal; refuses an amplitude whose
        cycle comes farther than :data:`MAX_GOAL_ANGLE`, naming the largest one that does not.
        Cached per amplitude (a streamed rollout asks once per piece)."""
        cache = self.__dict__.setdefault("_cache_amplitude_cycles", {})
        if amplitude not in cache:
            cache[amplitude] = self._settle_cycle(amplitude)
        q, v, farthest = cache[amplitude]
        if farthest > MAX_GOAL_ANGLE:
            safe = self._largest_safe_amplitude(amplitude)
            raise InputError(
                f"{option('amplitude', amplitude)}: QP-DMP's cycle would come "
                f"{np.degrees(farthest):.0f} deg from its goal, past the "
                f"{np.degrees(MAX_GOAL_ANGLE):.0f} deg where the spring 2 Log(g * conj(q)) "
                f"loses its stiffness (the cycle would no longer attract); the largest safe "
                f"amplitude is {safe:.3g}"
            )
        return q, v, farthest

    def _settle_cycle(self, amplitude: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Integrate from the scaled phase-0 state (the tangent excursion about the goal and
        the velocity times ``amplitude``) until a whole cycle returns to its start: the
        transformation system contracts by about ``exp(-pi alpha_z)`` a cycle, so two cycles
        settle it to rounding; up to :data:`_SETTLE_CYCLES` if not."""
        m = 256
        period = self.period_
        spec = RolloutSpec(
            n_samples=m + 1,
            dt=period / m,
            period_s=period,
            amplitude=float(amplitude),
            substeps=self.substeps_for(period / m, period),
        )
        offset = quat.multiply(self.q0_, quat.conjugate(self.goal_))
        excursion = quat.log(offset if offset[0] >= 0.0 else -offset)
        q = quat.multiply(quat.exp(amplitude * excursion), self.goal_)
        state = np.concatenate([q, amplitude * self.velocity0_])[None, :]
        farthest = 0.0
        for cycle in range(_SETTLE_CYCLES):
            q_out, eta_out = self._steps(state, spec, None)
            end = np.concatenate([q_out[-1, 0], eta_out[-1, 0]])
            moved = float(np.max(np.abs(end - state[0])))
            state = end[None, :]
            farthest = float(np.max(quat.geodesic_distance(q_out[:, 0], self.goal_)))
            if not np.all(np.isfinite(end)):
                return end[:4], end[4:], np.inf
            if cycle >= 1 and moved < 1e-12:
                break
        return state[0, :4].copy(), state[0, 4:].copy(), farthest

    def _largest_safe_amplitude(self, unsafe: float) -> float:
        """Bisection between 1 (the fitted cycle) and ``unsafe`` for the largest amplitude
        whose cycle stays within :data:`MAX_GOAL_ANGLE` of the goal (to 0.1 %)."""
        lo, hi = min(1.0, unsafe), unsafe
        while hi - lo > 1e-3 * hi:
            mid = 0.5 * (lo + hi)
            if self._settle_cycle(mid)[2] > MAX_GOAL_ANGLE:
                hi = mid
            else:
                lo = mid
        return lo

    def _auto_substeps(self, dt: float, period: float) -> int:
        hp = self.hp_
        return auto_substeps(hp["integrator"], hp["alpha_z"], hp["beta_z"], period, dt)

    def _frame_reference(self) -> np.ndarray:
        return self.goal_

    def _sign_reference(self) -> np.ndarray:
        return self.q0_

    def _rollout_batch(
        self, starts_q: np.ndarray, spec: RolloutSpec, goal: np.ndarray | None
    ) -> list[Rollout] | None:
        rotation = self._goal_rotation(goal)
        q = (
            starts_q.copy()
            if rotation is None
            else quat.multiply(quat.conjugate(rotation), starts_q)
        )
        signs = np.where(q @ self.q0_ < 0.0, -1.0, 1.0)
        q = q * signs[:, None]
        state = np.concatenate([q, np.tile(self.velocity0_, (len(q), 1))], axis=1)
        q_out, eta_out = self._steps(state, spec, None)
        q_out *= signs[None, :, None]
        omega = spec.big_omega * eta_out
        if rotation is not None:
            q_out, omega = self._rotated(rotation, q_out, omega, starts_q)
        t = spec.t_s
        return [
            Rollout(t_s=t, q_wxyz=q_out[:, i], omega=omega[:, i], velocity=eta_out[:, i])
            for i in range(len(q))
        ]

    def _integrate(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        spec: RolloutSpec,
        progress: Callable[[int, int], None] | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q_out, eta_out = self._steps(np.concatenate([q0, v0])[None, :], spec, progress)
        return q_out[:, 0], spec.big_omega * eta_out[:, 0], eta_out[:, 0]

    def _steps(
        self,
        state: np.ndarray,
        spec: RolloutSpec,
        progress: Callable[[int, int], None] | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate R rollouts from ``state`` (R, 7) = ``q`` (w x y z), ``eta``; returns ``q``
        (n, R, 4) and ``eta`` (n, R, 3) at the spec's sample times (the forcing phase carries on
        exactly from ``spec.first_step`` for a continued rollout).

        The compiled kernel runs all rollouts where installed; otherwise each steps on plain
        floats (:func:`_rkmk4_step`, the reference, tested equal to the kernel).
        """
        hp = self.hp_
        n, substeps = spec.n_samples, spec.substeps
        step_s = spec.dt / substeps
        r = len(state)
        n_steps = (n - 1) * substeps
        params = (
            spec.big_omega,
            float(hp["alpha_z"]),
            float(hp["beta_z"]),
            *map(float, self.goal_),
            step_s,
        )
        amp = spec.amplitude * np.asarray(hp["amplitude"])
        half_steps = StepForcing(0.5 * step_s * spec.big_omega, self.weights_, hp["h"], amp)
        euler = hp["integrator"] == "euler"
        fast = native.kernels()
        out = np.empty((n, r, 7))
        out[0] = state
        for start in range(0, n_steps, _CHUNK):
            stop = min(start + _CHUNK, n_steps)
            f = half_steps(2 * (spec.first_step + start), 2 * (stop - start) + 1)
            if fast is not None:
                block = fast.qp_steps(state, f, np.array(params), stop - start, euler)
            else:
                forcing = f.tolist()
                block = np.concatenate(
                    [
                        _python_steps(row.tolist(), forcing, params, stop - start, euler)
                        for row in state
                    ],
                    axis=1,
                )
            state = block[-1]
            # Keep every substeps-th state: step s (1-based) lands in output row s // substeps.
            first = (-(start + 1)) % substeps
            kept = block[first::substeps]
            out[(start + 1 + first + np.arange(len(kept)) * substeps) // substeps] = kept
            if progress is not None:
                progress(stop, n_steps)
        return out[:, :, :4], out[:, :, 4:]


def _python_steps(
    state: list[float], f: list[list[float]], p: tuple[float, ...], count: int, euler: bool
) -> np.ndarray:
    """``count`` steps of one rollout on plain floats; returns (count, 1, 7)."""
    step = _euler_step if euler else _rkmk4_step
    states = []
    for k in range(count):
        state = step(state, f[2 * k], f[2 * k + 1], f[2 * k + 2], p)
        states.append(state)
    return np.asarray(states)[:, None, :]


# -- per-step kernels on plain floats (a rollout's inner loop) -------------------------------------
def _accel(
    qw: float,
    qx: float,
    qy: float,
    qz: float,
    ex: float,
    ey: float,
    ez: float,
    f: list[float],
    p: tuple[float, ...],
) -> tuple[float, float, float]:
    """``eta_dot`` at orientation ``q`` and velocity ``eta`` with forcing ``f``."""
    big_omega, alpha, beta, gw, gx, gy, gz, _ = p
    # r = g * conj(q)
    rw = gw * qw + gx * qx + gy * qy + gz * qz
    rx = -gw * qx + gx * qw - gy * qz + gz * qy
    ry = -gw * qy + gx * qz + gy * qw - gz * qx
    rz = -gw * qz - gx * qy + gy * qx + gz * qw
    nv = math.sqrt(rx * rx + ry * ry + rz * rz)
    k = 2.0 * beta * (math.atan2(nv, rw) / nv if nv > 0.0 else 1.0)
    return (
        big_omega * (alpha * (k * rx - ex) + f[0]),
        big_omega * (alpha * (k * ry - ey) + f[1]),
        big_omega * (alpha * (k * rz - ez) + f[2]),
    )


def _rotate(
    vx: float, vy: float, vz: float, qw: float, qx: float, qy: float, qz: float
) -> tuple[float, float, float, float]:
    """``Exp(v / 2) * q`` for a rotation vector ``v``."""
    hx, hy, hz = 0.5 * vx, 0.5 * vy, 0.5 * vz
    nn = math.sqrt(hx * hx + hy * hy + hz * hz)
    c = math.cos(nn)
    s = math.sin(nn) / nn if nn > 1e-8 else 1.0 - nn * nn / 6.0
    ew, ex, ey, ez = c, s * hx, s * hy, s * hz
    return (
        ew * qw - ex * qx - ey * qy - ez * qz,
        ew * qx + ex * qw + ey * qz - ez * qy,
        ew * qy - ex * qz + ey * qw + ez * qx,
        ew * qz + ex * qy - ey * qx + ez * qw,
    )


def _renormalize(q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """Remove the rounding drift of a long product of unit quaternions (a no-op to 1e-16)."""
    inv = 1.0 / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] * inv, q[1] * inv, q[2] * inv, q[3] * inv)


def _dexpinv(
    ux: float, uy: float, uz: float, kx: float, ky: float, kz: float
) -> tuple[float, float, float]:
    """``k - 1/2 u x k + 1/12 u x (u x k)``: the inverse exp derivative to fourth order."""
    cx, cy, cz = uy * kz - uz * ky, uz * kx - ux * kz, ux * ky - uy * kx
    ddx, ddy, ddz = uy * cz - uz * cy, uz * cx - ux * cz, ux * cy - uy * cx
    return (
        kx - 0.5 * cx + ddx / 12.0,
        ky - 0.5 * cy + ddy / 12.0,
        kz - 0.5 * cz + ddz / 12.0,
    )


def _rkmk4_step(
    s: list[float], f0: list[float], fm: list[float], f1: list[float], p: tuple[float, ...]
) -> list[float]:
    """One RKMK4 step on plain floats: the reference of the compiled kernel
    (``native.Kernels.qp_steps``); the tests hold the two equal."""
    qw, qx, qy, qz, ex, ey, ez = s
    big_omega, h = p[0], p[7]
    hh = 0.5 * h
    # stage 1
    a1 = _accel(qw, qx, qy, qz, ex, ey, ez, f0, p)
    u1 = (big_omega * ex, big_omega * ey, big_omega * ez)
    # stage 2
    e2 = (ex + hh * a1[0], ey + hh * a1[1], ez + hh * a1[2])
    v2 = (hh * u1[0], hh * u1[1], hh * u1[2])
    q2 = _rotate(*v2, qw, qx, qy, qz)
    a2 = _accel(*q2, *e2, fm, p)
    u2 = _dexpinv(*v2, big_omega * e2[0], big_omega * e2[1], big_omega * e2[2])
    # stage 3
    e3 = (ex + hh * a2[0], ey + hh * a2[1], ez + hh * a2[2])
    v3 = (hh * u2[0], hh * u2[1], hh * u2[2])
    q3 = _rotate(*v3, qw, qx, qy, qz)
    a3 = _accel(*q3, *e3, fm, p)
    u3 = _dexpinv(*v3, big_omega * e3[0], big_omega * e3[1], big_omega * e3[2])
    # stage 4
    e4 = (ex + h * a3[0], ey + h * a3[1], ez + h * a3[2])
    v4 = (h * u3[0], h * u3[1], h * u3[2])
    q4 = _rotate(*v4, qw, qx, qy, qz)
    a4 = _accel(*q4, *e4, f1, p)
    u4 = _dexpinv(*v4, big_omega * e4[0], big_omega * e4[1], big_omega * e4[2])
    h6 = h / 6.0
    v = [h6 * (u1[i] + 2.0 * u2[i] + 2.0 * u3[i] + u4[i]) for i in range(3)]
    qn = _renormalize(_rotate(*v, qw, qx, qy, qz))
    return [
        *qn,
        ex + h6 * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0]),
        ey + h6 * (a1[1] + 2.0 * a2[1] + 2.0 * a3[1] + a4[1]),
        ez + h6 * (a1[2] + 2.0 * a2[2] + 2.0 * a3[2] + a4[2]),
    ]


def _euler_step(
    s: list[float], f0: list[float], fm: list[float], f1: list[float], p: tuple[float, ...]
) -> list[float]:
    qw, qx, qy, qz, ex, ey, ez = s
    big_omega, h = p[0], p[7]
    a = _accel(qw, qx, qy, qz, ex, ey, ez, f0, p)
    qn = _renormalize(
        _rotate(h * big_omega * ex, h * big_omega * ey, h * big_omega * ez, qw, qx, qy, qz)
    )
    return [*qn, ex + h * a[0], ey + h * a[1], ez + h * a[2]]
