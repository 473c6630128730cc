"""What RMP-DMP and QP-DMP share: hyperparameters, demonstration phase, smoothing, diagnostics.

A periodic quaternion DMP is fitted in phase units. The demonstration's samples get the phase
``phi = Omega t`` (``Omega = 2 pi / period``); their tangent coordinates at the mean,
``zeta = Log(q * conj(mu))``, are smoothed by a truncated Fourier series fitted over *all* samples
(so noise in a multi-cycle demo averages out and a one-cycle demo closes smoothly); the smoothed
cycle and its exact phase derivatives are then evaluated on a uniform phase grid, where each method
builds its forcing target and solves for the weights.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from pdmp_cli.core import fourier
from pdmp_cli.core import quaternion as quat
from pdmp_cli.core.errors import InputError, NotFittedError
from pdmp_cli.core.methods import method_spec
from pdmp_cli.core.regression import fit_weights
from pdmp_cli.core.schema import Param, ParameterError, numpydoc, resolve
from pdmp_cli.core.trajectory import Trajectory, as_trajectory, is_uniform, resample_uniform

__all__ = ["DemoProfile", "PeriodicQuaternionDmp", "Rollout"]

DIAGNOSTIC_CYCLES = 3
"""Cycles rolled out after fitting; the last one is compared with the demonstration."""

_CHUNK = 65536


@dataclass(frozen=True)
class Rollout:
    """A generated trajectory.

    Attributes
    ----------
    t_s : ndarray, shape (n,), seconds from phase 0
    q_wxyz : ndarray, shape (n, 4), unit quaternions, w x y z, sign-continuous
    omega : ndarray, shape (n, 3), world-frame angular velocity, rad/s
    velocity : ndarray, shape (n, 3), the method's internal velocity state in phase units
        (RMP: ``z = zeta_dot / Omega``; QP: ``eta = omega / Omega``)
    p_xyz : ndarray, shape (n, 3), or None: positions (metres) of a pose model
    p_velocity : ndarray, shape (n, 3), or None: their phase velocities ``p_dot / Omega``
    """

    t_s: np.ndarray
    q_wxyz: np.ndarray
    omega: np.ndarray
    velocity: np.ndarray
    p_xyz: np.ndarray | None = None
    p_velocity: np.ndarray | None = None

    def tail(self, start: int) -> Rollout:
        """The samples from index ``start`` on."""
        arrays = (getattr(self, f.name) for f in fields(self))
        return Rollout(*(None if a is None else a[start:] for a in arrays))


@dataclass(frozen=True)
class DemoProfile:
    """The smoothed demonstration cycle on a uniform phase grid.

    Attributes
    ----------
    phi : ndarray, shape (m,), radians in [0, 2 pi)
    zeta, dzeta, ddzeta : ndarray, shape (m, 3), tangent coordinates at ``mu`` and their first and
        second derivatives in phase (per radian)
    mu : ndarray, shape (4,), tangent-space centre, w x y z
    """

    phi: np.ndarray
    zeta: np.ndarray
    dzeta: np.ndarray
    ddzeta: np.ndarray
    mu: np.ndarray

    @property
    def q_wxyz(self) -> np.ndarray:
        """The smoothed cycle as unit quaternions, shape (m, 4)."""
        return quat.exp_mu(self.zeta, self.mu)

    @property
    def omega_phase(self) -> np.ndarray:
        """World-frame angular velocity per radian of phase, shape (m, 3)."""
        return quat.angular_velocity_from_tangent(self.zeta, self.dzeta)


@dataclass
class FitReport:
    """Facts about a fit, for the model's diagnostics and the user."""

    samples: int
    duration_s: float
    step_s: float
    harmonics: int
    resampled: bool
    max_error_rad: float = float("nan")
    rms_error_rad: float = float("nan")
    notes: list[str] = field(default_factory=list)
    period_source: str = "given"
    period_confidence: float | None = None
    position_max_error_m: float | None = None
    position_rms_error_m: float | None = None


