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

import numpy as np

__all__ = ["Kernels", "kernels"]

_F64 = ctypes.POINTER(ctypes.c_double)
_I64 = ctypes.POINTER(ctypes.c_int64)


def _f64(a: np.ndarray) -> ctypes._Pointer:
    return a.ctypes.data_as(_F64)


class Kernels:
    """Typed wrappers around the C functions (inputs made C-contiguous float64 here)."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        lib.pdmp_linear_recurrence.argtypes = [
            _F64,
            _F64,
            _F64,
            ctypes.c_int64,
            ctypes.c_int64,
            _F64,
        ]
        lib.pdmp_linear_recurrence.restype = None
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
        lib.pdmp_format_rows.argtypes = [
            _F64,
            ctypes.c_int64,
            ctypes.c_int64,
            _I64,
            ctypes.c_char_p,
        ]
        lib.pdmp_format_rows.restype = ctypes.c_int64
        self._lib = lib

    def linear_recurrence(self, phi: np.ndarray, x0: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``x_{k+1} = Phi x_k + v_k``: ``phi`` (2, 2), ``x0`` (2, d), ``v`` (2, k, d); returns
        (2, k + 1, d), ``x_0 .. x_k`` (see ``periodic_dmp._linear_recurrence``)."""
        phi, x0, v = (np.ascontiguousarray(a, dtype=float) for a in (phi, x0, v))
        k, d = v.shape[1], v.shape[2]
        out = np.empty((2, k + 1, d))
        self._lib.pdmp_linear_recurrence(_f64(phi), _f64(x0), _f64(v), k, d, _f64(out))
        return out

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

    def format_rows(self, table: np.ndarray, decimals: list[int], prefix: bytes = b"") -> bytes:
        """``prefix`` followed by the fixed-point CSV rows of ``table`` (n, c), ``decimals[j]``
        digits after the point in column j (see ``io.fastcsv``). Every ``|v| 10^d`` must be
        finite and below 2^53."""
        table = np.ascontiguousarray(table, dtype=float)
        dec = np.ascontiguousarray(decimals, dtype=np.int64)
        n, c = table.shape
        if c > 64:
            raise ValueError("format_rows: at most 64 columns")
        top = np.abs(table).max(axis=0) if n else np.zeros(c)
        widths = [len(str(int(v))) + d + 3 for v, d in zip(top, decimals, strict=True)]
        buf = np.empty(len(prefix) + n * sum(widths), dtype=np.uint8)
        buf[: len(prefix)] = np.frombuffer(prefix, dtype=np.uint8)
        body = ctypes.cast(buf.ctypes.data + len(prefix), ctypes.c_char_p)
        size = self._lib.pdmp_format_rows(_f64(table), n, c, dec.ctypes.data_as(_I64), body)
        return buf[: len(prefix) + size].tobytes()


@functools.cache
def _load() -> Kernels | None:
    spec = importlib.util.find_spec("pdmp_cli._kernels")
    if spec is None or spec.origin is None:
        return None  # installed without a C compiler
    return Kernels(ctypes.CDLL(spec.origin))


def kernels() -> Kernels | None:
    """The compiled kernels, or None for the reference paths (``PDMP_KERNELS=python``, or pdmp
    was installed without a C compiler)."""
    if os.environ.get("PDMP_KERNELS", "").strip().lower() == "python":
        return None
    return _load()
