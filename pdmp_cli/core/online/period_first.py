"""Learning a live rhythm given no period: the period found in its first rows by a fit's rule,
then the rhythm learned online (:class:`PeriodFirstLearner`)."""

from __future__ import annotations

import math

import numpy as np

from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.methods import DEFAULT_METHOD
from pdmp_cli.core.online.learn import OnlineLearner
from pdmp_cli.core.online.playback import FollowState
from pdmp_cli.core.rotations import quaternion as quat

FIND_SECONDS = 120.0


FIND_ROWS = 1 << 19
"""The most input :class:`PeriodFinder` holds while it looks for the period (seconds, rows)."""


FIND_GROWTH = 1.25
"""It tries again each time the rows it holds have grown by this factor."""


class PeriodFinder:
    """The period of a live rhythm from its first rows, by a fit's period rule.

    Rows are held until :func:`~pdmp_cli.core.rhythm.phase.estimate_period`, run on them resampled
    to their median step, finds at least :data:`~pdmp_cli.core.rhythm.period_rule.MIN_CYCLES` cycles
    that repeat with a clear autocorrelation
    (:data:`~pdmp_cli.core.rhythm.period_rule.CLEAR_CONFIDENCE`), or fit's steady-part rule finds
    such a rhythm reaching the last rows (noise or stillness first); at the bound
    (:data:`FIND_SECONDS`, :data:`FIND_ROWS`) a fit's weaker acceptance (as many cycles at any
    confidence the estimate gives) is taken, and otherwise the input is refused.

    :meth:`add` returns None while it is still looking, then the estimate (once).
    """

    def __init__(self) -> None:
        self.t_s: list[float] = []
        self.q_wxyz: list[np.ndarray] = []
        self._next_try = 32
        self._next_search = 256
        self.estimate = None  # a PeriodEstimate once found
        self.notes: list[str] = []

    @property
    def duration_s(self) -> float:
        return self.t_s[-1] - self.t_s[0] if self.t_s else 0.0

    def add(self, t_s: float, q_wxyz: np.ndarray):
        """Hold the row; the :class:`~pdmp_cli.core.rhythm.phase.PeriodEstimate` once the rows held
        give one, else None. Raises InputError when the bound is reached without one, or when
        the rows are too sparse for any period a fit would take."""
        from pdmp_cli.core.rhythm.period_rule import CLEAR_CONFIDENCE, MIN_CYCLES

        q = np.asarray(q_wxyz, dtype=float)
        if self.q_wxyz and float(q @ self.q_wxyz[-1]) < 0.0:
            q = -q
        self.t_s.append(float(t_s))
        self.q_wxyz.append(q)
        full = len(self.t_s) >= FIND_ROWS or self.duration_s >= FIND_SECONDS
        if len(self.t_s) < self._next_try and not full:
            return None
        self._next_try = math.ceil(len(self.t_s) * FIND_GROWTH)
        found, why = self._try()
        if found is not None and found.cycles >= MIN_CYCLES:
            if found.confidence >= CLEAR_CONFIDENCE or full:
                self.estimate = found
                return found
        if full:
            raise InputError(
                f"no clear period in the first {len(self.t_s)} rows ({self.duration_s:.6g} s): "
                f"{why}; give the rhythm's approximate period with {option('period')}"
            )
        return None

    def ended(self) -> InputError:
        """The refusal for an input that ended while the period was still being looked for."""
        _, why = self._try() if len(self.t_s) >= 32 else (None, "too few rows")
        return InputError(
            f"the input ended before its period was found ({len(self.t_s)} rows, "
            f"{self.duration_s:.6g} s: {why}); give the rhythm's approximate period with "
            f"{option('period')}"
        )

    def _try(self):
        from pdmp_cli.core import stats
        from pdmp_cli.core.rhythm.phase import NoClearPeriod, Undersampled, estimate_period

        t = np.asarray(self.t_s)
        q = np.asarray(self.q_wxyz)
        step = float(stats.median(np.diff(t)))
        grid = t[0] + step * np.arange(int((t[-1] - t[0]) / step) + 1)
        uniform = quat.slerp_resample(t, q, grid)
        try:
            est = estimate_period(grid, uniform)
        except Undersampled:
            raise
        except NoClearPeriod as exc:
            est, why = None, str(exc).removeprefix("no clear period: ")
        except InputError as exc:
            return None, str(exc)
        else:
            why = (
                f"the best candidate, {est.period_s:.4g} s, repeats {est.cycles:.1f} times with "
                f"autocorrelation {est.confidence:.2f}"
            )
        from pdmp_cli.core.rhythm.period_rule import CLEAR_CONFIDENCE

        if (est is None or est.confidence < CLEAR_CONFIDENCE) and len(t) >= self._next_search:
            self._next_search = len(t) + 1  # (from 256 rows: each try, as the estimate)
            recent = self._recent_rhythm(grid, uniform)
            if recent is not None:
                return recent, why
        return est, why

    def _recent_rhythm(self, grid: np.ndarray, q: np.ndarray):
        """A clear rhythm in the rows held, by fit's steady-part rule, when it reaches their
        end (noise or stillness first, the rhythm after): its period estimate, or None."""
        from pdmp_cli.core.options import FitOptions
        from pdmp_cli.core.rhythm.period_rule import CLEAR_CONFIDENCE, MIN_CYCLES
        from pdmp_cli.core.rhythm.phase import PeriodEstimate
        from pdmp_cli.core.rhythm.steady import period_and_part
        from pdmp_cli.core.trajectory import Trajectory

        try:
            part, _, choice = period_and_part(
                Trajectory(t_s=grid - grid[0], q_wxyz=quat.make_continuous(q)), FitOptions()
            )
        except InputError:
            return None
        end = part.start_s + part.duration_s
        if (
            choice.source != "estimated"
            or (choice.confidence or 0.0) < CLEAR_CONFIDENCE
            or choice.cycles < MIN_CYCLES
            or (grid[-1] - grid[0]) - end > 2.0 * choice.period_s
        ):
            return None
        return PeriodEstimate(choice.period_s, float(choice.confidence), choice.cycles)


