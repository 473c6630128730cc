"""Rollouts of an orientation model: one, streamed in pieces, or many starts at once, with the
changes a replay may ask for (speed, amplitude, a moved goal, a start orientation and position),
every request checked against the declared bounds first."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from pdmp_cli.core import validate
from pdmp_cli.core.dmp.rollout import (
    AMPLITUDE,
    FREQUENCY_SCALE,
    MAX_ROLLOUT_SAMPLES,
    Rollout,
    RolloutSpec,
    check_positive,
)
from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.rotations import quaternion as quat


class OrientationRollouts:
    """The rollout methods of :class:`~pdmp_cli.core.dmp.quaternion_dmp.PeriodicQuaternionDmp`,
    mixed into it: they drive the method's ``_integrate`` (and ``_rollout_batch``) hooks."""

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
        with_stiffness: bool = True,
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
        with_stiffness : bool
            Also reproduce the stiffness profile the model carries (``Rollout.stiffness``, from
            its limit cycle at phase 0, at ``frequency_scale``; not scaled by ``amplitude`` nor
            rotated by ``goal``); only for a rollout from sample 0 (``rollout_stream`` carries
            it across pieces).
        """
        start_sample = validate.sample_index(start_sample)
        start = None if start is None else validate.unit_quaternion(start, "start")
        if start_velocity is not None:
            start_velocity = validate.vector(start_velocity, 3, "start_velocity")
        goal = None if goal is None else validate.unit_quaternion(goal, "goal")
        if start_position is not None:
            start_position = validate.vector(start_position, 3, "start_position")
        if start_p_velocity is not None:
            start_p_velocity = validate.vector(start_p_velocity, 3, "start_p_velocity")
        spec = self._request(
            n_samples, dt, cycles, duration, rate, frequency_scale, amplitude, start_sample
        )
        rotation = self._goal_rotation(goal)
        q0 = None if start is None else np.asarray(start, dtype=float)
        if q0 is not None and rotation is not None:
            q0 = quat.multiply(quat.conjugate(rotation), q0)  # into the model's own frame
        v0 = None if start_velocity is None else np.asarray(start_velocity, dtype=float)
        q0, v0 = self._start_state(q0, v0, amplitude)
        reference = self._sign_reference()
        sign = -1.0 if float(q0 @ reference) < 0.0 else 1.0
        q, omega, velocity = self._integrate(sign * q0, v0, spec, progress)
        q = sign * q
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(omega))):
            raise InputError(
                "the rollout diverged (non-finite values): the model's parameters are out of range"
            )
        if rotation is not None:
            q, omega = self._rotated(rotation, q, omega, start)
        p, pz = self._position(spec, start_position, start_p_velocity)
        carried = None
        if with_stiffness and start_sample == 0 and getattr(self, "stiffness_", None) is not None:
            (carried,) = self.stiffness_.rollout_stream(
                n_samples=spec.n_samples,
                dt=spec.dt,
                frequency_scale=frequency_scale,
                chunk_samples=spec.n_samples,
            )
        return Rollout(
            t_s=spec.t_s,
            q_wxyz=q,
            omega=omega,
            velocity=velocity,
            p_xyz=p,
            p_velocity=pz,
            stiffness=carried,
        )

    def _position(
        self,
        spec: RolloutSpec,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Positions and their phase velocities of a pose model (None, None otherwise)."""
        position = getattr(self, "position_", None)
        if position is None:
            return None, None
        return position.rollout(
            self.hp_,
            big_omega=spec.big_omega,
            dt=spec.dt,
            n_samples=spec.n_samples,
            substeps=1,
            amplitude=spec.amplitude,
            start_position=start,
            start_velocity=start_velocity,
            first_step=spec.first_sample,
        )

    def _request(
        self,
        n_samples: int | None,
        dt: float | None,
        cycles: float | None,
        duration: float | None,
        rate: float | None,
        frequency_scale: float,
        amplitude: float,
        first_sample: int = 0,
    ) -> RolloutSpec:
        """The checked :class:`~pdmp_cli.core.dmp.rollout.RolloutSpec` of a rollout request (one
        rule for single, streamed and batched rollouts)."""
        self._check_fitted()
        FREQUENCY_SCALE.check(frequency_scale)
        AMPLITUDE.check(amplitude)
        if n_samples is None or dt is None:
            if dt is not None:
                if rate is not None:
                    raise InputError("step: give dt or rate, not both")
                rate = 1.0 / check_positive(dt, "step")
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
        dt = check_positive(dt, "step")
        period = self.period_ / frequency_scale
        return RolloutSpec(
            n_samples=int(n_samples),
            dt=dt,
            period_s=period,
            amplitude=float(amplitude),
            substeps=self.substeps_for(dt, period),
            first_sample=first_sample,
        )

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
        carried = None
        if getattr(self, "stiffness_", None) is not None and n_samples >= 1:
            carried = self.stiffness_.rollout_stream(
                n_samples=n_samples,
                dt=dt,
                frequency_scale=kwargs.get("frequency_scale", 1.0),
                chunk_samples=chunk_samples,
            )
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
                with_stiffness=False,
                **kwargs,
            )
            piece = roll if not extra else roll.tail(1)
            if carried is not None:
                piece = replace(piece, stiffness=next(carried))
            yield piece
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
        The length is ``n_samples`` samples ``dt`` s apart (:meth:`samples_for` turns cycles or
        a duration and a rate into these); ``frequency_scale``, ``amplitude`` and ``goal`` as
        for :meth:`rollout`; each start velocity is the phase-0 velocity.
        """
        spec = self._request(n_samples, dt, None, None, None, frequency_scale, amplitude)
        starts_q = validate.quaternion_rows(starts_q, "starts")
        goal = None if goal is None else validate.unit_quaternion(goal, "goal")
        if starts_p is not None:
            starts_p = np.asarray(starts_p, dtype=float)
            if starts_p.shape != (len(starts_q), 3) or not np.all(np.isfinite(starts_p)):
                raise InputError(
                    f"{option('starts')}: expected one finite start position x,y,z a start "
                    f"orientation ({len(starts_q)} x 3), got shape {starts_p.shape}"
                )
        batched = self._rollout_batch(starts_q, spec, goal)
        out = []
        for r in range(len(starts_q)):
            if batched is not None:
                p, pz = self._position(spec, None if starts_p is None else starts_p[r])
                roll = replace(batched[r], p_xyz=p, p_velocity=pz)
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
        self, starts_q: np.ndarray, spec: RolloutSpec, goal: np.ndarray | None
    ) -> list[Rollout] | None:
        """Orientation rollouts of all starts ``(R, 4)`` at once, or None to roll them out one by
        one."""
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
