"""Checks of a generated (or any) orientation trajectory: unit norm, sign continuity, time order;
and of an SPD profile: symmetry, positive definiteness, condition number."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CheckReport", "CheckResult", "SpdChecker", "TrajectoryChecker", "check_trajectory"]


@dataclass(frozen=True)
class CheckResult:
    """One check: its name, whether it passed, and the worst row (0-based) with its value."""

    name: str
    ok: bool
    worst_row: int | None
    worst_value: float
    expected: str


@dataclass(frozen=True)
class CheckReport:
    """All checks of one trajectory; ``ok`` only when every check passed."""

    samples: int
    results: tuple[CheckResult, ...]

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.results)


def check_trajectory(t: np.ndarray, q_wxyz: np.ndarray, *, tol: float = 1e-9) -> CheckReport:
    """Check unit norm (``| |q| - 1 | <= tol``), sign continuity (``q_t . q_{t+1} >= 0``), finite
    values and strictly increasing time.

    Parameters
    ----------
    t : ndarray, shape (n,), seconds (any numeric dtype)
    q_wxyz : ndarray, shape (n, 4), w x y z, as read (not normalised)
    """
    checker = TrajectoryChecker(tol=tol)
    checker.feed(t, q_wxyz)
    return checker.report()


class TrajectoryChecker:
    """:func:`check_trajectory` over consecutive pieces of one trajectory, in O(piece) memory:
    ``feed`` each piece in order, then ``report`` (the same report as one call on the whole; the
    pairs across piece boundaries are checked too)."""

    def __init__(self, *, tol: float = 1e-9) -> None:
        self.tol = tol
        self._n = 0
        self._bad, self._first_bad = 0, None
        self._dev = (-1.0, None)  # worst | |q| - 1 | and its row
        self._dot = (np.inf, None)  # smallest q_t . q_t+1 and the row t+1
        self._dt = (np.inf, None)  # smallest time step and its later row
        self._last: tuple[float, np.ndarray] | None = None
        self._other_bad: dict[str, tuple[int, int]] = {}  # column -> (count, first row)
        self._groups = 0  # rollout changes seen

    def feed(
        self,
        t: np.ndarray,
        q_wxyz: np.ndarray,
        others: dict[str, np.ndarray] | None = None,
        groups: np.ndarray | None = None,
    ) -> None:
        """Check the next ``len(t)`` rows (``t`` seconds, ``q_wxyz`` (n, 4) as read; ``others``
        the file's other numeric columns, checked finite; ``groups`` (n,) the rollout each row
        belongs to, or None: time order and sign continuity are checked within a rollout, each
        starting its own clock, as ``generate --starts`` writes them)."""
        t = np.asarray(t, dtype=float)
        q = np.asarray(q_wxyz, dtype=float).reshape(-1, 4)
        if not len(q):
            return
        g = None if groups is None else np.asarray(groups, dtype=float).reshape(-1)
        base = self._n
        for col, values in (others or {}).items():
            bad = np.flatnonzero(~np.isfinite(np.asarray(values, dtype=float)))
            count, first = self._other_bad.get(col, (0, -1))
            if len(bad):
                first = first if first >= 0 else base + int(bad[0])
            self._other_bad[col] = (count + len(bad), first)
        finite = np.all(np.isfinite(q), axis=1) & np.isfinite(t)
        bad = np.flatnonzero(~finite)
        if len(bad) and self._first_bad is None:
            self._first_bad = base + int(bad[0])
        self._bad += len(bad)
        dev = np.abs(np.linalg.norm(np.where(np.isfinite(q), q, 0.0), axis=1) - 1.0)
        dev[~finite] = np.inf
        w = int(np.argmax(dev))
        if dev[w] > self._dev[0]:
            self._dev = (float(dev[w]), base + w)
        # Pairs: the previous piece's last row with this one's first, then within the piece.
        if self._last is not None:
            t = np.concatenate([[self._last[0]], t])
            q = np.concatenate([self._last[1][None, :], q])
            if g is not None:
                g = np.concatenate([[self._last[2]], g])
            base -= 1
        if len(q) >= 2:
            same = np.ones(len(q) - 1, dtype=bool) if g is None else g[1:] == g[:-1]
            self._groups += 0 if g is None else int(np.count_nonzero(~same))
            dots = np.einsum("ij,ij->i", q[1:], q[:-1])
            dots = np.where(np.isfinite(dots), dots, -np.inf)
            dots = np.where(same, dots, np.inf)  # a new rollout may start anywhere
            w = int(np.argmin(dots))
            if same[w] and (dots[w] < self._dot[0] or self._dot[1] is None):
                self._dot = (float(dots[w]), base + w + 1)
            dt = np.diff(t)
            dt = np.where(np.isfinite(dt), dt, -np.inf)
            dt = np.where(same, dt, np.inf)  # ... and restart its clock
            w = int(np.argmin(dt))
            if same[w] and (dt[w] < self._dt[0] or self._dt[1] is None):
                self._dt = (float(dt[w]), base + w + 1)
        self._last = (float(t[-1]), q[-1].copy(), None if g is None else float(g[-1]))
        self._n += len(finite)

    def report(self) -> CheckReport:
        """The checks of every row fed so far."""
        results = [
            CheckResult("samples", self._n > 0, None, float(self._n), "at least one row"),
            CheckResult(
                "finite",
                self._bad == 0,
                self._first_bad,
                float(self._bad),
                "no NaN or infinite values",
            ),
            CheckResult(
                "unit norm",
                self._dev[0] <= self.tol,
                self._dev[1],
                max(self._dev[0], 0.0),
                f"| |q| - 1 | <= {self.tol:g}",
            ),
        ]
        if self._other_bad:
            bad = {c: v for c, v in self._other_bad.items() if v[0]}
            first = min((v[1] for v in bad.values()), default=None)
            names = ", ".join(self._other_bad)
            results.append(
                CheckResult(
                    "other columns finite",
                    not bad,
                    first,
                    float(sum(v[0] for v in bad.values())),
                    f"no NaN or infinite values in {names}"
                    + (f" (bad: {', '.join(bad)})" if bad else ""),
                )
            )
        if self._n >= 2:
            results.append(
                CheckResult(
                    "sign continuity",
                    self._dot[0] >= 0.0,
                    self._dot[1],
                    self._dot[0],
                    "q_t . q_t+1 >= 0",
                )
            )
            results.append(
                CheckResult(
                    "monotonic time",
                    self._dt[0] > 0.0,
                    self._dt[1],
                    self._dt[0],
                    "time strictly increasing",
                )
            )
        return CheckReport(samples=self._n, results=tuple(results))


class SpdChecker:
    """Checks of an SPD profile (stiffness, damping) over consecutive pieces, in O(piece)
    memory: finite entries and times, symmetry (of matrices given in full), positive
    definiteness, condition number, time order, and eigenvalue columns against the matrices.
    ``feed`` each piece in order, then ``report``; a failed check names its first bad row
    (0-based over all pieces) and value."""

    def __init__(self, *, tol: float = 1e-9, symmetry_tol: float, max_condition: float) -> None:
        self.tol, self.symmetry_tol, self.max_condition = tol, symmetry_tol, max_condition
        self._n = 0
        self._first: dict[str, tuple[int, float]] = {}  # check -> first bad row and its value
        self._seen: set[str] = set()
        self._last_t: float | None = None
        self.smallest = np.inf
        self.largest = -np.inf
        self.condition = 0.0
        self.size: int | None = None

    def _mark(self, name: str, bad: np.ndarray, value: np.ndarray | None) -> None:
        self._seen.add(name)
        if name in self._first or not np.any(bad):
            return
        row = int(np.argmax(bad))
        self._first[name] = (self._n + row, np.nan if value is None else float(value[row]))

    def feed(
        self,
        k: np.ndarray,
        *,
        t: np.ndarray | None = None,
        asymmetry: np.ndarray | None = None,
        eigenvalues: np.ndarray | None = None,
    ) -> None:
        """Check the next rows: matrices ``k`` (m, n, n) as read, their times (s), their
        ``|K - K^T| / |K|`` when given in full, and eigenvalue columns (m, n) when present."""
        k = np.asarray(k, dtype=float)
        if not len(k):
            return
        self.size = k.shape[-1]
        finite = np.all(np.isfinite(k), axis=(1, 2))
        if t is not None:
            finite &= np.isfinite(np.asarray(t, dtype=float))
        self._mark("finite", ~finite, None)
        if asymmetry is not None:
            self._mark("symmetric", ~(asymmetry <= self.symmetry_tol), asymmetry)
        sym = 0.5 * (k + np.swapaxes(k, 1, 2))
        lam = np.linalg.eigvalsh(np.where(finite[:, None, None], sym, np.eye(k.shape[-1])))
        with np.errstate(divide="ignore", invalid="ignore"):
            cond = np.where(lam[:, 0] > 0, lam[:, -1] / lam[:, 0], np.inf)
        self._mark("positive definite", ~(lam[:, 0] > 0), lam[:, 0])
        self._mark("condition number", ~(cond <= self.max_condition), cond)
        if np.any(finite):
            self.smallest = min(self.smallest, float(np.min(lam[finite, 0])))
            self.largest = max(self.largest, float(np.max(lam[finite, -1])))
            self.condition = max(self.condition, float(np.max(cond[finite])))
        if t is not None:
            t = np.asarray(t, dtype=float)
            before = np.r_[np.nan if self._last_t is None else self._last_t, t[:-1]]
            self._mark("time", ~(t > before) & ~np.isnan(before), None)
            if self._n == 0 and len(t) == 1:
                self._seen.discard("time")
            self._last_t = float(t[-1])
        if eigenvalues is not None:
            scale = np.maximum(np.abs(lam[:, -1]), 1e-300)
            dev = np.max(np.abs(np.asarray(eigenvalues, dtype=float) - lam), axis=1) / scale
            self._mark("eigenvalues", ~(dev <= self.tol), dev)
        self._n += len(k)

    def report(self) -> tuple[CheckResult, ...]:
        """One result per check that applied, in a fixed order."""
        expected = {
            "finite": "every entry and time finite",
            "symmetric": f"|K - K^T| / |K| <= {self.symmetry_tol:g}",
            "positive definite": "smallest eigenvalue > 0",
            "condition number": f"largest / smallest eigenvalue <= {self.max_condition:.0e}",
            "time": "strictly increasing",
            "eigenvalues": f"l1..ln match the matrices within {self.tol:g}",
        }
        results = []
        for name, text in expected.items():
            if name not in self._seen:
                continue
            row, value = self._first.get(name, (None, np.nan))
            results.append(CheckResult(name, row is None, row, value, text))
        return tuple(results)
