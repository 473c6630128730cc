"""What RMP-DMP and QP-DMP share: the estimator (hyperparameters, fit, learned state) and the
rollout orchestration (single, streamed, batched; speed, amplitude, goal and start changes).

A fit is three explicit steps: :func:`~pdmp_cli.core.dmp.demo.build_profile` (the demonstration
phased and smoothed, shared by every method), the method's ``_fit_profile`` (forcing target and
weights), and ``_settle`` (a few cycles rolled out: the phase-0 state on the limit cycle, and the
errors of :func:`~pdmp_cli.core.dmp.diagnostics.cycle_errors`). Each method implements
``_fit_profile``, ``_integrate`` (one rollout of a :class:`~pdmp_cli.core.dmp.rollout.RolloutSpec`)
and, where it can, ``_rollout_batch``.
"""

from __future__ import annotations

import hashlib
import math
from abc import abstractmethod
from collections.abc import Callable
from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from pdmp_cli.core.dmp.demo import MAX_REACH_DEG, DemoProfile, FitReport, build_profile
from pdmp_cli.core.dmp.diagnostics import cycle_errors, cycle_spread
from pdmp_cli.core.dmp.estimator import Estimator
from pdmp_cli.core.dmp.orientation_rollout import OrientationRollouts
from pdmp_cli.core.dmp.rollout import (
    Rollout,
    RolloutSpec,
)
from pdmp_cli.core.dmp.settle import settle
from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.options import FitOptions
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import Trajectory, as_trajectory, is_uniform

RLS_RATE_LIMIT = 2000.0
"""Samples per cycle beyond which a fit with forgetting says that its memory is short."""

__all__ = ["MAX_REACH_DEG", "DemoProfile", "FitReport", "PeriodicQuaternionDmp", "Rollout"]