class PeriodicQuaternionDmp:
    """Base of :class:`~pdmp_cli.core.rmp.RmpDmp` and :class:`~pdmp_cli.core.qp.QpDmp`.

    Keyword hyperparameters are those of the method's schema in
    :data:`pdmp_cli.core.methods.METHODS` (listed in each subclass's docstring); they are stored
    unchanged and checked by :meth:`resolved_hyperparameters` (scikit-learn's convention).
    """

    method: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.method:  # the documentation of the hyperparameters comes from the schema
            cls.__doc__ = (cls.__doc__ or "") + numpydoc(method_spec(cls.method).params)

    def __init__(self, **hyperparameters: Any) -> None:
        spec = method_spec(self.method)
        names = {p.name for p in spec.params}
        for key in hyperparameters:
            if key not in names:
                raise ParameterError(
                    key, f"not an option of method {self.method} (options: {', '.join(names)})"
                )
        for p in spec.params:
            setattr(self, p.name, hyperparameters.get(p.name, p.default))

    @classmethod
    def schema(cls) -> tuple[Param, ...]:
        """The method's hyperparameters (:class:`~pdmp_cli.core.schema.Param`)."""
        return method_spec(cls.method).params

    @classmethod
    def integrators(cls) -> tuple[str, ...]:
        """The integrators the method offers, its default first."""
        return method_spec(cls.method).param("integrator").choices

    def get_params(self) -> dict[str, Any]:
        """The hyperparameters as given (``None``: the schema's rule)."""
        return {p.name: getattr(self, p.name) for p in self.schema()}

    # -- hyperparameters ---------------------------------------------------------------------
    def resolved_hyperparameters(self) -> dict[str, Any]:
        """Hyperparameters with every default filled in and checked against the schema
        (:class:`~pdmp_cli.core.schema.ParameterError` names the first bad one)."""
        return resolve(self.schema(), self.get_params(), owner=f"method {self.method}")

    # -- fitting -----------------------------------------------------------------------------
    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise NotFittedError(f"this {type(self).__name__} is not fitted yet; call fit first")

    def _centre(self, q: np.ndarray) -> np.ndarray:
        """Tangent-space centre used to smooth the demonstration (the Karcher mean)."""
        return quat.karcher_mean(q)

    def _profile(
        self, traj: Trajectory, period: float | None, phase: np.ndarray | None, force: bool
    ) -> tuple[DemoProfile, FitReport]:
        """Phase, centre and smoothed cycle of a demonstration."""
        hp = self.hp_
        steps = np.diff(traj.t_s)
        gap = float(steps.max())
        if gap > MAX_GAP_STEPS * float(np.median(steps)):
            at = float(traj.t_s[int(np.argmax(steps))])
            raise InputError(
                f"a time gap of {gap:.6g} s at t = {at:.6g} s ({gap / np.median(steps):.0f}x the "
                f"median step): one demonstration must be sampled throughout; crop with "
                "--start/--end"
            )
        still = quat.geodesic_distance(traj.q_wxyz, traj.q_wxyz[0]).max()
        if still < 1e-9:
            raise InputError(
                "no motion: the orientation is constant, so there is no cycle to learn"
            )
        resampled = not is_uniform(traj.t_s)
        demo = resample_uniform(traj) if resampled else traj
        step = demo.median_step_s
        notes = list(traj.notes)
        if resampled:
            notes.append(f"resampled non-uniform timestamps to a uniform {step:.6g} s grid (slerp)")
            if phase is not None:
                phase = np.interp(demo.t_s, traj.t_s, phase)
        source, confidence = "given", None
        if phase is not None:
            phase = np.asarray(phase, dtype=float)
            turns = (phase[-1] - phase[0]) / (2.0 * np.pi)
            if not (np.all(np.isfinite(phase)) and turns > 0):
                raise InputError("phase: expected finite phases that advance over the record")
            if period is None:
                period = demo.duration_s / turns
            source = "oscillator"
        elif period is None:
            period, source, confidence, note = resolve_period(demo)
            notes.append(note)
        elif not (np.isfinite(period) and period > 0):
            raise InputError(f"period: expected a positive number of seconds, got {period!r}")
        per_cycle = period / step
        if per_cycle < 16:
            raise InputError(
                f"period: expected at least 16 samples per cycle, got {per_cycle:.3g} "
                f"({period:.6g} s at a {step:.6g} s step)"
            )
        harmonics = hp["harmonics"]
        if harmonics is None:
            harmonics = max(1, min(hp["n_basis"] // 2, int((per_cycle - 1) // 2)))
        omega = 2.0 * np.pi / period
        phi = omega * demo.t_s if phase is None else phase - phase[0]
        mu = self._centre(demo.q_wxyz)
        zeta = quat.log_mu(demo.q_wxyz, mu)
        reach = float(np.degrees(2.0 * np.max(np.linalg.norm(zeta, axis=1))))
        if reach > MAX_REACH_DEG:
            message = (
                f"the demonstration turns {reach:.0f} deg away from its centre: a movement "
                f"reaching past {MAX_REACH_DEG:.0f} deg (a crank turning full revolutions, whose "
                "quaternion cycle ends at -q) cannot be held in the tangent space at one centre "
                "(RMP-DMP) nor by QP-DMP's spring; crop it, or --force to fit anyway"
            )
            if not force:
                raise InputError(message)
            notes.append("--force: " + message.split("; crop it")[0])
        coef = fourier.fit(phi, zeta, harmonics)
        m = max(16 * hp["n_basis"], 1024)
        grid = 2.0 * np.pi * np.arange(m) / m
        profile = DemoProfile(
            phi=grid,
            zeta=fourier.evaluate(coef, grid),
            dzeta=fourier.evaluate(coef, grid, 1),
            ddzeta=fourier.evaluate(coef, grid, 2),
            mu=mu,
        )
        self.period_ = float(period)
        self.rate_hz_ = 1.0 / step
        self._demo = demo
        self._demo_phase = phi
        self._harmonics = harmonics
        report = FitReport(
            samples=len(traj),
            duration_s=traj.duration_s,
            step_s=step,
            harmonics=harmonics,
            resampled=resampled,
            notes=notes,
            period_source=source,
            period_confidence=confidence,
        )
        return profile, report

    def fit(
        self,
        traj: Trajectory | tuple | np.ndarray,
        q_wxyz: np.ndarray | None = None,
        *,
        period: float | None = None,
        phase: np.ndarray | None = None,
        position: bool = True,
        force: bool = False,
    ) -> PeriodicQuaternionDmp:
        """Learn the cycle of a demonstration.

        Parameters
        ----------
        traj : Trajectory, or arrays
            The demonstration: a :class:`Trajectory`, ``(t_s, q_wxyz)`` or
            ``(t_s, q_wxyz, p_xyz)``, or ``t_s`` with ``q_wxyz`` as the second argument
            (seconds; w x y z; validated and made sign-continuous as files are).
        q_wxyz : ndarray, shape (n, 4), or None
        period : float or None
            Period in seconds: every sample is used with phase ``2 pi t / period``. ``None``
            estimates it for a multi-cycle demonstration (:func:`resolve_period`), or takes a
            closed demonstration as one cycle (period = span + one sample step).
        phase : ndarray, shape (n,), or None
            Phase of every sample (rad, unwrapped, e.g. from the adaptive oscillator) instead of
            ``2 pi t / period``; ``period`` (the replay period) defaults to the mean over the
            record.
        position : bool
            Also learn the positions when the trajectory has them (a pose model): a classic
            periodic DMP per axis on the same phase (:mod:`pdmp_cli.core.position`).
        force : bool
            Fit a demonstration that reaches farther than :data:`MAX_REACH_DEG` from its centre
            anyway (with a note) instead of refusing it.

        Returns
        -------
        self
        """
        traj = as_trajectory(traj, q_wxyz)
        self.hp_ = self.resolved_hyperparameters()
        profile, report = self._profile(traj, period, phase, force)
        self.input_ = traj.source or "<arrays>"
        self.input_sha256_ = traj.sha256 or hashlib.sha256(
            traj.t_s.tobytes() + traj.q_wxyz.tobytes()
        ).hexdigest()
        self._fit_profile(profile)
        self.position_ = None
        if position and self._demo.p_xyz is not None:
            from pdmp_cli.core.position import fit_position

            self.position_ = fit_position(
                self._demo_phase, self._demo.p_xyz, self._harmonics, profile.phi, self.hp_
            )
        self.fit_report_ = report
        self._diagnose(report)
        del self._demo, self._demo_phase, self._harmonics
        return self

    def _fit_profile(self, profile: DemoProfile) -> None:
        raise NotImplementedError

    def _solve_weights(self, grid: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Kernel weights for forcing ``target`` (already divided by the amplitude) on the phase
        ``grid``; ``rls`` runs over the demonstration's own samples in time order instead."""
        hp = self.hp_
        if hp["regression"] == "rls":
            phase = np.mod(self._demo_phase, 2.0 * np.pi)
            target = np.column_stack(
                [np.interp(phase, grid, target[:, j], period=2.0 * np.pi) for j in range(3)]
            )
            grid = self._demo_phase
        return fit_weights(
            grid,
            target,
            hp["n_basis"],
            hp["h"],
            method=hp["regression"],
            ridge=hp["ridge"],
            forgetting=hp["forgetting"],
        )

    def _diagnose(self, report: FitReport) -> None:
        """Roll out a few cycles, compare the last with the demo and settle the phase-0 state."""
        demo = self._demo
        per_cycle = max(16, round(self.period_ / report.step_s))
        dt = self.period_ / per_cycle
        roll = self.rollout(n_samples=DIAGNOSTIC_CYCLES * per_cycle + 1, dt=dt)
        phase = np.mod(self._demo_phase, 2.0 * np.pi)
        t_last = (DIAGNOSTIC_CYCLES - 1 + phase / (2.0 * np.pi)) * self.period_
        worst, squares = 0.0, 0.0
        for s in range(0, len(t_last), _CHUNK):  # in chunks: a long demo needs no big temporaries
            q_model = quat.slerp_resample(roll.t_s, roll.q_wxyz, t_last[s : s + _CHUNK])
            err = quat.geodesic_distance(q_model, demo.q_wxyz[s : s + _CHUNK])
            worst, squares = max(worst, float(np.max(err))), squares + float(np.sum(err**2))
        report.max_error_rad = worst
        report.rms_error_rad = float(np.sqrt(squares / len(t_last)))
        # Start later rollouts on the limit cycle itself rather than on the smoothed demo.
        k = (DIAGNOSTIC_CYCLES - 1) * per_cycle
        self.q0_ = roll.q_wxyz[k].copy()
        self.velocity0_ = roll.velocity[k].copy()
        if self.position_ is not None and roll.p_xyz is not None:
            p_model = np.column_stack([np.interp(t_last, roll.t_s, c) for c in roll.p_xyz.T])
            perr = np.linalg.norm(p_model - demo.p_xyz, axis=1)
            report.position_max_error_m = float(np.max(perr))
            report.position_rms_error_m = float(np.sqrt(np.mean(perr**2)))
            self.position_.p0 = roll.p_xyz[k].copy()
            self.position_.velocity0 = roll.p_velocity[k].copy()

    # -- learned state (what a model file stores) -------------------------------------------------
    STATE: ClassVar[dict[str, tuple[tuple[int | str, ...], str]]] = {
        "period": ((), "seconds"),
        "rate_hz": ((), "hertz"),
        "weights": (("n_basis", 3), "vector"),
        "q0": ((4,), "quaternion"),
        "velocity0": ((3,), "vector"),
    }
    """What ``fit`` learns, by name (the attribute has a trailing ``_``): shape (``"n_basis"``
    stands for that hyperparameter) and kind (``quaternion``: unit, w x y z; ``seconds``,
    ``hertz``: positive scalars; ``vector``: finite numbers). Subclasses extend it; the model
    file stores it under ``"state"`` without a key list of its own."""

    def learned_state(self) -> dict[str, np.ndarray | float]:
        """Everything ``fit`` learned (:attr:`STATE`), as arrays and floats."""
        self._check_fitted()
        return {name: getattr(self, name + "_") for name in self.STATE}

    @classmethod
    def from_learned_state(
        cls, hyperparameters: dict[str, Any], state: dict[str, Any]
    ) -> PeriodicQuaternionDmp:
        """Rebuild a fitted estimator from hyperparameters and :meth:`learned_state` output
        (e.g. a model file); shapes are checked against :attr:`STATE`."""
        est = cls(**hyperparameters)
        est.hp_ = est.resolved_hyperparameters()
        for name, (shape, _) in cls.STATE.items():
            value = np.asarray(state[name], dtype=float)
            want = tuple(est.hp_[d] if isinstance(d, str) else d for d in shape)
            if value.shape != want:
                raise InputError(f"state {name}: expected shape {want}, got {value.shape}")
            setattr(est, name + "_", float(value) if not shape else value)
        return est

    # -- generation --------------------------------------------------------------------------
    def substeps_for(self, dt: float, period: float | None = None) -> int:
        """Integration steps per output sample at step ``dt`` (the model's or the method's rule),
        for the model's period or the given one."""
        self._check_fitted()
        period = self.period_ if period is None else period
        if self.hp_["substeps"] is None:
            return self._auto_substeps(dt, period)
        substeps = int(self.hp_["substeps"])
        limit = self._stability_limit()
        stiffness = 2.0 * np.pi / period * np.sqrt(self.hp_["alpha_z"] * self.hp_["beta_z"])
        if limit is not None and stiffness * dt / substeps > limit:
            min_rate = stiffness / (limit * substeps)
            raise InputError(
                f"rate too low for the stiffness: {1 / dt:.6g} Hz with {substeps} substep(s) "
                f"gives Omega sqrt(alpha_z beta_z) h = {stiffness * dt / substeps:.3g} > {limit} "
                f"({self.hp_['integrator']} is unstable there); use --rate {min_rate:.6g} or more"
            )
        return substeps

    def _auto_substeps(self, dt: float, period: float) -> int:
        raise NotImplementedError

    def _stability_limit(self) -> float | None:
        """Largest ``Omega sqrt(alpha_z beta_z) h`` the integrator is stable at (None: any)."""
        return {"euler": 1.0, "rkmk4": 2.5}.get(self.hp_["integrator"])

    def samples_for(
        self,
        *,
        cycles: float | None = None,
        duration: float | None = None,
        rate: float | None = None,
        frequency_scale: float = 1.0,
    ) -> tuple[int, float]:
        """``(n_samples, dt)`` of a rollout ``cycles`` long (default 1) or ``duration`` seconds
        long, at ``rate`` Hz (default: the demonstration's), samples at ``t = k dt`` for
        ``0 <= t < length`` (at least one)."""
        self._check_fitted()
        if cycles is not None and duration is not None:
            raise InputError("length: give cycles or duration, not both")
        rate = self.rate_hz_ if rate is None else rate
        if not (np.isfinite(rate) and rate > 0):
            raise InputError(f"rate: expected a positive number of Hz, got {rate!r}")
        _check_positive(frequency_scale, "frequency scale")
        if duration is None:
            _check_positive(1.0 if cycles is None else cycles, "cycles")
            length = (1.0 if cycles is None else cycles) * (self.period_ / frequency_scale)
        else:
            length = _check_positive(duration, "duration")
        return max(1, round(length * rate)), 1.0 / rate

    def rollout(
        self,
        *,
        n_samples: int | None = None,
        dt: float | None = None,
        cycles: float | None = None,
        duration: float | None = None,
        rate: float | None = None,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        frequency_scale: float = 1.0,
        amplitude: float = 1.0,
        goal: np.ndarray | None = None,
        start_position: np.ndarray | None = None,
        progress: Callable[[int, int], None] | None = None,
        start_sample: int = 0,
        start_p_velocity: np.ndarray | None = None,
    ) -> Rollout:
        """Generate ``n_samples`` samples at ``t = k dt`` from phase 0 (``k`` from
        ``start_sample``).

        Parameters
        ----------
        n_samples : int, or None to take it from ``cycles`` / ``duration``
        dt : float, seconds, or None for ``1 / rate``
        cycles, duration, rate : float or None
            The length in cycles (default 1) or seconds, and the rate in Hz (default: the
            demonstration's), as :meth:`samples_for`; instead of ``n_samples`` and ``dt``.
        start : ndarray, shape (4,), w x y z, or None for the model's phase-0 orientation.
            The output's first row equals it (sign included).
        start_velocity : ndarray, shape (3,), or None for the model's phase-0 velocity
            (internal units, see :class:`Rollout`).
        frequency_scale : float
            ``Omega`` times this: at 2 the cycle runs twice as fast (the reproduction at ``t``
            matches the original at ``2 t``).
        amplitude : float
            ``A_r`` (``r``) times this. RMP-DMP scales the tangent excursion exactly (and its
            default start with it); QP-DMP scales its forcing term.
        goal : ndarray, shape (4,), w x y z, or None
            Move the cycle to another orientation: the whole rollout is rotated (world frame) by
            ``R = goal * conj(g)`` (QP: ``g`` the goal; RMP: the centre ``mu``), which for both
            methods is the same as moving ``g``/``mu`` and rotating the forcing term with it.
        start_position : ndarray, shape (3,), or None
            Start position of a pose model (default: the cycle's phase-0 position).
        progress : callable or None
            Called as ``progress(steps_done, steps_total)`` while integrating.
        start_sample : int
            Continue a rollout: the first sample is at ``t = start_sample dt`` and phase
            ``Omega t`` (with ``start``, ``start_velocity``, ``start_position`` and
            ``start_p_velocity`` its state there); see :meth:`rollout_stream`.
        start_p_velocity : ndarray, shape (3,), or None
            Phase velocity of the position part at the start (default: the phase-0 one).
        """
        n_samples, dt = self._request(
            n_samples, dt, cycles, duration, rate, frequency_scale, amplitude
        )
        if start_sample < 0:
            raise InputError(f"start sample: expected >= 0, got {start_sample}")
        rotation = self._goal_rotation(goal)
        q0 = None if start is None else np.asarray(start, dtype=float)
        if q0 is not None and rotation is not None:
            q0 = quat.multiply(quat.conjugate(rotation), q0)  # into the model's own frame
        v0 = None if start_velocity is None else np.asarray(start_velocity, dtype=float)
        q0, v0 = self._start_state(q0, v0, amplitude)
        reference = self._sign_reference()
        sign = -1.0 if float(q0 @ reference) < 0.0 else 1.0
        period = self.period_ / frequency_scale
        substeps = self.substeps_for(dt, period)
        q, omega, velocity = self._integrate(
            sign * q0,
            v0,
            dt,
            n_samples,
            substeps,
            progress,
            period=period,
            amplitude=amplitude,
            first_step=start_sample * substeps,
        )
        q = sign * q
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(omega))):
            raise InputError(
                "the rollout diverged (non-finite values): the model's parameters are out of "
                "range (a damaged model file?)"
            )
        if rotation is not None:
            q, omega = self._rotated(rotation, q, omega, start)
        t = (start_sample + np.arange(n_samples)) * dt
        p = pz = None
        position = getattr(self, "position_", None)
        if position is not None:
            p, pz = position.rollout(
                self.hp_,
                omega=2.0 * np.pi / period,
                dt=dt,
                n_samples=n_samples,
                substeps=1,
                amplitude=amplitude,
                start_position=start_position,
                start_velocity=start_p_velocity,
                first_step=start_sample,
            )
        return Rollout(t_s=t, q_wxyz=q, omega=omega, velocity=velocity, p_xyz=p, p_velocity=pz)

    def _request(
        self,
        n_samples: int | None,
        dt: float | None,
        cycles: float | None,
        duration: float | None,
        rate: float | None,
        frequency_scale: float,
        amplitude: float,
    ) -> tuple[int, float]:
        """The checked ``(n_samples, dt)`` of a rollout request (one rule for single, streamed
        and batched rollouts)."""
        self._check_fitted()
        _check_positive(frequency_scale, "frequency scale")
        _check_positive(amplitude, "amplitude")
        if n_samples is None or dt is None:
            if dt is not None:
                if rate is not None:
                    raise InputError("step: give dt or rate, not both")
                rate = 1.0 / _check_positive(dt, "step")
            n, step = self.samples_for(
                cycles=cycles, duration=duration, rate=rate, frequency_scale=frequency_scale
            )
            n_samples = n if n_samples is None else n_samples
            dt = step if dt is None else dt
        elif cycles is not None or duration is not None or rate is not None:
            raise InputError("length: give n_samples and dt, or cycles/duration and rate")
        if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
            raise InputError(f"samples: expected an integer of at least 1, got {n_samples!r}")
        if n_samples > MAX_ROLLOUT_SAMPLES:
            raise InputError(
                f"length: {n_samples} samples in one piece, at most {MAX_ROLLOUT_SAMPLES:.0e} "
                "(rollout_stream computes longer rollouts piece by piece)"
            )
        return int(n_samples), _check_positive(dt, "step")

    def rollout_stream(
        self,
        *,
        n_samples: int,
        dt: float,
        chunk_samples: int = 1 << 16,
        start: np.ndarray | None = None,
        start_position: np.ndarray | None = None,
        progress: Callable[[int, int], None] | None = None,
        **kwargs: Any,
    ) -> Iterator[Rollout]:
        """:meth:`rollout` in consecutive pieces of at most ``chunk_samples`` samples, for
        rollouts too long to hold: memory stays O(chunk) for any ``n_samples``.

        Each piece continues from the last state of the one before (orientation, velocity,
        position, and the exact phase), so the pieces joined are the one long rollout to
        rounding (tested to 1e-12). ``kwargs``: ``start_velocity``, ``frequency_scale``,
        ``amplitude``, ``goal`` as for :meth:`rollout`. Arguments are checked before the first
        piece is computed.
        """
        if chunk_samples < 1:
            raise InputError(f"chunk samples: expected at least 1, got {chunk_samples}")
        done = 0
        while True:
            # A continued piece starts on the last sample of the one before.
            extra = 1 if done else 0
            count = min(chunk_samples, n_samples - done) if n_samples >= 1 else n_samples
            offset = done - extra

            def report(
                steps: int, total: int, offset: int = offset, span: int = count + extra
            ) -> None:
                # This piece's integration steps, counted within the whole rollout's.
                if progress is not None:
                    per_sample = total / max(1, span - 1)
                    progress(round(offset * per_sample + steps), round(n_samples * per_sample))

            roll = self.rollout(
                n_samples=count + extra,
                dt=dt,
                start=start,
                start_position=start_position,
                progress=report,
                start_sample=offset,
                **kwargs,
            )
            yield roll if not extra else roll.tail(1)
            done += count
            if done >= n_samples:
                return
            start, start_position = roll.q_wxyz[-1], None if roll.p_xyz is None else roll.p_xyz[-1]
            kwargs["start_velocity"] = roll.velocity[-1]
            if roll.p_velocity is not None:
                kwargs["start_p_velocity"] = roll.p_velocity[-1]

    def rollout_many(
        self,
        starts_q: np.ndarray,
        *,
        n_samples: int,
        dt: float,
        starts_p: np.ndarray | None = None,
        frequency_scale: float = 1.0,
        amplitude: float = 1.0,
        goal: np.ndarray | None = None,
    ) -> list[Rollout]:
        """One rollout per start orientation (and position), integrated together where the
        method allows (RMP-DMP: one vectorised linear recurrence over all rollouts).

        Parameters
        ----------
        starts_q : ndarray, shape (R, 4), w x y z, unit
        starts_p : ndarray, shape (R, 3), or None
        Other parameters as for :meth:`rollout`; each start velocity is the phase-0 velocity.
        """
        n_samples, dt = self._request(n_samples, dt, None, None, None, frequency_scale, amplitude)
        starts_q = np.asarray(starts_q, dtype=float).reshape(-1, 4)
        if starts_p is not None:
            starts_p = np.asarray(starts_p, dtype=float).reshape(-1, 3)
        batched = self._rollout_batch(starts_q, n_samples, dt, frequency_scale, amplitude, goal)
        out = []
        for r in range(len(starts_q)):
            if batched is not None:
                roll = batched[r]
                if getattr(self, "position_", None) is not None:
                    period = self.period_ / frequency_scale
                    p, pz = self.position_.rollout(
                        self.hp_,
                        omega=2.0 * np.pi / period,
                        dt=dt,
                        n_samples=n_samples,
                        substeps=1,
                        amplitude=amplitude,
                        start_position=None if starts_p is None else starts_p[r],
                    )
                    roll = Rollout(roll.t_s, roll.q_wxyz, roll.omega, roll.velocity, p, pz)
            else:
                roll = self.rollout(
                    n_samples=n_samples,
                    dt=dt,
                    start=starts_q[r],
                    start_position=None if starts_p is None else starts_p[r],
                    frequency_scale=frequency_scale,
                    amplitude=amplitude,
                    goal=goal,
                )
            out.append(roll)
        return out

    def _rollout_batch(
        self,
        starts_q: np.ndarray,
        n_samples: int,
        dt: float,
        frequency_scale: float,
        amplitude: float,
        goal: np.ndarray | None,
    ) -> list[Rollout] | None:
        """Orientation rollouts of all starts at once, or None to roll them out one by one."""
        return None

    def _goal_rotation(self, goal: np.ndarray | None) -> np.ndarray | None:
        """The world-frame rotation ``goal * conj(g)`` that ``--goal`` applies (or None)."""
        if goal is None:
            return None
        return quat.multiply(np.asarray(goal, dtype=float), quat.conjugate(self._frame_reference()))

    @staticmethod
    def _rotated(
        rotation: np.ndarray, q: np.ndarray, omega: np.ndarray, start: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """A rollout (``q`` (n, 4) or (n, R, 4)) moved by ``rotation``; the first row keeps the
        sign of ``start`` ((4,) or (R, 4)) where given."""
        q = quat.multiply(rotation, q)
        if start is not None:
            flip = np.sum(q[0] * start, axis=-1) < 0  # first row equals the start
            q = np.where(flip[..., None], -q, q)
        return q, quat.rotate_vectors(np.broadcast_to(rotation, (*omega.shape[:-1], 4)), omega)

    def _start_state(
        self, q0: np.ndarray | None, v0: np.ndarray | None, amplitude: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Start orientation and velocity, the model's phase-0 state where not given."""
        return (self.q0_ if q0 is None else q0), (self.velocity0_ if v0 is None else v0)

    def _sign_reference(self) -> np.ndarray:
        raise NotImplementedError

    def _frame_reference(self) -> np.ndarray:
        """The orientation ``--goal`` moves: QP-DMP's goal ``g``, RMP-DMP's centre ``mu``."""
        raise NotImplementedError

    def _integrate(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        dt: float,
        n: int,
        substeps: int,
        progress: Callable[[int, int], None] | None,
        *,
        period: float,
        amplitude: float,
        first_step: int = 0,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError


MAX_ROLLOUT_SAMPLES = 50_000_000
"""Most samples :meth:`PeriodicQuaternionDmp.rollout` computes in one piece (~4 GB of arrays);
:meth:`~PeriodicQuaternionDmp.rollout_stream` has no limit."""


def _check_positive(value: float, name: str) -> float:
    number = isinstance(value, (int, float, np.floating, np.integer))
    if isinstance(value, bool) or not (number and np.isfinite(value) and value > 0):
        raise InputError(f"{name}: expected a finite positive number, got {value!r}")
    return float(value)


MAX_GAP_STEPS = 50.0
"""Largest time gap, in median sample steps, inside a demonstration that pdmp fits."""

MAX_REACH_DEG = 175.0
"""Farthest rotation (deg) from the tangent centre pdmp fits without ``force``: at 180 deg the
sign-continuous demonstration reaches the antipode of the centre, where Log is singular."""

CLOSED_FRACTION = 0.2
"""A demonstration closes when its last sample is within this fraction of its angular range of the
first one."""


def resolve_period(demo: Trajectory) -> tuple[float, str, float | None, str]:
    """Period of a demonstration given without one: ``(period, source, confidence, note)``.

    Several cycles with a clear period (autocorrelation >= 0.8, >= 1.8 cycles) are fitted with the
    estimate; otherwise a demonstration that closes on itself is one cycle (period = span + one
    step); otherwise there is no period to learn and :class:`InputError` says so.
    """
    from pdmp_cli.core.phase import estimate_period

    step = demo.median_step_s
    try:
        est = estimate_period(demo.t_s, demo.q_wxyz)
    except InputError as exc:
        est, why = None, str(exc).removeprefix("no clear period: ")
    else:
        why = (
            f"best period candidate {est.period_s:.4g} s has autocorrelation "
            f"{est.confidence:.2f} over {est.cycles:.1f} cycles"
        )
    if est is not None and est.confidence >= 0.8 and est.cycles >= 1.8:
        return (
            est.period_s,
            "estimated",
            est.confidence,
            (
                f"estimated period {est.period_s:.6g} s (confidence {est.confidence:.3f}, "
                f"{est.cycles:.1f} cycles); pass --period to override"
            ),
        )
    gap = float(quat.geodesic_distance(demo.q_wxyz[0], demo.q_wxyz[-1]))
    mean = quat.karcher_mean(demo.q_wxyz)
    extent = float(np.max(quat.geodesic_distance(demo.q_wxyz, mean)))
    if extent == 0.0:
        raise InputError("no motion: the orientation is constant, so there is no cycle to learn")
    if gap <= CLOSED_FRACTION * 2.0 * extent:
        return (
            demo.duration_s + step,
            "one-cycle",
            None,
            (
                f"fitted as one closed cycle (period = span + one step = "
                f"{demo.duration_s + step:.6g} s; it closes to {gap:.3g} rad)"
            ),
        )
    raise InputError(
        f"no clear period: the demonstration neither repeats ({why.rstrip('.')}) nor closes (its "
        f"last sample is {gap:.3g} rad from the first, over a {2 * extent:.3g} rad range); give "
        "--period, or crop one cycle or the rhythmic part with --start/--end"
    )
