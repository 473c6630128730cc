"""Figures like the paper's Fig. 3: quaternion components, angular velocity and acceleration, and
the norm deviation, demonstration dashed and reproduction solid. Headless (Agg)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.io.atomic import write_atomic

__all__ = [
    "FORMATS",
    "Series",
    "convergence_figure",
    "follow_figure",
    "frequency_figure",
    "orientation_figure",
    "save_figure",
    "tracking_error",
]

FORMATS = ("png", "svg", "pdf")
_COMPONENTS = ("w", "x", "y", "z")
_AXES = ("x", "y", "z")
_COLOURS = ("tab:red", "tab:green", "tab:blue")


@dataclass(frozen=True)
class Series:
    """A trajectory to draw: times (s), quaternions (n, 4) w x y z, optional omega (n, 3) rad/s."""

    label: str
    t_s: np.ndarray
    q_wxyz: np.ndarray
    omega: np.ndarray | None = None
    p_xyz: np.ndarray | None = None

    def angular_velocity(self) -> np.ndarray:
        if self.omega is not None:
            return self.omega
        return quat.angular_velocity(self.t_s, self.q_wxyz)


def tracking_error(reproduction: Series, demo: Series) -> tuple[np.ndarray, np.ndarray]:
    """Geodesic distance (rad) of the reproduction, slerped to the demonstration's times, from
    the demonstration, over the times both cover: ``(t_s, error)``."""
    inside = (demo.t_s >= reproduction.t_s[0]) & (demo.t_s <= reproduction.t_s[-1])
    t = demo.t_s[inside]
    if len(t) == 0:
        return t, np.zeros(0)
    at = quat.slerp_resample(reproduction.t_s, reproduction.q_wxyz, t)
    return t, quat.geodesic_distance(at, demo.q_wxyz[inside])


def orientation_figure(
    reproduction: Series,
    demo: Series | None = None,
    title: str = "",
    spread_rad: float | None = None,
) -> Figure:
    """Stacked panels: qw, qx, qy, qz, angular velocity, angular acceleration, | |q| - 1 |; with a
    demonstration, the error of the reproduction against it over time (rad), with the
    demonstration's cycle spread ``spread_rad`` (the floor of any fixed-period model) drawn as a
    level; with positions, a position panel and the 3-D path.

    The demonstration is drawn thick and dashed under the thin solid reproduction, so it stays
    visible where the two coincide; its signs are aligned to the reproduction's first sample.
    """
    pose = reproduction.p_xyz is not None
    error = demo is not None
    rows = 7 + error + pose
    fig = plt.figure(figsize=(8, 12 + 1.7 * error + 5.6 * pose), constrained_layout=True)
    grid = fig.add_gridspec(rows + pose, 1, height_ratios=[1.0] * rows + [3.5] * pose)
    axes = [fig.add_subplot(grid[0])]
    axes += [fig.add_subplot(grid[i], sharex=axes[0]) for i in range(1, rows)]
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    if demo is not None and float(demo.q_wxyz[0] @ reproduction.q_wxyz[0]) < 0.0:
        demo = Series(demo.label, demo.t_s, -demo.q_wxyz, demo.omega, demo.p_xyz)
    for i, comp in enumerate(_COMPONENTS):
        ax = axes[i]
        if demo is not None:
            ax.plot(demo.t_s, demo.q_wxyz[:, i], "--", color="0.35", lw=2.6, label=demo.label)
        ax.plot(
            reproduction.t_s,
            reproduction.q_wxyz[:, i],
            "-",
            color="tab:blue",
            lw=1.1,
            label=reproduction.label,
        )
        ax.set_ylabel(f"q{comp}")
    axes[0].legend(loc="upper right", fontsize="small")
    series = ([(demo, "--", 2.4)] if demo is not None else []) + [(reproduction, "-", 1.0)]
    for s, style, width in series:
        omega = s.angular_velocity()
        alpha = np.gradient(omega, s.t_s, axis=0)
        for j, axis in enumerate(_AXES):
            axes[4].plot(
                s.t_s, omega[:, j], style, color=_COLOURS[j], lw=width, label=f"ω{axis} {s.label}"
            )
            axes[5].plot(s.t_s, alpha[:, j], style, color=_COLOURS[j], lw=width)
    axes[4].set_ylabel("ω (rad/s)")
    axes[4].legend(loc="upper right", fontsize="x-small", ncol=2)
    axes[5].set_ylabel("ω̇ (rad/s²)")
    norm_dev = np.abs(np.linalg.norm(reproduction.q_wxyz, axis=1) - 1.0)
    axes[6].plot(reproduction.t_s, norm_dev, "-", color="tab:purple")
    axes[6].set_ylabel("| ‖q‖ − 1 |")
    axes[6].set_xlabel("t (s)")
    axes[6].ticklabel_format(axis="y", style="sci", scilimits=(0, 0))
    if error:
        ax = axes[7]
        t_err, err = tracking_error(reproduction, demo)  # type: ignore[arg-type]
        ax.plot(t_err, err, "-", color="tab:orange", lw=1.0, label="reproduction vs demonstration")
        if spread_rad is not None:
            ax.axhline(
                spread_rad, ls=":", color="0.3", label=f"cycle spread {spread_rad:.3g} rad RMS"
            )
        ax.set_ylabel("error (rad)")
        ax.legend(loc="upper right", fontsize="x-small")
        axes[6].set_xlabel("")
        ax.set_xlabel("t (s)")
    if pose:
        ax = axes[7 + error]
        for j, axis in enumerate(_AXES):
            ax.plot(
                reproduction.t_s,
                reproduction.p_xyz[:, j],
                "-",
                color=_COLOURS[j],
                label=f"{axis} {reproduction.label}",
            )
            if demo is not None and demo.p_xyz is not None:
                ax.plot(demo.t_s, demo.p_xyz[:, j], "--", color=_COLOURS[j])
        ax.set_ylabel("p (m)")
        ax.legend(loc="upper right", fontsize="x-small", ncol=3)
        axes[6 + error].set_xlabel("")
        ax.set_xlabel("t (s)")
        path3d = fig.add_subplot(grid[rows], projection="3d")
        path3d.plot(*reproduction.p_xyz.T, "-", color="tab:blue", label=reproduction.label)
        if demo is not None and demo.p_xyz is not None:
            path3d.plot(*demo.p_xyz.T, "--", color="black", label=demo.label)
        for j, setter in enumerate((path3d.set_xlim, path3d.set_ylim, path3d.set_zlim)):
            lo, hi = float(reproduction.p_xyz[:, j].min()), float(reproduction.p_xyz[:, j].max())
            if hi - lo < 1e-3:  # a flat axis: a 1 cm window, not an offset label on noise
                setter((lo + hi) / 2 - 5e-3, (lo + hi) / 2 + 5e-3)
        path3d.set_xlabel("x (m)")
        path3d.set_ylabel("y (m)")
        path3d.set_zlabel("z (m)")
        path3d.legend(loc="upper left", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig: Figure, path: str) -> None:
    """Write ``fig`` atomically; the format follows the suffix (png, svg or pdf)."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise InputError(f"{path}: expected a .png, .svg or .pdf file name, got '.{fmt}'")
    try:
        write_atomic(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=120))
    finally:
        plt.close(fig)


