"""The compiled kernels (``pdmp_cli/_kernels.c``), loaded with ctypes, and their Python wrappers.

pdmp's long loops — the RMP-DMP linear recurrence, QP-DMP's RKMK4/Euler steps and fixed-point
CSV formatting — run in a small C library built when pdmp is installed. Loading it takes about
a millisecond (numba, measured as the alternative, cost about a second per process and 200 MB).
Each kernel is the twin of a NumPy / plain-Python reference that stays in the package: without
a C compiler at install time, or with ``PDMP_KERNELS=python``, the references run instead, with
the same results (the tests hold them equal).
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import os
from collections.abc import Callable

import numpy as np

__all__ = ["Kernels", "kernels", "pointer"]

_F64 = ctypes.POINTER(ctypes.c_double)
_I64 = ctypes.POINTER(ctypes.c_int64)


def _f64(a: np.ndarray) -> ctypes._Pointer | ctypes._CArgObject:
    """A pointer to ``a``'s first double: a reference to a ``c_double`` over its buffer (a
    third of ``data_as``'s cost; it keeps ``a`` alive), or ``data_as`` for what has no
    writable contiguous buffer (read-only or strided arrays)."""
    try:
        return ctypes.byref(ctypes.c_double.from_buffer(a))
    except (TypeError, ValueError, BufferError):
        return ctypes.cast(a.ctypes.data, _F64)


def _check(name: str, a: np.ndarray, *shape: int | None, rows: bool = False) -> None:
    """Refuse, naming the wrapper ``name``, an array the C code would read out of bounds:
    float64 of ``shape`` (None: any size; with ``rows``, a single row (shape[1:]) is also taken),
    its last axis contiguous. The C functions trust what they are given."""
    ok = isinstance(a, np.ndarray) and a.dtype == np.float64
    if ok and rows and a.ndim == len(shape) - 1:
        shape = shape[1:]
    ok = (
        ok
        and a.ndim == len(shape)
        and all(w is None or w == s for w, s in zip(shape, a.shape, strict=True))
    )
    if ok and a.ndim and a.shape[-1] > 1 and a.strides[-1] != 8:
        ok = False
    if ok and a.ndim == 2 and a.strides[0] % 8:  # rows must start on a whole double
        ok = False
    if not ok:
        want = " x ".join("n" if w is None else str(w) for w in shape)
        got = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
        raise ValueError(f"{name}: expected float64 {want}, components adjacent, got {got}")


def pointer(a: np.ndarray) -> ctypes._Pointer:
    """A float64 pointer to the C-contiguous float64 array ``a`` (keep ``a`` alive)."""
    if a.dtype != np.float64 or not a.flags.c_contiguous:
        raise ValueError("pointer: expected a C-contiguous float64 array")
    return _f64(a)


class Kernels:
    """Typed wrappers around the C functions (inputs made C-contiguous float64 here)."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        lib.pdmp_qp_steps.argtypes = [
            _F64,
            ctypes.c_int64,
            _F64,
            _F64,
            ctypes.c_int64,
            ctypes.c_int32,
            _F64,
        ]
        lib.pdmp_qp_steps.restype = None
        lib.pdmp_tangent_output.argtypes = [
            _F64,
            _F64,
            ctypes.c_int64,
            _F64,
            ctypes.c_double,
            _F64,
            _F64,
        ]
        lib.pdmp_tangent_output.restype = None
        lib.pdmp_format_rows.argtypes = [
            _F64,
            ctypes.c_int64,
            ctypes.c_int64,
            ctypes.c_int64,
            ctypes.c_int64,
            _I64,
            ctypes.c_void_p,
        ]
        lib.pdmp_format_rows.restype = ctypes.c_int64
        lib.pdmp_phase_linear.argtypes = [
            _F64, _F64, ctypes.c_int64, _F64, ctypes.c_double, ctypes.c_double,
            _F64, ctypes.c_int64, ctypes.c_int64, ctypes.c_int64,
            ctypes.c_double, ctypes.c_double, ctypes.c_int64, ctypes.c_double,
        ]  # fmt: skip
        lib.pdmp_phase_linear.restype = None
        lib.pdmp_phase_qp.argtypes = [
            _F64, _F64, ctypes.c_int32, _F64, ctypes.c_int64, ctypes.c_int64,
            ctypes.c_double, ctypes.c_double, ctypes.c_int64,
        ]  # fmt: skip
        lib.pdmp_phase_qp.restype = None
        lib.pdmp_oscillator_step.argtypes = [
            _F64, _F64, ctypes.c_int64, _F64, ctypes.c_double, ctypes.c_double,
            ctypes.c_int64, ctypes.c_double, ctypes.c_double,
        ]  # fmt: skip
        lib.pdmp_oscillator_step.restype = None
        lib.pdmp_forcing_steps.argtypes = [
            ctypes.c_int64, ctypes.c_int64, ctypes.c_double, _F64, ctypes.c_int64,
            ctypes.c_int64, ctypes.c_double, _F64, _F64, _F64, _F64,
        ]  # fmt: skip
        lib.pdmp_forcing_steps.restype = None
        lib.pdmp_spd_output.argtypes = [_F64, ctypes.c_int64, ctypes.c_int64, _F64, _F64, _F64]
        lib.pdmp_spd_output.restype = None
        lib.pdmp_parse_columns.argtypes = [
            ctypes.c_void_p, ctypes.c_int64, ctypes.c_char, _I64, ctypes.c_int64, _I64,
            ctypes.c_int64, ctypes.POINTER(_F64), _I64, _I64, ctypes.POINTER(ctypes.c_int32),
            ctypes.c_int64,
        ]  # fmt: skip
        lib.pdmp_parse_columns.restype = ctypes.c_int64
        lib.pdmp_quat_multiply.argtypes = [
            _F64, ctypes.c_int64, _F64, ctypes.c_int64, ctypes.c_int64, _F64,
        ]  # fmt: skip
        lib.pdmp_quat_multiply.restype = None
        lib.pdmp_geodesic.argtypes = [
            _F64, ctypes.c_int64, _F64, ctypes.c_int64, ctypes.c_int64, _F64,
        ]  # fmt: skip
        lib.pdmp_geodesic.restype = None
        lib.pdmp_quat_log.argtypes = [_F64, ctypes.c_int64, ctypes.c_int64, _F64]
        lib.pdmp_quat_log.restype = None
        lib.pdmp_karcher_steps.argtypes = [
            _F64, ctypes.c_int64, ctypes.c_int64, _F64, ctypes.c_int32, ctypes.c_double,
            ctypes.c_int64,
        ]  # fmt: skip
        lib.pdmp_karcher_steps.restype = ctypes.c_int64
        lib.pdmp_quat_exp.argtypes = [_F64, ctypes.c_int64, ctypes.c_int64, _F64, _F64]
        lib.pdmp_quat_exp.restype = None
        lib.pdmp_slerp.argtypes = [_F64, _F64, ctypes.c_int64, _F64, ctypes.c_int64, _F64]
        lib.pdmp_slerp.restype = None
        lib.pdmp_fourier_design.argtypes = [_F64, ctypes.c_int64, ctypes.c_int64, _F64]
        lib.pdmp_fourier_design.restype = None
        lib.pdmp_hold_recurrence.argtypes = [
            _F64, _F64, _F64, _F64, _F64, _F64, ctypes.c_int64, ctypes.c_int64, _F64,
        ]  # fmt: skip
        lib.pdmp_hold_recurrence.restype = None
        self._lib = lib
        self.phase_linear = lib.pdmp_phase_linear
        """``phase_linear(y, z, d, goal, alpha, beta, table, T, width, col0, first, spacing, n,
        step)``: ``n`` RK4 steps in phase of the linear DMP on ``y``, ``z`` (d,) in place, the
        forcing interpolated in ``table`` (T + 1, width) at ``first + j spacing`` (pointers from
        :func:`pointer`; see ``periodic_dmp.phase_rk4``)."""
        self.phase_qp = lib.pdmp_phase_qp
        """``phase_qp(state, p, euler, table, T, width, first, spacing, n)``: QP-DMP's steps in
        phase on ``state`` (7,) in place, ``p = (1, alpha, beta, g, step)``."""
        self.oscillator_step = lib.pdmp_oscillator_step
        """``oscillator_step(re, im, m + 1, s, u, h, substeps, k, eta)``: one
        ``AdaptiveOscillator.step`` on the series ``re + i im`` and ``s = (phi, Omega, e)``."""

    def hold_recurrence(
        self,
        phi: np.ndarray,
        gammas: tuple[np.ndarray, np.ndarray, np.ndarray],
        x0: np.ndarray,
        u: np.ndarray,
    ) -> np.ndarray:
        """``x_{k+1} = Phi x_k + v_k`` with ``v_i = c0 u_2i + cm u_2i+1 + c1 u_2i+2`` from the
        inputs at half steps ``u`` (2k + 1, d) and ``gammas = (c0, cm, c1)``, each (2,):
        ``phi`` (2, 2), ``x0`` (2, d); returns (2, k + 1, d), ``x_0 .. x_k`` (see
        ``periodic_dmp.rollout`` and ``periodic_dmp._linear_recurrence``)."""
        phi, x0, u = (np.ascontiguousarray(a, dtype=float) for a in (phi, x0, u))
        c0, cm, c1 = (np.ascontiguousarray(g, dtype=float) for g in gammas)
        _check("hold_recurrence", u, None, None)
        k, d = (len(u) - 1) // 2, u.shape[1]
        if len(u) % 2 != 1:
            raise ValueError(f"hold_recurrence: expected 2k + 1 half-step inputs, got {len(u)}")
        _check("hold_recurrence", phi, 2, 2)
        _check("hold_recurrence", x0, 2, d)
        for g in (c0, cm, c1):
            _check("hold_recurrence", g, 2)
        out = np.empty((2, k + 1, d))
        self._lib.pdmp_hold_recurrence(
            _f64(phi), _f64(c0), _f64(cm), _f64(c1), _f64(x0), _f64(u), k, d, _f64(out)
        )
        return out

    def tangent_output(
        self, zeta: np.ndarray, z: np.ndarray, mu: np.ndarray, scale: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """RMP-DMP's output from its tangent state: ``q = Exp(zeta) * mu`` (n, 4) and the world
        angular velocity of ``zeta_dot = scale z`` (n, 3) (see ``quaternion.exp_mu`` and
        ``quaternion.angular_velocity_from_tangent``); ``zeta``, ``z`` (n, 3)."""
        zeta, z, mu = (np.ascontiguousarray(a, dtype=float) for a in (zeta, z, mu))
        n = len(zeta)
        _check("tangent_output", zeta, n, 3)
        _check("tangent_output", z, n, 3)
        _check("tangent_output", mu, 4)
        q, omega = np.empty((n, 4)), np.empty((n, 3))
        self._lib.pdmp_tangent_output(_f64(zeta), _f64(z), n, _f64(mu), scale, _f64(q), _f64(omega))
        return q, omega

    def forcing_steps(
        self, first: int, count: int, delta: float, weights: np.ndarray, h: float,
        amplitude: np.ndarray,
    ) -> np.ndarray:  # fmt: skip
        """The forcing term at phases ``(first + k) delta``, ``k < count``: (count, d) (see
        ``basis.forcing``). Measured against 80-bit sums: within 2e-14 of the largest weight at
        any phase; the reference, which rounds ``phi - c_i``, drifts to 1e-12 by 3000 rad."""
        weights = np.ascontiguousarray(weights, dtype=float)
        _check("forcing_steps", weights, None, None)
        amplitude = np.ascontiguousarray(np.broadcast_to(amplitude, weights.shape[1:]), dtype=float)
        nb, d = weights.shape
        if count < 0:
            raise ValueError(f"forcing_steps: expected a count >= 0, got {count}")
        if d > 64:
            raise ValueError("forcing_steps: at most 64 dimensions")
        centres = 2.0 * np.pi * np.arange(nb) / nb
        cc, sc = np.cos(centres), np.sin(centres)
        out = np.empty((count, d))
        self._lib.pdmp_forcing_steps(
            first, count, delta, _f64(weights), nb, d, h, _f64(amplitude), _f64(cc), _f64(sc),
            _f64(out),
        )  # fmt: skip
        return out

    def spd_output(self, xi: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """SPD matrices ``root expm(mat(xi)) root`` (m, n, n) of Mandel coordinates ``xi``
        (m, n (n + 1) / 2) and their eigenvalues ascending (m, n), by Jacobi rotations (see
        ``spd.exp_at`` and ``numpy.linalg.eigvalsh``); ``root`` (n, n), n <= 6."""
        xi, root = (np.ascontiguousarray(a, dtype=float) for a in (xi, root))
        m, n = len(xi), root.shape[0]
        if n > 6 or root.shape != (n, n) or xi.shape[1:] != (n * (n + 1) // 2,):
            raise ValueError("spd_output: inconsistent shapes")
        k, lam = np.empty((m, n, n)), np.empty((m, n))
        self._lib.pdmp_spd_output(_f64(xi), m, n, _f64(root), _f64(k), _f64(lam))
        return k, lam

    def parse_columns(
        self,
        data: bytes,
        offset: int,
        sep: str,
        fields: list[int],
        int_candidates: list[bool],
        groups: list[int] | None = None,
        fields_per_line: int | None = None,
    ) -> tuple[list[np.ndarray], list[bool]] | str | None:
        """The numeric columns ``fields`` (0-based) of the CSV data rows in ``data[offset:]``
        (read in place, not copied): float64 arrays, or int64 where a candidate column holds
        only integers; a blank line or a missing cell is NaN. None when a cell is not a plain
        decimal number or an integer beyond int64 (the caller's general parser decides then).
        Values are those of Python's ``float()``/``int()`` (see ``io.tabular.parse._parse_small``).

        ``groups``: a group number per column; columns of one group (in order) are written as
        the columns of one (rows, k) array, so that the caller can take them without a copy.
        ``fields_per_line``: when given, a line (of more than one byte) with another number of
        fields stops the parse and ``"fields"`` is returned (the caller names the line)."""
        if len(sep.encode()) != 1 or not 0 <= offset <= len(data):
            raise ValueError("parse_columns: a one-byte separator and an offset within data")
        if len(int_candidates) != len(fields) or (
            groups is not None and len(groups) != len(fields)
        ):
            raise ValueError("parse_columns: one integer flag and one group per field")
        if any(f < 0 for f in fields):
            raise ValueError("parse_columns: fields are 0-based column numbers")
        max_rows = data.count(b"\n", offset) + 1
        nw = len(fields)
        groups = list(range(nw)) if groups is None else list(groups)
        blocks = {g: np.empty((max_rows, groups.count(g))) for g in dict.fromkeys(groups)}
        seen = dict.fromkeys(blocks, 0)
        views = []
        for g in groups:
            views.append(blocks[g][:, seen[g]])
            seen[g] += 1
        outs = (_F64 * nw)(*(ctypes.cast(v.ctypes.data, _F64) for v in views))
        strides = np.ascontiguousarray([v.strides[0] // 8 for v in views], dtype=np.int64)
        slots = np.cumsum(int_candidates) - 1
        ints = np.ascontiguousarray(np.where(int_candidates, slots, -1), dtype=np.int64)
        iout = np.empty((max(1, int(sum(int_candidates))), max_rows), dtype=np.int64)
        is_int = (ctypes.c_int32 * nw)(*[1 if c else 0 for c in int_candidates])
        fields_arr = np.ascontiguousarray(fields, dtype=np.int64)
        start = ctypes.cast(ctypes.c_char_p(data), ctypes.c_void_p).value + offset
        rows = self._lib.pdmp_parse_columns(
            start, len(data) - offset, sep.encode(), fields_arr.ctypes.data_as(_I64), nw,
            ints.ctypes.data_as(_I64), max_rows, outs, strides.ctypes.data_as(_I64),
            iout.ctypes.data_as(_I64), is_int,
            -1 if fields_per_line is None else fields_per_line - 1,
        )  # fmt: skip
        if rows == -3:
            return "fields"
        if rows < 0:
            return None
        columns, flags = [], []
        for c in range(nw):
            integer = bool(int_candidates[c] and is_int[c])
            columns.append(iout[slots[c], :rows] if integer else views[c][:rows])
            flags.append(integer)
        return columns, flags

    def quat_multiply(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Hamilton products of float64 quaternion rows: ``p`` and ``q`` each (n, 4) or (4,)
        (one for all rows), their four components adjacent (rows may be strided); the bits of
        ``quaternion.multiply``."""
        n = _paired("quat_multiply", p, q)
        out = np.empty((n, 4) if p.ndim == 2 or q.ndim == 2 else 4)

        def part(s: int, e: int) -> None:
            a, b, o = _rows(p, s, e), _rows(q, s, e), _rows(out, s, e)
            self._lib.pdmp_quat_multiply(
                _f64(a), _stride(p), _f64(b), _stride(q), e - s, _f64(o)
            )  # fmt: skip

        _in_two(n, part)
        return out

    def geodesic(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Rotation angles between quaternion rows ``a`` and ``b`` (as for
        :meth:`quat_multiply`): ``2 atan2(|vec(a conj(b))|, |w|)``, shape (n,)."""
        n = _paired("geodesic", a, b)
        out = np.empty(n)

        def part(s: int, e: int) -> None:
            x, y = _rows(a, s, e), _rows(b, s, e)
            self._lib.pdmp_geodesic(
                _f64(x), _stride(a), _f64(y), _stride(b), e - s, _f64(out[s:e])
            )  # fmt: skip

        _in_two(n, part)
        return out

    def quat_log(self, q: np.ndarray) -> np.ndarray:
        """``Log`` of unit quaternion rows ``q`` (n, 4), components adjacent: (n, 3)."""
        _check("quat_log", q, None, 4)
        out = np.empty((len(q), 3))

        def part(s: int, e: int) -> None:
            self._lib.pdmp_quat_log(_f64(q[s:e]), q.strides[0] // 8, e - s, _f64(out[s:e]))

        _in_two(len(q), part)
        return out

    def quat_exp(self, zeta: np.ndarray, mu: np.ndarray | None = None) -> np.ndarray:
        """``Exp`` of tangent rows ``zeta`` (n, 3), components adjacent, times the unit
        quaternion ``mu`` (4,) on the right when given: (n, 4)."""
        _check("quat_exp", zeta, None, 3)
        out = np.empty((len(zeta), 4))
        right = None if mu is None else np.ascontiguousarray(mu, dtype=float)
        if right is not None:
            _check("quat_exp", right, 4)

        def part(s: int, e: int) -> None:
            self._lib.pdmp_quat_exp(
                _f64(zeta[s:e]), zeta.strides[0] // 8, e - s,
                None if right is None else _f64(right), _f64(out[s:e]),
            )  # fmt: skip

        _in_two(len(zeta), part)
        return out

    def slerp(self, t: np.ndarray, q: np.ndarray, t_new: np.ndarray) -> np.ndarray:
        """``quaternion.slerp_resample``: ``t`` (n,) increasing, ``q`` (n, 4), ``t_new`` (m,)."""
        t, q, t_new = (np.ascontiguousarray(a, dtype=float) for a in (t, q, t_new))
        _check("slerp", t, None)
        _check("slerp", q, len(t), 4)
        _check("slerp", t_new, None)
        if len(t) < 2:
            raise ValueError("slerp: expected at least two samples to resample between")
        out = np.empty((len(t_new), 4))

        def part(s: int, e: int) -> None:
            self._lib.pdmp_slerp(
                _f64(t), _f64(q), len(t), _f64(t_new[s:e]), e - s, _f64(out[s:e])
            )  # fmt: skip

        _in_two(len(t_new), part)
        return out

    def fourier_design(self, phi: np.ndarray, harmonics: int) -> np.ndarray:
        """``fourier.design``: the rows (2K + 1, n) of the design at phases ``phi`` (n,)."""
        phi = np.ascontiguousarray(phi, dtype=float)
        _check("fourier_design", phi, None)
        if harmonics < 0:
            raise ValueError(f"fourier_design: expected harmonics >= 0, got {harmonics}")
        rows = np.empty((2 * harmonics + 1, len(phi)))
        self._lib.pdmp_fourier_design(_f64(phi), len(phi), harmonics, _f64(rows))
        return rows

    def karcher_steps(
        self, q: np.ndarray, mu: np.ndarray, fold: bool, tol: float, max_iter: int
    ) -> tuple[np.ndarray, bool]:
        """Karcher steps on quaternion rows ``q`` (n, 4), components adjacent, from ``mu``
        (4,): the mean and whether it converged (see ``quaternion._karcher_steps``)."""
        _check("karcher_steps", q, None, 4)
        out = np.array(mu, dtype=float)
        _check("karcher_steps", out, 4)
        steps = self._lib.pdmp_karcher_steps(
            _f64(q), q.strides[0] // 8, len(q), _f64(out), int(fold),
            tol, max_iter,
        )  # fmt: skip
        return out, steps >= 0

    def qp_steps(
        self, state: np.ndarray, f: np.ndarray, p: np.ndarray, count: int, euler: bool
    ) -> np.ndarray:
        """``count`` QP-DMP steps of R rollouts: ``state`` (R, 7) rows ``qw qx qy qz ex ey ez``,
        ``f`` (2 count + 1, 3) the forcing at the half steps, ``p`` = ``(Omega, alpha_z,
        beta_z, gw, gx, gy, gz, h)``. Returns (count, R, 7), the state after each step (see
        ``qp._rkmk4_step`` / ``qp._euler_step``)."""
        state, f, p = (np.ascontiguousarray(a, dtype=float) for a in (state, f, p))
        if f.shape != (2 * count + 1, 3) or p.shape != (8,) or state.shape[1:] != (7,):
            raise ValueError("qp_steps: inconsistent shapes")
        r = state.shape[0]
        out = np.empty((count, r, 7))
        self._lib.pdmp_qp_steps(_f64(state), r, _f64(f), _f64(p), count, int(euler), _f64(out))
        return out

    def format_rows(self, columns: list[np.ndarray], decimals: list[int]) -> bytes | None:
        """Fixed-point CSV rows of equal-length ``columns``, ``decimals[j]`` digits after the
        point in column j (see ``io.fastcsv``); None when a value is not finite or
        ``|v| 10^d >= 2^53`` (the NumPy path prints those exactly). Large tables are formatted
        on two threads (the C code runs without the GIL)."""
        cols = np.ascontiguousarray(np.stack([np.asarray(c, dtype=float) for c in columns]))
        dec = np.ascontiguousarray(decimals, dtype=np.int64)
        c, n = cols.shape
        if c > 64 or len(dec) != c:
            raise ValueError("format_rows: one decimals entry per column, at most 64 columns")
        row_bound = sum(20 + d for d in decimals)

        def part(first: int, count: int) -> bytes | None:
            buf = np.empty(count * row_bound, dtype=np.uint8)  # untouched pages cost nothing
            size = self._lib.pdmp_format_rows(
                _f64(cols), n, c, first, count, dec.ctypes.data_as(_I64), buf.ctypes.data
            )
            return None if size < 0 else buf[:size].tobytes()

        if n < _PARALLEL_ROWS or not _threads_allowed():
            return part(0, n)
        from concurrent.futures import ThreadPoolExecutor

        half = n // 2
        with ThreadPoolExecutor(2) as pool:
            parts = list(pool.map(part, (0, half), (half, n - half)))
        return None if None in parts else b"".join(parts)


_PARALLEL_ROWS = 100_000
"""Rows from which CSV formatting is split over two threads."""

_PARALLEL_KERNEL_ROWS = 32_768
"""Rows from which the row-wise quaternion kernels run their two halves on two threads (the C
code runs without the GIL; each row's result is the same either way; a diagnostic's 65,536-row
chunks are split too)."""

_helper: list = []  # one worker thread, started on first use


def _threads_allowed() -> bool:
    """Whether large kernels may use a second thread: not with ``PDMP_THREADS=1`` (a host that
    pins pdmp to one core, or forks in ways ``register_at_fork`` does not see)."""
    return os.environ.get("PDMP_THREADS", "").strip() != "1"


def _forget_helper() -> None:
    """In a forked child the worker thread does not exist: start another on first use (a
    submit to the parent's would wait forever)."""
    _helper.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_helper)


def _in_two(n: int, part: Callable[[int, int], None]) -> None:
    """``part(0, n)``, or for ``n >= _PARALLEL_KERNEL_ROWS`` its two halves at once (the second
    on a worker thread, the first here)."""
    if n < _PARALLEL_KERNEL_ROWS or not _threads_allowed():
        part(0, n)
        return
    if not _helper:
        from concurrent.futures import ThreadPoolExecutor

        _helper.append(ThreadPoolExecutor(1, thread_name_prefix="pdmp-rows"))
    half = n // 2
    later = _helper[0].submit(part, half, n)
    part(0, half)
    later.result()


def _paired(name: str, a: np.ndarray, b: np.ndarray) -> int:
    """Rows of two quaternion operands, each (n, 4) (rows may be strided) or one (4,) for every
    row: their common count, checked."""
    _check(name, a, None, 4, rows=True)
    _check(name, b, None, 4, rows=True)
    if a.ndim == 2 and b.ndim == 2 and len(a) != len(b):
        raise ValueError(f"{name}: expected as many rows in both, got {len(a)} and {len(b)}")
    return max(len(a) if a.ndim == 2 else 1, len(b) if b.ndim == 2 else 1)


def _rows(a: np.ndarray, s: int, e: int) -> np.ndarray:
    """Rows ``s:e`` of quaternion rows ``a`` (n, 4), or ``a`` itself when it is one (4,)."""
    return a[s:e] if a.ndim == 2 else a


def _stride(a: np.ndarray) -> int:
    """Row stride of quaternion rows in doubles; 0 for one quaternion used for every row."""
    return a.strides[0] // 8 if a.ndim == 2 else 0


ABI_VERSION = 2
"""``pdmp_abi_version()`` of the ``_kernels.c`` these wrappers are written for."""


@functools.cache
def _load() -> Kernels | None:
    spec = importlib.util.find_spec("pdmp_cli._kernels")
    if spec is None or spec.origin is None:
        return None  # installed without a C compiler
    try:
        lib = ctypes.CDLL(spec.origin)
    except OSError:
        return None  # unloadable here (another platform's build)
    version = getattr(lib, "pdmp_abi_version", None)
    if version is not None:
        version.restype = ctypes.c_int32
        version.argtypes = []
    found = None if version is None else int(version())
    if found != ABI_VERSION:
        import warnings

        warnings.warn(
            f"the compiled kernels at {spec.origin} were built from another version of "
            f"_kernels.c (version {found}, expected {ABI_VERSION}): running the reference code "
            "(same results, slower); reinstall pdmp (pip install -e .) to rebuild them",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    try:
        return Kernels(lib)
    except AttributeError:  # a symbol missing despite the version: also a stale build
        return None


def kernels() -> Kernels | None:
    """The compiled kernels, or None for the reference paths (``PDMP_KERNELS=python``, or pdmp
    was installed without a C compiler)."""
    if os.environ.get("PDMP_KERNELS", "").strip().lower() == "python":
        return None
    return _load()
