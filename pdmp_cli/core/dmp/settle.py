"""Settling a fitted DMP on its limit cycle: what every method does after solving its weights.

A fit's phase-0 state comes from the smoothed demonstration, which is not quite on the DMP's
own limit cycle. :func:`settle` rolls a few cycles out from it and returns where the last one
starts: later rollouts begin there (on the cycle itself), and the last cycle is what the
training errors are measured on.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

import numpy as np

__all__ = ["DIAGNOSTIC_CYCLES", "SETTLED", "settle", "settled"]

DIAGNOSTIC_CYCLES = 3
"""Most cycles rolled out after fitting; the last one is compared with the demonstration. Two
when the second starts where the first did, to :data:`SETTLED` (with the default gains the
transformation system contracts by about ``exp(-pi alpha_z)`` a cycle: one cycle settles it)."""

SETTLED = 1e-12
"""Largest change of the phase-0 state (relative to its size, from 1) from one rolled-out cycle
to the next that counts as the limit cycle."""

R = TypeVar("R")


def settled(states: Sequence[np.ndarray | None], per_cycle: int) -> bool:
    """Whether rolled-out states (each (n, d), None for a part the model lacks) are back, a
    cycle later (sample ``2 per_cycle``), at the state they started their second cycle in
    (sample ``per_cycle``), to :data:`SETTLED` of their size (from 1)."""
    a, b = per_cycle, 2 * per_cycle
    for x in states:
        if x is not None:
            size = max(1.0, float(np.max(np.abs(x[b]))))
            if not float(np.max(np.abs(x[b] - x[a]))) <= SETTLED * size:
                return False
    return True


def settle(
    roll_out: Callable[[int], R], per_cycle: int, states: Callable[[R], Sequence[np.ndarray | None]]
) -> tuple[R, int]:
    """Roll two cycles of ``per_cycle`` samples out (``roll_out(n_samples)``), or
    :data:`DIAGNOSTIC_CYCLES` when the second did not start on the limit cycle (``states`` of a
    rollout: the arrays :func:`settled` compares); returns the rollout and the sample its last
    cycle starts at."""
    cycles = 2
    roll = roll_out(cycles * per_cycle + 1)
    if not settled(states(roll), per_cycle):
        cycles = DIAGNOSTIC_CYCLES
        roll = roll_out(cycles * per_cycle + 1)
    return roll, (cycles - 1) * per_cycle
