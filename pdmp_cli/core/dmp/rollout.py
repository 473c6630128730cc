"""A rollout: what is asked (:class:`RolloutSpec`, checked once for single, streamed and batched
rollouts) and what comes out (:class:`Rollout`)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.options import AMPLITUDE, CYCLES, DURATION, FREQUENCY_SCALE, RATE, REPLAY_PERIOD

__all__ = [
    "AMPLITUDE",
    "CYCLES",
    "DURATION",
    "FREQUENCY_SCALE",
    "MAX_ROLLOUT_SAMPLES",
    "RATE",
    "REPLAY_PERIOD",
    "Rollout",
    "RolloutSpec",
    "check_positive",
]


MAX_ROLLOUT_SAMPLES = 50_000_000
"""Most samples :meth:`PeriodicQuaternionDmp.rollout` computes in one piece (~4 GB of arrays);
:meth:`~PeriodicQuaternionDmp.rollout_stream` has no limit."""


def check_positive(value: float, name: str) -> float:
    number = isinstance(value, (int, float, np.floating, np.integer))
    if isinstance(value, bool) or not (number and np.isfinite(value) and value > 0):
        raise InputError(f"{name}: expected a finite positive number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class RolloutSpec:
    """A checked rollout request, in the model's own units.

    Attributes
    ----------
    n_samples : int, samples at ``t = (first_sample + k) dt``
    dt : float, output step, seconds
    period_s : float, the period played (the model's divided by the frequency scale), seconds
    amplitude : float, the factor on ``A_r``
    substeps : int, integration steps per output sample
    first_sample : int, samples before this piece (a continued rollout)
    """

    n_samples: int
    dt: float
    period_s: float
    amplitude: float
    substeps: int
    first_sample: int = 0

    @property
    def big_omega(self) -> float:
        """Angular frequency ``Omega = 2 pi / period`` of the phase, rad/s."""
        return 2.0 * np.pi / self.period_s

    @property
    def first_step(self) -> int:
        """Integration steps before this piece (where the forcing phase carries on)."""
        return self.first_sample * self.substeps

    @property
    def t_s(self) -> np.ndarray:
        """The output times, seconds from phase 0."""
        return (self.first_sample + np.arange(self.n_samples)) * self.dt


@dataclass(frozen=True)
class Rollout:
    """A generated trajectory.

    Attributes
    ----------
    t_s : ndarray, shape (n,), seconds from phase 0
    q_wxyz : ndarray, shape (n, 4), unit quaternions, w x y z, sign-continuous
    omega : ndarray, shape (n, 3), world-frame angular velocity, rad/s
    velocity : ndarray, shape (n, 3), the method's internal velocity state in phase units
        (RMP: ``z = zeta_dot / Omega``; QP: ``eta = omega / Omega``)
    p_xyz : ndarray, shape (n, 3), or None: positions (metres) of a pose model
    p_velocity : ndarray, shape (n, 3), or None: their phase velocities ``p_dot / Omega``
    stiffness : SpdRollout or None: the stiffness profile a model carries, at the same times
        (:class:`pdmp_cli.core.methods.spd.SpdRollout`)
    """

    t_s: np.ndarray
    q_wxyz: np.ndarray
    omega: np.ndarray
    velocity: np.ndarray
    p_xyz: np.ndarray | None = None
    p_velocity: np.ndarray | None = None
    stiffness: Any = None

    def tail(self, start: int) -> Rollout:
        """The samples from index ``start`` on."""
        values = []
        for f in fields(self):
            a = getattr(self, f.name)
            if a is not None and not isinstance(a, np.ndarray):  # a profile: each of its arrays
                a = type(a)(*(getattr(a, g.name)[start:] for g in fields(a)))
            elif a is not None:
                a = a[start:]
            values.append(a)
        return Rollout(*values)
