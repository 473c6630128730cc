"""Classic periodic DMP in R^d (paper eq. 1-5), the building block of RMP-DMP.

Per dimension, with phase ``phi = Omega t``::

    z_dot = Omega (alpha_z (beta_z (g - y) - z) + r f(phi)),    y_dot = Omega z

Everything here works in phase units: with ``y' = dy/dphi`` the fitting target is
``f = (y'' - alpha_z (beta_z (g - y) - y')) / r``, independent of ``Omega`` (docs/equations.md).

Integrators
-----------
``exact``
    The linear part is discretised exactly (matrix exponential) and the input
    ``alpha_z beta_z g + r f(phi)`` is held quadratic over each step (Simpson-like hold through the
    values at the step's start, middle and end). Stable at every rate; the error is that of the
    quadratic hold, far below the basis-fit floor at the demo's own rate.
``euler``
    Explicit Euler, the paper's scheme, kept as the reference (~9e-4 rad at 1000 steps per cycle).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Literal

import numpy as np

from pdmp_cli.core import native
from pdmp_cli.core.dmp.basis import StepForcing

__all__ = ["LinearIntegrator", "forcing_target", "rollout", "step_matrices"]

LinearIntegrator = Literal["exact", "euler"]

_CHUNK = 32768


ACCURATE_STEP = {"exact": None, "euler": 0.1, "rkmk4": 0.5}
"""Largest ``Omega sqrt(alpha_z beta_z) h`` each integrator is stepped at by default, for
accuracy and not only stability (None: any step, the exact linear step of a linear DMP)."""


def auto_substeps(
    integrator: str, alpha_z: float, beta_z: float, period_s: float, dt: float
) -> int:
    """Integration steps per output sample of step ``dt`` (s) that keep a DMP of period
    ``period_s`` within its integrator's :data:`ACCURATE_STEP`: every method's default rule."""
    limit = ACCURATE_STEP[integrator]
    if limit is None:
        return 1
    stiff = 2.0 * np.pi / period_s * np.sqrt(alpha_z * beta_z)
    return max(1, int(np.ceil(stiff * dt / limit)))


def forcing_target(
    y: np.ndarray, dy: np.ndarray, ddy: np.ndarray, goal: np.ndarray, alpha_z: float, beta_z: float
) -> np.ndarray:
    """Forcing values reproducing ``y`` given its phase derivatives ``dy, ddy`` (all (n, d))."""
    return ddy - alpha_z * (beta_z * (goal - y) - dy)


def step_matrices(
    alpha_z: float, beta_z: float, big_omega: float, step_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact one-step maps of ``x = [y, z]`` under a quadratic input hold.

    Returns ``Phi`` (2, 2) and ``Gamma_0, Gamma_mid, Gamma_1`` (2,) such that
    ``x(t + s) = Phi x(t) + Gamma_0 u(t) + Gamma_mid u(t + s/2) + Gamma_1 u(t + s)``
    (``s = step_s``, seconds) exactly when the input ``u`` is quadratic in time over the step.
    Read-only arrays, remembered for the last few arguments (a fit's diagnostic rollout and
    its position part ask for the same ones).
    """
    return _step_matrices(float(alpha_z), float(beta_z), float(big_omega), float(step_s))


