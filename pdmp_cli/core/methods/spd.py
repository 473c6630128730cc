"""SPD-DMP: periodic DMPs on symmetric positive-definite matrices (stiffness and damping
profiles), in the whitened tangent space at the demonstration's Karcher mean
(:mod:`pdmp_cli.core.spd.geometry`).

One periodic DMP per tangent coordinate ``xi`` on a common phase (the RMP-DMP construction,
:mod:`pdmp_cli.core.dmp.periodic_dmp`); every output ``S expm(mat(xi)) S`` is symmetric
positive definite by construction. The geometry's functions are re-exported here, where the
method's users look for them.

Matrices are ``(..., n, n)`` arrays, ``2 <= n <= 6``; time in seconds.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from pdmp_cli.core import stats
from pdmp_cli.core.dmp import periodic_dmp
from pdmp_cli.core.dmp.demo import FitReport, smoothed_cycle
from pdmp_cli.core.dmp.estimator import Estimator
from pdmp_cli.core.dmp.linear import LinearDmp
from pdmp_cli.core.dmp.rollout import AMPLITUDE, MAX_ROLLOUT_SAMPLES
from pdmp_cli.core.dmp.settle import settle
from pdmp_cli.core.errors import InputError, Message, option
from pdmp_cli.core.options import FitOptions
from pdmp_cli.core.rhythm import fourier
from pdmp_cli.core.spd import rhythm
from pdmp_cli.core.spd.geometry import (
    MAX_CONDITION,
    MAX_SIZE,
    SYMMETRY_TOL,
    _symmetric,
    check_spd,
    distance,
    distance_of_coordinates,
    exp_at,
    expm,
    from_mandel,
    from_upper,
    inv_sqrtm,
    karcher_mean,
    log_at,
    logm,
    mandel_size,
    matrices_at,
    matrix_size,
    sqrtm,
    to_mandel,
)
from pdmp_cli.core.spd.rhythm import combine_profiles, digest, profile_period, sample_phase

__all__ = [
    "MAX_CONDITION",
    "MAX_SIZE",
    "SYMMETRY_TOL",
    "SpdDemo",
    "SpdDmp",
    "SpdRollout",
    "check_spd",
    "distance",
    "distance_of_coordinates",
    "exp_at",
    "expm",
    "from_mandel",
    "from_upper",
    "inv_sqrtm",
    "karcher_mean",
    "log_at",
    "logm",
    "mandel_size",
    "matrix_size",
    "sample_phase",
    "sqrtm",
    "to_mandel",
]


@dataclass(frozen=True)
class SpdRollout:
    """A reproduced SPD profile: times (n,) s, matrices (n, size, size), their eigenvalues in
    ascending order (n, size) and the DMP state ``xi`` (n, d) and ``z = dxi/dphi`` (n, d)."""

    t_s: np.ndarray
    k: np.ndarray
    eigenvalues: np.ndarray
    xi: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True)
class SpdDemo:
    """A demonstrated SPD profile: times (n,) s, increasing, and matrices (n, size, size)."""

    t_s: np.ndarray
    k: np.ndarray
    source: str = "<array>"
    sha256: str = ""


class SpdDmp(Estimator):
    """Periodic DMP of an SPD matrix profile (variable stiffness or damping).

    Attributes (after ``fit``)
    --------------------------
    weights_ : ndarray, shape (N, d), d = n (n + 1) / 2
    mean_ : ndarray, shape (n, n), the Karcher mean Sigma (``root_``: its square root)
    goal_ : ndarray, shape (d,), the cycle mean of the coordinates
    period_ : float, seconds
    rate_hz_ : float, the demonstration's sample rate
    y0_, velocity0_ : phase-0 state on the limit cycle (d,), ``z = dxi/dphi``
    """

    method = "spd"
    FIT_OPTIONS = frozenset({"period", "phase"})  # no positions, reach limit or segment rule

    STATE: ClassVar[dict[str, tuple[tuple[int | str, ...], str]]] = {
        "period": ((), "seconds"),
        "rate_hz": ((), "hertz"),
        "weights": (("n_basis", "coordinates"), "vector"),
        "mean": (("size", "size"), "spd"),
        "goal": (("coordinates",), "vector"),
        "y0": (("coordinates",), "vector"),
        "velocity0": (("coordinates",), "vector"),
    }

    @classmethod
    def dimensions(cls, hp: dict[str, Any]) -> dict[str, int]:
        dims = super().dimensions(hp)
        if hp.get("size") is not None:
            dims["coordinates"] = mandel_size(int(hp["size"]))
        return dims

    position_ = None
    inputs_ = None

    @property
    def root_(self) -> np.ndarray:
        """The square root ``S`` of the mean (computed once from ``mean_``)."""
        root = getattr(self, "_root", None)
        if root is None:
            root = self._root = sqrtm(self.mean_)
        return root

    # -- fitting -----------------------------------------------------------------------------
    def fit(
        self,
        demo: SpdDemo | Sequence[SpdDemo],
        *,
        sample_phase: np.ndarray | None = None,
        zero_phase: bool = True,
        options: FitOptions | None = None,
        **fit_options: Any,
    ) -> SpdDmp:
        """Learn the cycle of an SPD profile (every sample SPD; see :func:`check_spd`), or of
        several demonstrations of one task (a sequence of :class:`SpdDemo`).

        ``options`` (a :class:`~pdmp_cli.core.options.FitOptions`, overridden by
        ``**fit_options`` by name): ``period`` in seconds; None estimates it from a recording
        of several cycles, or takes a closed profile as one cycle (period = span + one sample
        step), with a note. ``phase="oscillator"`` phases one demonstration's samples by the
        adaptive oscillator (:func:`sample_phase`). The other fit options (positions, reach,
        the segment rule) do not apply to a matrix profile and are refused. Several
        demonstrations each need several cycles (or ``period``); their periods may differ by
        :data:`~pdmp_cli.core.dmp.combine.MAX_PERIOD_SPREAD` at most, and their phases are aligned
        to the first one's by the cross-correlation of their mean cycles (as for orientations,
        :mod:`pdmp_cli.core.dmp.combine`).

        ``sample_phase``: the phase of every sample of one demonstration (rad, unwrapped)
        instead of ``2 pi t / period``; the period replayed is then ``period``, else the
        record's span over its turns. The model's phase 0 is the first sample's
        (``zero_phase``) or the phase 0 of ``sample_phase`` itself (a profile carried on
        another model's phase).
        """
        options, unknown = FitOptions.split(fit_options, options)
        if unknown:
            raise InputError(f"{option(next(iter(unknown)))}: not a fit option")
        options.refuse_except(self.FIT_OPTIONS or frozenset(), f"method {self.method}")
        period = options.period
        demos = [demo] if isinstance(demo, SpdDemo) else list(demo)
        if not demos:
            raise InputError("expected at least one demonstration")
        phase = sample_phase
        if options.phase == "oscillator" and phase is None:
            if len(demos) > 1:
                raise InputError(
                    f"{option('phase', 'oscillator')} follows one demonstration's drift; several "
                    "are phased by their own periods"
                )
            phase, period = rhythm.sample_phase(demos[0], period)
        if phase is not None and len(demos) > 1:
            raise InputError(
                "phase: follows one demonstration's drift; several demonstrations are phased by "
                "their own periods"
            )
        sizes = {np.shape(d.k)[-1] for d in demos}
        if len(sizes) > 1:
            raise InputError(
                "the demonstrations hold matrices of different sizes: "
                + ", ".join(f"{d.source} {np.shape(d.k)[-1]} x {np.shape(d.k)[-1]}" for d in demos)
            )
        n = sizes.pop()
        given = self.get_params().get("size")
        if given is not None and int(given) != n:
            raise InputError(f"the demonstration holds {n} x {n} matrices, not {given} x {given}")
        self.size = n
        hp = self.hp_ = self.resolved_hyperparameters()
        times, steps = [], []
        for d in demos:
            t = np.asarray(d.t_s, dtype=float)
            where = f"{d.source}: " if len(demos) > 1 else ""
            if len(t) < 16:
                raise InputError(f"{where}too few samples: {len(t)} (expected at least 16)")
            if not np.all(np.diff(t) > 0):
                raise InputError(f"{where}time: expected strictly increasing timestamps")
            times.append(t)
            steps.append(stats.median(np.diff(t)))
        k = np.concatenate([np.asarray(d.k, dtype=float) for d in demos])
        sigma = karcher_mean(k)
        root = sqrtm(sigma)
        xi = log_at(root, k)
        # The samples' RMS affine-invariant distance from their mean (what an error is judged
        # against): the norm of the Mandel coordinates at the mean.
        self.spread_ = float(np.sqrt(np.mean(np.sum(xi * xi, axis=1))))
        notes: list[Message] = []
        confidence = None
        if phase is not None:
            step = steps[0]
            phi = np.asarray(phase, dtype=float)
            turns = (phi[-1] - phi[0]) / (2.0 * np.pi) if len(phi) == len(k) else 0.0
            if not (np.all(np.isfinite(phi)) and turns > 0 and np.all(np.diff(phi) >= 0)):
                raise InputError(
                    f"phase: expected {len(k)} finite phases that advance over the record"
                )
            if period is None:
                period = float(times[0][-1] - times[0][0]) / turns
            if zero_phase:
                phi = phi - phi[0]
            source = "oscillator"
            cycles = max(1, round(turns))
        elif len(demos) == 1:
            step = steps[0]
            if period is None:
                period, source, confidence, notes = profile_period(times[0], xi, step)
            else:
                source = "given"
            phi = 2.0 * np.pi * (times[0] - times[0][0]) / period
            cycles = max(1, round((times[0][-1] - times[0][0] + step) / period))
        else:
            xis = np.split(xi, np.cumsum([len(t) for t in times])[:-1])
            source = "given" if period is not None else "estimated"
            period, phi, notes = combine_profiles(demos, times, xis, steps, period)
            step = min(steps)
            cycles = sum(
                max(1, round((t[-1] - t[0] + s) / period))
                for t, s in zip(times, steps, strict=True)
            )
            self.inputs_ = [(d.source, digest(d), len(d.t_s)) for d in demos]
        per_cycle = period / step
        span = max(float(t[-1] - t[0]) + s for t, s in zip(times, steps, strict=True))
        if phase is None and period > span * (1.0 + 1e-9):
            raise InputError(
                f"period: {period:.6g} s is longer than the profile ({span:.6g} s with one step): "
                "its samples would not cover one cycle; give the period of the rhythm it holds"
            )
        if per_cycle < 16:
            raise InputError(
                f"period: expected at least 16 samples per cycle, got {per_cycle:.3g} "
                f"({period:.6g} s at a {step:.6g} s step)"
            )
        coef, harmonics = smoothed_cycle(phi, xi, hp["harmonics"], hp["n_basis"], per_cycle, notes)
        m = max(16 * hp["n_basis"], 1024)
        grid = 2.0 * np.pi * np.arange(m) / m
        if hp["regression"] == "rls":  # the samples in time order, so that forgetting forgets
            grid = phi
            y, dy, ddy = (fourier.evaluate(coef, grid, j) for j in range(3))
        else:
            y, dy, ddy = (fourier.evaluate_grid(coef, m, j) for j in range(3))
        goal = coef[0].copy()  # the cycle mean of the smoothed coordinates
        target = periodic_dmp.forcing_target(y, dy, ddy, goal, hp["alpha_z"], hp["beta_z"])
        self.weights_ = self._forcing_weights(grid, target)
        self.mean_ = sigma
        self._root = root
        self.goal_ = goal
        self.period_ = float(period)
        self.rate_hz_ = 1.0 / step
        self.y0_ = fourier.evaluate(coef, np.zeros(1))[0]
        self.velocity0_ = fourier.evaluate(coef, np.zeros(1), 1)[0]
        report = FitReport(
            samples=len(k),
            duration_s=float(sum(t[-1] - t[0] for t in times)),
            step_s=step,
            harmonics=harmonics,
            resampled=False,
            notes=notes,
            period_source=source,
            period_confidence=confidence,
        )
        self._settle(k, phi, report)
        report.cycles = cycles
        self.fit_report_ = report
        if len(demos) == 1:
            self.input_, self.input_sha256_ = demos[0].source, digest(demos[0])
        else:
            self.input_ = " + ".join(d.source for d in demos)
            self.input_sha256_ = hashlib.sha256(
                "+".join(digest(d) for d in demos).encode()
            ).hexdigest()
        return self

    def _settle(self, k: np.ndarray, phi: np.ndarray, report: FitReport) -> None:
        """Start later rollouts on the limit cycle, and measure the last of a few cycles against
        every demonstrated sample (affine-invariant distance)."""
        per_cycle = max(16, round(self.period_ * self.rate_hz_))
        dt = self.period_ / per_cycle
        (y, z), first = settle(
            lambda n: self._integrate(self.y0_, self.velocity0_, n, dt), per_cycle, lambda r: r
        )
        self.y0_, self.velocity0_ = y[first].copy(), z[first].copy()
        # The last cycle at the samples' phases: read off where they fall on its steps, else
        # its Fourier series (linear interpolation between steps would add h^2 y''/8, 5e-4 on
        # the sample profile, to the error of samples between steps: several demonstrations).
        grid = np.arange(per_cycle + 1) * (2.0 * np.pi / per_cycle)
        at = np.mod(phi, 2.0 * np.pi)
        index = at * (per_cycle / (2.0 * np.pi))
        if np.all(np.abs(index - np.round(index)) < 1e-6):
            model_xi = np.column_stack(
                [np.interp(at, grid, y[first:, j]) for j in range(y.shape[1])]
            )
        else:
            order = min((per_cycle - 1) // 2, 2 * self.hp_["n_basis"])
            model_xi = fourier.evaluate(fourier.fit(grid[:-1], y[first:-1], order), at)
        errors = distance(exp_at(self.root_, model_xi), k)
        report.max_error_rad = float(np.max(errors))
        report.rms_error_rad = float(np.sqrt(np.mean(errors**2)))

    # -- generation --------------------------------------------------------------------------
    def _integrate(
        self,
        y0: np.ndarray,
        z0: np.ndarray,
        n_samples: int,
        dt: float,
        *,
        frequency_scale: float = 1.0,
        amplitude: float = 1.0,
        first_sample: int = 0,
        progress: Callable[[int, int], None] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The DMP state ``(xi, z)`` at ``n_samples`` output samples from ``(y0, z0)``, the
        state at output sample ``first_sample`` of a run (so pieces continue one run exactly)."""
        big_omega = 2.0 * np.pi * frequency_scale / self.period_
        substeps = self.substeps_for(dt, frequency_scale)
        return self._linear().rollout(
            y0,
            z0,
            big_omega=big_omega,
            dt=dt,
            n_samples=n_samples,
            substeps=substeps,
            amplitude=amplitude,
            first_step=first_sample * substeps,
            progress=progress,
        )

    def _linear(self) -> LinearDmp:
        """The DMP of the learned state in the whitened coordinates at the mean."""
        return LinearDmp.of(self.hp_, self.weights_, self.goal_)

    def substeps_for(self, dt: float, frequency_scale: float = 1.0) -> int:
        """Integration steps per output sample: the ``substeps`` hyperparameter, else 1 for the
        exact integrator and, for Euler, enough to keep ``Omega sqrt(alpha_z beta_z) h <= 0.1``
        (RMP-DMP's rule)."""
        if self.hp_["substeps"] is not None:
            return int(self.hp_["substeps"])
        return self._linear().substeps(self.period_ / frequency_scale, dt)

    def coordinates(self, k: np.ndarray) -> np.ndarray:
        """Tangent coordinates ``xi`` of matrices ``k`` (..., n, n) at the model's mean."""
        self._check_fitted()
        return log_at(self.root_, np.asarray(k, dtype=float))

    def rollout_stream(
        self,
        *,
        n_samples: int,
        dt: float,
        frequency_scale: float = 1.0,
        amplitude: float = 1.0,
        start: np.ndarray | None = None,
        chunk_samples: int = 1 << 16,
        progress: Callable[[int, int], None] | None = None,
    ) -> Iterator[SpdRollout]:
        """The rollout of :meth:`rollout` in pieces of ``chunk_samples`` (memory bounded for
        any length); the pieces are one run, exactly."""
        self._check_fitted()
        amplitude = AMPLITUDE.check(amplitude)
        y0, z0 = self._linear().start(self.y0_, self.velocity0_, amplitude)
        if start is not None:
            start = np.asarray(start, dtype=float)
            size = self.mean_.shape[0]
            if start.shape != (size, size):
                raise InputError(f"start: expected a {size} x {size} matrix, got {start.shape}")
            if not np.allclose(start, start.T, rtol=SYMMETRY_TOL, atol=0.0):
                raise InputError("start: expected a symmetric matrix")
            lam, ok = check_spd(_symmetric(start)[None])
            if not ok[0]:
                raise InputError(
                    f"start: expected a positive-definite matrix with condition number at most "
                    f"{MAX_CONDITION:.0e}, got eigenvalues {lam[0, 0]:.6g} to {lam[0, -1]:.6g}"
                )
            y0 = self.coordinates(_symmetric(start))
        done = 0
        while done < n_samples:
            count = min(chunk_samples, n_samples - done)
            # One sample more than the piece: its last state starts the next piece.
            y, z = self._integrate(
                y0,
                z0,
                count + 1 if done + count < n_samples else count,
                dt,
                frequency_scale=frequency_scale,
                amplitude=amplitude,
                first_sample=done,
            )
            if len(y) > count:
                y0, z0 = y[count].copy(), z[count].copy()
                y, z = y[:count], z[:count]
            k, eigenvalues = matrices_at(self.root_, y)
            yield SpdRollout(
                t_s=(done + np.arange(count)) * dt,
                k=k,
                eigenvalues=eigenvalues,
                xi=y,
                velocity=z,
            )
            done += count
            if progress is not None:
                progress(done, n_samples)

    def rollout(
        self,
        *,
        cycles: float | None = None,
        duration: float | None = None,
        rate: float | None = None,
        frequency_scale: float = 1.0,
        amplitude: float = 1.0,
        start: np.ndarray | None = None,
    ) -> SpdRollout:
        """Reproduce the profile: ``cycles`` (default 1) or ``duration`` seconds at ``rate`` Hz
        (default the demonstration's), ``frequency_scale`` times faster, the cycle's coordinates
        scaled by ``amplitude`` about their mean, from ``start`` (an SPD matrix; default the
        limit cycle's phase-0 state) at the limit cycle's phase-0 velocity."""
        n, dt = self.samples_for(
            cycles=cycles, duration=duration, rate=rate, frequency_scale=frequency_scale
        )
        if n > MAX_ROLLOUT_SAMPLES:
            raise InputError(
                f"rollout of {n} samples: more than {MAX_ROLLOUT_SAMPLES} in one piece; use "
                "rollout_stream"
            )
        pieces = list(
            self.rollout_stream(
                n_samples=n,
                dt=dt,
                frequency_scale=frequency_scale,
                amplitude=amplitude,
                start=start,
                chunk_samples=n,
            )
        )
        return pieces[0]