class PeriodicQuaternionDmp(OrientationRollouts, Estimator):
    """Base of :class:`~pdmp_cli.core.methods.rmp.RmpDmp` and
    :class:`~pdmp_cli.core.methods.qp.QpDmp`.

    Keyword hyperparameters are those of the method's schema in
    :data:`pdmp_cli.core.methods.METHODS` (listed in each subclass's docstring); they are stored
    unchanged and checked by :meth:`resolved_hyperparameters` (scikit-learn's convention).
    """

    harmonics: int | None
    """The Fourier order of the smoothing (a hyperparameter; None: cross-validation's)."""

    def _centre(self, q: np.ndarray) -> np.ndarray:
        """Tangent-space centre used to smooth the demonstration: the mean of its path."""
        return quat.path_mean(q)

    def fit(
        self,
        traj: Trajectory | tuple | np.ndarray,
        q_wxyz: np.ndarray | None = None,
        *,
        sample_phase: np.ndarray | None = None,
        stiffness: Any = None,
        options: FitOptions | None = None,
        **fit_options: Any,
    ) -> PeriodicQuaternionDmp:
        """Learn the cycle of a demonstration.

        Parameters
        ----------
        traj : Trajectory, or arrays
            The demonstration: a :class:`Trajectory`, ``(t_s, q_wxyz)`` or
            ``(t_s, q_wxyz, p_xyz)``, or ``t_s`` with ``q_wxyz`` as the second argument
            (seconds; w x y z; validated and made sign-continuous as files are).
        q_wxyz : ndarray, shape (n, 4), or None
        sample_phase : ndarray, shape (n,), or None
            Phase of every sample (rad, unwrapped, e.g. from the adaptive oscillator) instead of
            ``2 pi t / period``; ``period`` (the replay period) defaults to the mean over the
            record.
        stiffness : SpdDemo or None
            A stiffness (or damping) profile recorded with the motion
            (:class:`pdmp_cli.core.methods.spd.SpdDemo`, times in recording time: seconds from the
            recording's first sample, as ``traj.start_s + traj.t_s``): learned as an SPD-DMP
            on the motion's phase and period (``stiffness_``), so one model drives a
            variable-impedance controller. Its samples outside the fitted part are dropped.
        options : FitOptions or None
            How to fit (:class:`~pdmp_cli.core.options.FitOptions`); ``**fit_options`` (its
            fields by name: ``period=2.0``, ``segment="all"``, ``force=True``,
            ``position=False``, ``phase="oscillator"``) override it.

            - ``period``: seconds, every sample at phase ``2 pi t / period``; ``None``
              estimates it for a multi-cycle demonstration, or takes a closed demonstration as
              one cycle (period = span + one sample step).
            - ``phase="oscillator"``: every sample at the adaptive oscillator's phase
              (:func:`~pdmp_cli.core.rhythm.phase.sample_phase`).
            - ``position``: also learn the positions when the trajectory has them (a pose
              model): a classic periodic DMP per axis on the same phase
              (:mod:`pdmp_cli.core.dmp.position`).
            - ``force``: fit a demonstration that reaches farther than :data:`MAX_REACH_DEG`
              from its centre anyway (with a note) instead of refusing it.
            - ``segment="auto"``: fit only the steady rhythmic part of a multi-cycle recording
              that has a clear non-rhythmic head or tail (with a note naming the window);
              ``"all"`` fits every sample.

        Returns
        -------
        self
        """
        options, unknown = FitOptions.split(fit_options, options)
        if unknown:
            name = next(iter(unknown))
            raise InputError(
                f"{option(name)}: not a fit option (fit options: "
                f"{', '.join(FitOptions().__dataclass_fields__)}; hyperparameters are given "
                "to the estimator)"
            )
        traj = as_trajectory(traj, q_wxyz)
        self._forget()
        hp = self.hp_ = self.resolved_hyperparameters()
        tracked = None
        if options.phase == "oscillator" and sample_phase is None:
            from pdmp_cli.core.rhythm.phase import sample_phase as oscillator

            sample_phase, settled = oscillator(traj, options.period)
            tracked = Message(
                f"{option('phase', 'oscillator')}: every sample at the adaptive oscillator's "
                + ("phase, started at the given period" if options.period else "phase, started "
                   "at the period estimate")
                + f", which settled on {settled:.6g} s; the segment rule is not applied (crop "
                f"with {option('start')}/{option('end')}); on a steady rhythm "
                f"{option('phase', 'time')} fits closer"
            )  # fmt: skip
            options = replace(options, period=settled)
        profile, report = build_profile(
            traj,
            n_basis=hp["n_basis"],
            harmonics=hp["harmonics"],
            centre=self._centre,
            sample_phase=sample_phase,
            options=options,
        )
        if tracked is not None:
            report.notes.insert(0, tracked)
        self.period_ = profile.period_s
        self.rate_hz_ = 1.0 / profile.step_s
        self.input_ = traj.source or "<arrays>"
        self.inputs_: list[tuple[str, str, int]] | None = None  # several demonstrations: each
        self.input_sha256_ = (
            traj.sha256 or hashlib.sha256(traj.t_s.tobytes() + traj.q_wxyz.tobytes()).hexdigest()
        )
        self._fit_profile(profile)
        per_cycle = profile.period_s / profile.step_s
        if hp["regression"] == "rls" and hp["forgetting"] < 1.0 and per_cycle > RLS_RATE_LIMIT:
            memory = 1.0 / (1.0 - hp["forgetting"])
            report.notes.append(
                Message(
                    f"{option('forgetting', hp['forgetting'])} remembers ~{memory:.0f} samples, "
                    f"{memory / per_cycle:.2g} of a cycle of {per_cycle:.0f} samples: the "
                    "recursive weights drift from the batch ones (about 1e-2 from 2000 samples "
                    f"a cycle); {option('forgetting', round(1.0 - 1.0 / per_cycle, 6))} "
                    "remembers about one cycle"
                )
            )
        self.position_ = None
        if options.position and profile.demo.p_xyz is not None:
            from pdmp_cli.core.dmp.position import fit_position

            self.position_ = fit_position(
                profile.sample_phase, profile.demo.p_xyz, profile.harmonics, profile.phi, hp
            )
        self._settle(profile, report)
        self.stiffness_ = None
        if stiffness is not None:
            self.stiffness_ = self._fit_stiffness(stiffness, profile, report)
        self.fit_report_ = report
        return self

    def _fit_stiffness(self, stiffness: Any, profile: DemoProfile, report: FitReport) -> Any:
        """An SPD-DMP of ``stiffness`` on the orientation's phase: each sample at the phase the
        motion had at its time, the orientation's period; its fit errors in ``report``."""
        from pdmp_cli.core.methods.spd import SpdDemo, SpdDmp

        demo = profile.demo
        motion_t = demo.start_s + demo.t_s
        t = np.asarray(stiffness.t_s, dtype=float)
        inside = (t >= motion_t[0] - 1e-9) & (t <= motion_t[-1] + 1e-9)
        if inside.sum() < 16:
            raise InputError(
                f"stiffness: {int(inside.sum())} of its {len(t)} samples fall within the fitted "
                f"motion ({motion_t[0]:.6g} to {motion_t[-1]:.6g} s); expected at least 16"
            )
        if not inside.all():
            report.notes.append(
                Message(
                    f"stiffness: fitted the {int(inside.sum())} of {len(t)} samples within the "
                    "motion's fitted part"
                )
            )
        phase = np.interp(t[inside], motion_t, profile.sample_phase)
        hp = self.hp_
        settings = {
            key: hp[key]
            for key in ("n_basis", "h", "alpha_z", "beta_z", "harmonics", "regression", "ridge")
        }
        settings["forgetting"] = hp["forgetting"]
        settings["integrator"] = "euler" if hp.get("integrator") == "euler" else "exact"
        part = SpdDemo(
            t[inside], np.asarray(stiffness.k, dtype=float)[inside], stiffness.source,
            stiffness.sha256,
        )  # fmt: skip
        model = SpdDmp(**settings).fit(
            part, period=self.period_, sample_phase=phase, zero_phase=False
        )
        report.stiffness_max_error = model.fit_report_.max_error_rad
        report.stiffness_rms_error = model.fit_report_.rms_error_rad
        report.stiffness_spread = model.spread_
        return model

    @abstractmethod
    def _fit_profile(self, profile: DemoProfile) -> None:
        """Set the method's learned state (weights, centre or goal, phase-0 state) from the
        smoothed cycle."""

    def _solve_weights(
        self,
        profile: DemoProfile,
        target: np.ndarray,
        sample_target: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    ) -> np.ndarray:
        """Kernel weights for forcing ``target`` (on ``profile.phi``, already divided by the
        amplitude). ``rls`` learns from the demonstration's own samples in time order instead:
        ``sample_target(zeta, dzeta, ddzeta)`` gives their targets from
        :meth:`DemoProfile.at_samples`, so that forgetting forgets (a smoothed cycle would
        show it the same targets every cycle)."""
        hp = self.hp_
        grid = profile.phi
        if hp["regression"] == "rls":
            target = sample_target(*profile.at_samples())
            grid = profile.sample_phase
        return self._forcing_weights(grid, target)

    def _settle(self, profile: DemoProfile, report: FitReport) -> None:
        """Roll out a few cycles, start later rollouts on the limit cycle itself (not on the
        smoothed demonstration), and record how far its last cycle is from the demonstration."""
        per_cycle = max(16, round(self.period_ / profile.step_s))
        if not is_uniform(profile.demo.t_s):
            # Samples between the rollout's steps are compared with its slerp: finer steps,
            # so that the slerp's error (falling as the step squared) is not taken for the fit's.
            per_cycle *= 8
        dt = self.period_ / per_cycle
        roll, k = settle(
            lambda n: self.rollout(n_samples=n, dt=dt),
            per_cycle,
            lambda r: (r.q_wxyz, r.velocity, r.p_xyz, r.p_velocity),
        )
        cycles = k // per_cycle + 1
        self.q0_ = roll.q_wxyz[k].copy()
        self.velocity0_ = roll.velocity[k].copy()
        t_last = cycles - 1 + np.mod(profile.sample_phase, 2.0 * np.pi) / (2.0 * np.pi)
        errors = cycle_errors(roll, t_last * self.period_, profile.demo)
        report.max_error_rad, report.rms_error_rad = errors[0], errors[1]
        spread = cycle_spread(profile)
        t_mean = (cycles - 1 + spread.phase / (2.0 * np.pi)) * self.period_
        model_q = quat.slerp_resample(roll.t_s, roll.q_wxyz, t_mean)
        report.cycles = spread.cycles
        report.cycle_spread_rms_rad = spread.spread_rms_rad
        report.mean_cycle_error_max_rad = float(
            np.max(quat.geodesic_distance(model_q, spread.mean_q_wxyz))
        )
        if self.position_ is not None and roll.p_xyz is not None:
            report.position_max_error_m, report.position_rms_error_m = errors[2], errors[3]
            self.position_.p0 = roll.p_xyz[k].copy()
            self.position_.velocity0 = roll.p_velocity[k].copy()

    STATE: ClassVar[dict[str, tuple[tuple[int | str, ...], str]]] = {
        "period": ((), "seconds"),
        "rate_hz": ((), "hertz"),
        "weights": (("n_basis", 3), "vector"),
        "q0": ((4,), "quaternion"),
        "velocity0": ((3,), "vector"),
    }
    """See :attr:`Estimator.STATE`; subclasses extend it."""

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
            needed = math.ceil(stiffness * dt / limit)
            raise InputError(
                f"rate too low for the stiffness: {1 / dt:.6g} Hz with {substeps} substep(s) "
                f"gives Omega sqrt(alpha_z beta_z) h = {stiffness * dt / substeps:.3g} > {limit} "
                f"({self.hp_['integrator']} is unstable there); use "
                f"{option('rate', float(f'{min_rate:.6g}'))} or more to generate, or fit with "
                f"{option('substeps', needed)} or more (or without it: the rule picks enough)"
            )
        return substeps

    @abstractmethod
    def _auto_substeps(self, dt: float, period: float) -> int:
        """Integration steps per output sample of the method's own rule at step ``dt`` (s)."""

    def _stability_limit(self) -> float | None:
        """Largest ``Omega sqrt(alpha_z beta_z) h`` the integrator is stable at (None: any)."""
        return {"euler": 1.0, "rkmk4": 2.5}.get(self.hp_["integrator"])

    @abstractmethod
    def _sign_reference(self) -> np.ndarray:
        """The unit quaternion (4,) a rollout's first row is sign-aligned to."""

    @abstractmethod
    def _frame_reference(self) -> np.ndarray:
        """The orientation ``--goal`` moves: QP-DMP's goal ``g``, RMP-DMP's centre ``mu``."""

    @abstractmethod
    def _integrate(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        spec: RolloutSpec,
        progress: Callable[[int, int], None] | None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One rollout from ``q0`` (4,) and velocity ``v0`` (3,) in the model's own frame and
        sign: ``q`` (n, 4), world-frame ``omega`` (n, 3) in rad/s and the velocity state (n, 3)."""