@functools.lru_cache(maxsize=16)
def _step_matrices(
    alpha_z: float, beta_z: float, big_omega: float, step_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    f = big_omega * step_s * np.array([[0.0, 1.0], [-alpha_z * beta_z, -alpha_z]])
    g = big_omega * step_s * np.array([0.0, 1.0])
    # Augmented exponential: columns 2..4 give int_0^1 e^{F(1-s)} g s^j / j! ds for j = 0, 1, 2.
    z = np.zeros((5, 5))
    z[:2, :2] = f
    z[:2, 2] = g
    z[2, 3] = 1.0
    z[3, 4] = 1.0
    from pdmp_cli.core.dmp.expm import expm

    e = expm(z)
    phi = e[:2, :2]
    g0, g1, g2 = e[:2, 2], e[:2, 3], 2.0 * e[:2, 4]
    # u(s) = u0 + (-3u0 + 4um - u1) s + (2u0 - 4um + 2u1) s^2 on s in [0, 1].
    out = (phi.copy(), g0 - 3.0 * g1 + 2.0 * g2, 4.0 * g1 - 4.0 * g2, -g1 + 2.0 * g2)
    for a in out:
        a.setflags(write=False)
    return out


def rollout(
    *,
    weights: np.ndarray,
    h_width: float,
    amplitude: np.ndarray,
    goal: np.ndarray,
    alpha_z: float,
    beta_z: float,
    big_omega: float,
    dt: float,
    n_samples: int,
    y0: np.ndarray,
    z0: np.ndarray,
    substeps: int = 1,
    integrator: LinearIntegrator = "exact",
    progress: Callable[[int, int], None] | None = None,
    first_step: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate the periodic DMP from phase ``first_step step_s Omega`` (0 by default), with
    integration steps ``step_s = dt / substeps`` seconds.

    Parameters
    ----------
    weights : ndarray, shape (N, d)
    big_omega : float, rad/s
    dt : float, output sample step, seconds
    n_samples : int, output samples at ``t = k dt``, ``k = 0..n_samples-1``
    y0, z0 : ndarray, shape (d,), state at t = 0 (``z = y_dot / Omega``)
    substeps : int, integration steps per output sample
    progress : callable or None, called as ``progress(steps_done, steps_total)`` after each chunk
    first_step : int, integration steps already taken before ``y0, z0`` (a continued rollout:
        the phase is ``(first_step + k) step_s Omega`` exactly, as in one long run)

    Returns
    -------
    y, z : ndarray, shape (n_samples, d)
    """
    d = weights.shape[1]
    step_s = dt / substeps
    n_steps = (n_samples - 1) * substeps
    y_out = np.empty((n_samples, d))
    z_out = np.empty((n_samples, d))
    y = np.array(y0, dtype=float)
    z = np.array(z0, dtype=float)
    y_out[0], z_out[0] = y, z
    bias = alpha_z * beta_z * np.asarray(goal, dtype=float)
    if integrator == "exact":
        phi_m, c0, cm, c1 = step_matrices(alpha_z, beta_z, big_omega, step_s)
    half_steps = StepForcing(0.5 * step_s * big_omega, weights, h_width, amplitude)
    full_steps = StepForcing(step_s * big_omega, weights, h_width, amplitude)
    fast = native.kernels()
    for start in range(0, n_steps, _CHUNK):
        stop = min(start + _CHUNK, n_steps)
        if integrator == "exact":
            # Input at half steps start .. stop (inclusive): u = alpha beta g + r f(phi).
            u = half_steps(2 * (first_step + start), 2 * (stop - start) + 1) + bias
            if fast is not None:  # the input hold formed inside the compiled recurrence
                states = fast.hold_recurrence(phi_m, (c0, cm, c1), np.stack([y, z]), u)
            else:
                u0, um, u1 = u[0:-1:2], u[1::2], u[2::2]
                v = np.stack([c0[i] * u0 + cm[i] * um + c1[i] * u1 for i in (0, 1)])  # (2, k, d)
                states = _linear_recurrence(phi_m, np.stack([y, z]), v)  # (2, k + 1, d)
            y, z = states[0, -1], states[1, -1]
            if substeps == 1:
                y_out[start + 1 : stop + 1] = states[0, 1:]
                z_out[start + 1 : stop + 1] = states[1, 1:]
            else:
                steps = np.arange(start + 1, stop + 1)
                keep = steps % substeps == 0
                y_out[steps[keep] // substeps] = states[0, 1:][keep]
                z_out[steps[keep] // substeps] = states[1, 1:][keep]
        elif integrator == "euler":
            f = full_steps(first_step + start, stop - start)
            for k in range(stop - start):
                y, z = (
                    y + step_s * big_omega * z,
                    z + step_s * big_omega * (alpha_z * (beta_z * (goal - y) - z) + f[k]),
                )
                step = start + k + 1
                if step % substeps == 0:
                    y_out[step // substeps], z_out[step // substeps] = y, z
        else:
            raise ValueError(f"unknown integrator {integrator!r}")
        if progress is not None:
            progress(stop, n_steps)
    return y_out, z_out


def _linear_recurrence(phi: np.ndarray, x0: np.ndarray, v: np.ndarray) -> np.ndarray:
    """States of ``x_{k+1} = Phi x_k + v_k`` for a stable 2 x 2 ``Phi``, without a Python loop.

    ``x_i = Phi^i x_0 + sum_{j<i} Phi^(i-1-j) v_j``: the forced part is a convolution of the input
    with the powers of ``Phi``, which decay geometrically, so the kernel stops once they are
    below 1e-18 (``Phi`` is the exact step of a stable DMP) and the convolution runs by FFT.

    Parameters
    ----------
    phi : ndarray, shape (2, 2), spectral radius < 1
    x0 : ndarray, shape (2, d)
    v : ndarray, shape (2, k, d)

    Returns
    -------
    ndarray, shape (2, k + 1, d): ``x_0 .. x_k``
    """
    k = v.shape[1]
    powers = [np.eye(2)]
    while len(powers) <= k and np.abs(powers[-1]).max() > 1e-18:
        powers.append(phi @ powers[-1])
    kern = np.stack(powers)  # (m, 2, 2): Phi^0 .. Phi^(m-1)
    m = len(kern)
    size = 1 << int(np.ceil(np.log2(k + m)))
    kf = np.fft.rfft(kern, n=size, axis=0)  # (f, 2, 2)
    vf = np.fft.rfft(v, n=size, axis=1)  # (2, f, d)
    forced = np.fft.irfft(np.einsum("fab,bfd->afd", kf, vf), n=size, axis=1)[:, :k]
    states = np.empty((2, k + 1, v.shape[2]))
    states[:, 0] = x0
    states[:, 1:] = forced
    reach = min(k, m - 1)  # Phi^i x0 for i = 1 .. reach; beyond, below 1e-18
    states[:, 1 : reach + 1] += np.einsum("iab,bd->aid", kern[1 : reach + 1], x0)
    return states


def phase_rk4(
    y: list[float],
    z: list[float],
    forcing: list[list[float]],
    alpha_z: float,
    beta_z: float,
    goal: list[float],
    step: float,
) -> tuple[list[float], list[float]]:
    """Classical Runge-Kutta steps of the DMP *in phase* (``y' = z``, ``z' = alpha_z (beta_z (g -
    y) - z) + f``, ``'`` = d/dphi), on plain floats: a follower's per-row step, where the phase
    advances at a rate that changes from row to row (every term of the DMP is proportional to
    Omega, so in phase it is the same system at any speed).

    ``forcing`` holds ``2 S + 1`` rows of ``d`` values, the forcing term (amplitude included) at
    the phases ``phi0 + j step / 2``; ``S`` steps of ``step`` radians are taken. ``y``, ``z`` and
    ``goal`` have ``d`` entries; returns the new ``y, z``.
    """
    y, z = list(y), list(z)
    ab = alpha_z * beta_z
    hh, h6 = 0.5 * step, step / 6.0
    for s in range(0, len(forcing) - 1, 2):
        f0, fm, f1 = forcing[s], forcing[s + 1], forcing[s + 2]
        for i in range(len(y)):
            yi, zi, gi = y[i], z[i], goal[i]
            k1y, k1z = zi, ab * (gi - yi) - alpha_z * zi + f0[i]
            y2, z2 = yi + hh * k1y, zi + hh * k1z
            k2y, k2z = z2, ab * (gi - y2) - alpha_z * z2 + fm[i]
            y3, z3 = yi + hh * k2y, zi + hh * k2z
            k3y, k3z = z3, ab * (gi - y3) - alpha_z * z3 + fm[i]
            y4, z4 = yi + step * k3y, zi + step * k3z
            k4y, k4z = z4, ab * (gi - y4) - alpha_z * z4 + f1[i]
            y[i] = yi + h6 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            z[i] = zi + h6 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
    return y, z