class PeriodFirstLearner:
    """An :class:`OnlineLearner` started from a period found in the input's first rows.

    :meth:`step` returns a list: empty while :class:`PeriodFinder` holds the rows, then the
    states of every row held (the learner run over them from the period found), then one state
    a row. ``on_found(estimate, rows)`` is called when the period is found. The learner's
    attributes are this object's once it runs.
    """

    def __init__(self, method: str = DEFAULT_METHOD, *, on_found=None, **settings) -> None:
        self.finder: PeriodFinder | None = PeriodFinder()
        self.learner: OnlineLearner | None = None
        self._method, self._settings, self._on_found = method, settings, on_found
        self.where: str | None = None  # the caller's name for the row it steps (a line)
        self._held_where: list[str | None] = []

    def step(self, t_s: float, q_wxyz: np.ndarray) -> list[FollowState]:
        if self.learner is not None:
            return [self.learner.step(t_s, q_wxyz)]
        finder = self.finder
        self._held_where.append(self.where)
        found = finder.add(t_s, q_wxyz)  # type: ignore[union-attr]
        if found is None:
            return []
        self.learner = OnlineLearner(found.period_s, self._method, **self._settings)
        self.finder = None
        if self._on_found is not None:
            self._on_found(found, len(finder.t_s))  # type: ignore[union-attr]
        out = []
        held = zip(finder.t_s, finder.q_wxyz, self._held_where, strict=True)  # type: ignore[union-attr]
        for t, q, where in held:
            try:
                out.append(self.learner.step(t, q))
            except InputError as exc:
                exc.located = where  # the held row's own place, not the one that found the period
                raise
        return out

    def finish(self) -> None:
        """Raise the refusal if the input ended before its period was found."""
        if self.learner is None:
            raise self.finder.ended()  # type: ignore[union-attr]

    @property
    def learned_period_s(self) -> float:
        return FIND_SECONDS if self.learner is None else self.learner.learned_period_s

    def __getattr__(self, name: str):
        if name.startswith("_") or self.__dict__.get("learner") is None:
            raise AttributeError(name)
        return getattr(self.learner, name)
