"""Time columns: which header names are clocks, their units, and an epoch's unit."""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from pdmp_cli.core import stats
from pdmp_cli.core.errors import InputError, Message, option

HEADER_STAMPS = ("field.header.stamp", "header.stamp")

LOG_STAMPS = ("%time",)

TIME_SECONDS = (
    "t",
    "time",
    "time_s",
    "t_s",
    "timestamp",
    "stamp",
    "sec",
    "secs",
    "seconds",
    "%time",
)

TIME_NANOSECONDS = ("t_ns", "time_ns", "timestamp_ns", "stamp_ns")

TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "100us": 1e-4}
"""Seconds per unit of a time column (``100us``: the 10 kHz ticks of Xsens' SampleTimeFine)."""

_TICK_COLUMNS = {"sampletimefine": "100us"}
"""Time columns whose name fixes their unit: Xsens MT Manager exports count SampleTimeFine in
ticks of 100 us (its documented 10 kHz clock)."""


WRAPPING_TICKS = {"100us": 1 << 32}
"""Tick counters that wrap around (SampleTimeFine is a 32-bit count: every 4.97 days)."""


def unwrapped(ticks: np.ndarray, modulus: int) -> np.ndarray:
    """A wrapping counter made monotonic: ``modulus`` added after each fall of more than half of
    it (a small step back stays one, refused later as such)."""
    if len(ticks) < 2:
        return ticks
    falls = np.diff(ticks) < -(modulus // 2)
    if not np.any(falls):
        return ticks
    return ticks + np.int64(modulus) * np.concatenate([[0], np.cumsum(falls)])


_UNIT_NAMES = {
    "s": "s",
    "sec": "s",
    "secs": "s",
    "seconds": "s",
    "ms": "ms",
    "msec": "ms",
    "milliseconds": "ms",
    "us": "us",
    "µs": "us",
    "μs": "us",
    "usec": "us",
    "microseconds": "us",
    "ns": "ns",
    "nsec": "ns",
    "nanoseconds": "ns",
}

_TIME_BASES = ("t", "time", "timestamp", "stamp")

_EPOCH_SECONDS = (9.466848e8, 4.1024448e9)
"""Unix seconds of 2000-01-01 and 2100-01-01: integer stamps in these bands, scaled by a unit,
are read as epochs of that unit; other integer stamps without a unit are refused."""

_UNIT = re.compile(r"\s*[\[(]([^\])]*)[\])]\s*$")


def time_unit_of(name: str, unit: str | None) -> str | None:
    """The unit a time column's header declares (``time [ms]``, ``t_us``, ``time_s``), or None
    when it does not (``t``, ``time``, ``timestamp``)."""
    if unit is not None and unit.lower() in _UNIT_NAMES:
        return _UNIT_NAMES[unit.lower()]
    if name in _TICK_COLUMNS:
        return _TICK_COLUMNS[name]
    base, _, suffix = name.rpartition("_")
    if base in _TIME_BASES and suffix in _UNIT_NAMES:
        return _UNIT_NAMES[suffix]
    if name in ("sec", "secs", "seconds"):
        return "s"
    return None


_CLOCK_NAMES = ("epoch", "elapsed", "elapsed_time", "time_elapsed", "unix_time", "unixtime")
"""Time columns that need their unit said: ``epoch (ms)``, ``elapsed (s)`` (IMU exports)."""


def _is_clock_name(name: str, unit: str | None) -> bool:
    return name in _CLOCK_NAMES and unit is not None and unit.lower() in _UNIT_NAMES


def _is_time_name(name: str) -> bool:
    base, _, suffix = name.rpartition("_")
    return (
        name in TIME_SECONDS
        or name in TIME_NANOSECONDS
        or name in _TICK_COLUMNS
        or (base in _TIME_BASES and suffix in _UNIT_NAMES)
    )


def likely_unit(step: float) -> str:
    """The unit (``ms``, ``us``, ``ns``) that makes a step of ``step`` "seconds" a sensor's
    (1 kHz to 0.1 Hz, nearest 10 ms), for a hint: a step of 1e7 is 10 ms in ns."""
    units = {"ms": 1e-3, "us": 1e-6, "ns": 1e-9}
    return min(units, key=lambda u: abs(math.log10(max(step * units[u], 1e-300)) + 2.0))


def epoch_unit(median: float) -> str | None:
    """The one unit (``s``, ``ms``, ``us``, ``ns``) whose Unix epoch of 2000-2100 holds a time
    of magnitude ``median``, or None (the four bands do not overlap)."""
    for unit, per_second in (("s", 1.0), ("ms", 1e3), ("us", 1e6), ("ns", 1e9)):
        lo, hi = _EPOCH_SECONDS[0] * per_second, _EPOCH_SECONDS[1] * per_second
        if lo <= median <= hi:
            return unit
    return None


def epoch_note(column: str, unit: str, integers: bool) -> Message:
    """The note of a time unit read off epoch values (:func:`epoch_unit`), with its override."""
    what = "integer times" if integers else "times"
    return Message(
        f"read the {what} of column {column!r} as Unix {unit} (they fall between 2000 and 2100 "
        f"only so); {option('time_unit')} overrides"
    )


def guess_time_unit(name: str, column: str, t_num: Any) -> str:
    """The unit of a time column that declares none: values that are a Unix epoch (2000-2100)
    in exactly one unit are in that unit (floats as integers: ``1.7e18`` is ns); other floats
    are seconds; other integers are refused."""
    kind = getattr(t_num, "dtype", np.dtype(object)).kind
    if len(t_num) < 2 or kind not in "iuf":
        return "s"  # too few samples to time anything, or text (each refused later as such)
    values = np.abs(np.asarray(t_num, dtype=float))
    values = values[np.isfinite(values)]
    median = float(stats.median(values)) if len(values) else 0.0
    unit = epoch_unit(median)
    if unit is not None:
        return unit
    if t_num.dtype.kind not in "iu":
        return "s"
    raise InputError(
        f"{name}: column {column!r} holds integer times around {median:.3g} without a unit: not "
        "seconds, ms, us or ns since 1970 (between 2000 and 2100), so pdmp cannot tell their "
        f"unit; say it with {option('time_unit')} (s, ms, us or ns; or a header such as "
        "'time [ms]' or t_ns)"
    )
