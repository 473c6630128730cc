"""The checks every front end applies to the values a user gives: one message for the command
line and the Python API (option names rendered by each, :func:`~pdmp_cli.core.errors.option`).

Each check returns the value as pdmp uses it (a float array of the expected shape, a unit
quaternion) or raises :class:`~pdmp_cli.core.errors.InputError`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pdmp_cli.core.errors import InputError, expect_one_of, option

__all__ = [
    "QUATERNION_NORM_TOL",
    "choice",
    "quaternion_rows",
    "sample_index",
    "unit_quaternion",
    "vector",
]

QUATERNION_NORM_TOL = 1e-6
"""A given quaternion's norm may differ from 1 by this much (rounding in its text); more is a
mistake (a zero, a position, a scaled quaternion), not a quaternion to normalise silently."""

MAX_SAMPLE_INDEX = 2**53
"""Largest sample index a rollout starts from: times ``k dt`` stay exact doubles below it."""


def _array(value: Any, name: str, what: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{option(name)}: expected {what}, got {value!r:.60}") from None
    return a


def vector(value: Any, size: int, name: str, what: str = "") -> np.ndarray:
    """``value`` as a finite float vector of ``size`` entries."""
    what = what or f"{size} finite numbers"
    a = _array(value, name, what)
    if a.shape != (size,) or not np.all(np.isfinite(a)):
        shown = a.tolist() if a.size <= 8 else f"an array of shape {a.shape}"
        raise InputError(f"{option(name)}: expected {what}, got {shown}")
    return a


def unit_quaternion(value: Any, name: str) -> np.ndarray:
    """``value`` as a unit quaternion ``w, x, y, z`` (its norm within
    :data:`QUATERNION_NORM_TOL` of 1, then normalised)."""
    q = vector(value, 4, name, "a unit quaternion w,x,y,z")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_NORM_TOL:
        raise InputError(f"{option(name)}: expected a unit quaternion w,x,y,z, got norm {norm:.6g}")
    return q / norm


def quaternion_rows(value: Any, name: str) -> np.ndarray:
    """``value`` as unit quaternions, one a row (R, 4), each checked as
    :func:`unit_quaternion`."""
    a = _array(value, name, "rows of unit quaternions w,x,y,z")
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 4 or len(a) == 0:
        raise InputError(
            f"{option(name)}: expected rows of unit quaternions w,x,y,z (R x 4), got shape "
            f"{a.shape}"
        )
    bad = ~np.all(np.isfinite(a), axis=1)
    norms = np.linalg.norm(np.where(bad[:, None], 0.0, a), axis=1)
    bad |= np.abs(norms - 1.0) > QUATERNION_NORM_TOL
    if np.any(bad):
        row = int(np.argmax(bad))
        raise InputError(
            f"{option(name)}: row {row}: expected a unit quaternion w,x,y,z, got {a[row].tolist()}"
        )
    return a / norms[:, None]


def sample_index(value: Any, name: str = "start_sample") -> int:
    """``value`` as a whole sample index in ``[0, 2^53]``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float)):
        raise InputError(f"{option(name)}: expected a whole number of samples, got {value!r:.60}")
    if isinstance(value, float) and not (math.isfinite(value) and value == int(value)):
        raise InputError(f"{option(name)}: expected a whole number of samples, got {value!r}")
    if not 0 <= int(value) <= MAX_SAMPLE_INDEX:
        raise InputError(
            f"{option(name)}: expected 0 to 2^53 samples (where times stay exact), got {value}"
        )
    return int(value)


def choice(value: Any, choices: tuple[str, ...], name: str) -> str:
    """``value`` as one of ``choices`` (:func:`~pdmp_cli.core.errors.expect_one_of`)."""
    return expect_one_of(value, choices, name)
