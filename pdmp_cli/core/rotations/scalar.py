"""Quaternion maps on plain floats, for loops that take one sample at a time (a follower's row).

The same maps as :mod:`pdmp_cli.core.rotations.quaternion` (w x y z, Hamilton product), without
numpy's per-call cost on 4-vectors; ``tests/core/test_quaternion.py`` holds each equal to its array
twin.
"""

from __future__ import annotations

import math

__all__ = ["exp_times", "log_relative", "tangent_angular_velocity"]

Quat = tuple[float, float, float, float]
Vec = tuple[float, float, float]


def log_relative(q: Quat, c: Quat) -> Vec:
    """``Log(q * conj(c))`` (norm in [0, pi])."""
    qw, qx, qy, qz = q
    cw, cx, cy, cz = c
    rw = qw * cw + qx * cx + qy * cy + qz * cz
    rx = -qw * cx + qx * cw - qy * cz + qz * cy
    ry = -qw * cy + qx * cz + qy * cw - qz * cx
    rz = -qw * cz - qx * cy + qy * cx + qz * cw
    n = math.sqrt(rx * rx + ry * ry + rz * rz)
    k = math.atan2(n, rw) / n if n > 0.0 else 1.0
    return (k * rx, k * ry, k * rz)


def exp_times(y: Vec, mu: Quat) -> Quat:
    """``Exp(y) * mu``."""
    yx, yy, yz = y
    n = math.sqrt(yx * yx + yy * yy + yz * yz)
    s = math.sin(n) / n if n > 1e-8 else 1.0 - n * n / 6.0
    ew, ex, ey, ez = math.cos(n), s * yx, s * yy, s * yz
    mw, mx, my, mz = mu
    return (
        ew * mw - ex * mx - ey * my - ez * mz,
        ew * mx + ex * mw + ey * mz - ez * my,
        ew * my - ex * mz + ey * mw + ez * mx,
        ew * mz + ex * my - ey * mx + ez * mw,
    )


def tangent_angular_velocity(y: Vec, y_dot: Vec) -> Vec:
    """World angular velocity of ``Exp(y) * mu`` (constant ``mu``): ``J_l(2 y) 2 y_dot``, as
    :func:`pdmp_cli.core.rotations.quaternion.angular_velocity_from_tangent`."""
    rx, ry, rz = 2.0 * y[0], 2.0 * y[1], 2.0 * y[2]
    vx, vy, vz = 2.0 * y_dot[0], 2.0 * y_dot[1], 2.0 * y_dot[2]
    t2 = rx * rx + ry * ry + rz * rz
    theta = math.sqrt(t2)
    if theta < 1e-4:
        a, b = 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    else:
        a = (1.0 - math.cos(theta)) / t2
        b = (theta - math.sin(theta)) / (t2 * theta)
    cx, cy, cz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
    dx, dy, dz = ry * cz - rz * cy, rz * cx - rx * cz, rx * cy - ry * cx
    return (vx + a * cx + b * dx, vy + a * cy + b * dy, vz + a * cz + b * dz)