def frequency_figure(t_s: np.ndarray, frequency_hz: np.ndarray, title: str = "") -> Figure:
    """The adaptive oscillator's frequency over time (the paper's Fig. 4, bottom panel)."""
    fig, ax = plt.subplots(1, 1, figsize=(8, 3), constrained_layout=True)
    ax.plot(t_s, frequency_hz, "-", color="tab:blue", label="oscillator frequency")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("frequency (Hz)")
    ax.legend(loc="lower right", fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def follow_figure(
    followed: Series,
    frequency_hz: np.ndarray,
    demo: Series | None = None,
    title: str = "",
    locked: np.ndarray | None = None,
) -> Figure:
    """The paper's Fig. 4 layout: the four quaternion components as demonstrated (dashed) and
    followed or learned (solid), and the played frequency; the rows where ``locked`` (n,) is
    true are shaded green on every axis."""
    fig = plt.figure(figsize=(8, 9), constrained_layout=True)
    grid = fig.add_gridspec(5, 1)
    axes = [fig.add_subplot(grid[0])]
    axes += [fig.add_subplot(grid[i], sharex=axes[0]) for i in range(1, 5)]
    if demo is not None and float(demo.q_wxyz[0] @ followed.q_wxyz[0]) < 0.0:
        demo = Series(demo.label, demo.t_s, -demo.q_wxyz, demo.omega, demo.p_xyz)
    for i, comp in enumerate(_COMPONENTS):
        ax = axes[i]
        if demo is not None:
            # Wide and grey under the followed line, so both show where they coincide.
            ax.plot(demo.t_s, demo.q_wxyz[:, i], "-", color="0.6", lw=3.0, label=demo.label)
        ax.plot(
            followed.t_s, followed.q_wxyz[:, i], "-", color="tab:blue", lw=1.0, label=followed.label
        )
        ax.set_ylabel(f"q{comp}")
        ax.tick_params(labelbottom=False)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[4].plot(followed.t_s, frequency_hz, "-", color="tab:red")
    axes[4].set_ylabel("frequency (Hz)")
    if locked is not None:
        _shade_spans(axes, followed.t_s, np.asarray(locked) > 0.5)
    axes[4].set_xlabel("t (s)")
    if title:
        fig.suptitle(title)
    return fig


def _shade_spans(axes, t_s: np.ndarray, on: np.ndarray) -> None:
    """Shade the time spans where ``on`` holds (a row's span runs to the next row)."""
    if not on.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[False], on, [False]]).astype(np.int8)))
    ends = np.append(t_s, t_s[-1])
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2], strict=True)):
        for i, ax in enumerate(axes):
            label = "locked" if (k == 0 and i == 0) else None
            ax.axvspan(t_s[a], ends[b], color="tab:green", alpha=0.12, lw=0, label=label)
    axes[0].legend(loc="upper right", fontsize="small")


def convergence_figure(
    t_s: np.ndarray, distances: list[np.ndarray], labels: list[str], title: str = ""
) -> Figure:
    """Geodesic distance (rad) of each rollout to the limit cycle over time, log scale."""
    fig, ax = plt.subplots(1, 1, figsize=(8, 4), constrained_layout=True)
    for d, label in zip(distances, labels, strict=True):
        ax.semilogy(t_s, np.maximum(d, 1e-16), "-", label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance to the limit cycle (rad)")
    if len(labels) <= 12:
        ax.legend(loc="upper right", fontsize="x-small", ncol=2)
    if title:
        ax.set_title(title)
    return fig
