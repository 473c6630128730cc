"""Figures of SPD profiles (stiffness, damping): the matrix entries, the eigenvalues over time on
a log scale, the affine-invariant error against a demonstration, and the stiffness ellipsoids
``{K u : |u| = 1}`` (semi-axes: the eigenvalues along the eigenvectors) at a few phases.
Headless (Agg), like :mod:`pdmp_cli.io.plot`."""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from pdmp_cli.core.methods import spd

__all__ = ["ELLIPSOID_PHASES", "MatrixSeries", "at_times", "spd_figure"]

ELLIPSOID_PHASES = (0.0, 0.25, 0.5, 0.75)
"""Fractions of a cycle at which the ellipsoids are drawn."""


@dataclass(frozen=True)
class MatrixSeries:
    """A profile to draw: times (m,) s, increasing, and SPD matrices (m, n, n)."""

    label: str
    t_s: np.ndarray
    k: np.ndarray


def at_times(series: MatrixSeries, t: np.ndarray) -> np.ndarray:
    """The matrices of ``series`` at times ``t`` inside its span, entries linearly interpolated
    (a convex combination of SPD matrices is SPD); shape (len(t), n, n)."""
    n = series.k.shape[-1]
    flat = series.k.reshape(len(series.k), n * n)
    out = np.column_stack([np.interp(t, series.t_s, flat[:, j]) for j in range(n * n)])
    return out.reshape(len(t), n, n)


def _error(reproduction: MatrixSeries, demo: MatrixSeries) -> tuple[np.ndarray, np.ndarray]:
    inside = (demo.t_s >= reproduction.t_s[0]) & (demo.t_s <= reproduction.t_s[-1])
    t = demo.t_s[inside]
    if len(t) == 0:
        return t, np.zeros(0)
    return t, spd.distance(at_times(reproduction, t), demo.k[inside])


def _ellipsoid(k: np.ndarray, resolution: int = 24) -> tuple[np.ndarray, ...]:
    """The surface ``K u`` of the unit sphere, as three (r, r) grids."""
    u, v = np.meshgrid(
        np.linspace(0.0, 2.0 * np.pi, resolution), np.linspace(0.0, np.pi, resolution)
    )
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)])
    return tuple(np.tensordot(k, sphere, axes=1))


def spd_figure(
    reproduction: MatrixSeries,
    demo: MatrixSeries | None = None,
    *,
    period_s: float | None = None,
    title: str = "",
) -> Figure:
    """Stacked panels: the entries of the upper triangle; the eigenvalues ``l1..ln`` (log
    scale); with a demonstration, the affine-invariant distance of the reproduction from it
    over the times both cover. Below, for 3 x 3 (2 x 2) matrices, the stiffness ellipsoids
    (ellipses) at the phases :data:`ELLIPSOID_PHASES` of the first cycle (``period_s``, else
    of the reproduction's span), the reproduction's solid and the demonstration's as a
    wireframe (dashed). The demonstration is drawn thick and dashed under the reproduction."""
    n = reproduction.k.shape[-1]
    rows, cols = np.triu_indices(n)
    error = demo is not None
    shapes = n in (2, 3)
    panels = 2 + error
    fig = plt.figure(figsize=(9, 3.0 * panels + 3.2 * shapes), constrained_layout=True)
    grid = fig.add_gridspec(panels + shapes, len(ELLIPSOID_PHASES))
    axes = [fig.add_subplot(grid[0, :])]
    axes += [fig.add_subplot(grid[i, :], sharex=axes[0]) for i in range(1, panels)]
    colours = plt.get_cmap("tab10").colors
    for e, (i, j) in enumerate(zip(rows, cols, strict=True)):
        colour = colours[e % len(colours)]
        if demo is not None:
            axes[0].plot(demo.t_s, demo.k[:, i, j], "--", color=colour, lw=2.4, alpha=0.6)
        axes[0].plot(
            reproduction.t_s, reproduction.k[:, i, j], "-", color=colour, lw=1.0,
            label=f"k{i + 1}{j + 1}",
        )  # fmt: skip
    axes[0].set_ylabel("entries")
    axes[0].legend(loc="upper right", fontsize="x-small", ncol=min(6, len(rows)))
    series = ([(demo, "--", 2.4)] if demo is not None else []) + [(reproduction, "-", 1.0)]
    for s, style, width in series:
        lam = np.linalg.eigvalsh(s.k)
        for i in range(n):
            axes[1].semilogy(
                s.t_s, lam[:, i], style, color=colours[i % len(colours)], lw=width,
                label=f"l{i + 1} {s.label}",
            )  # fmt: skip
    axes[1].set_ylabel("eigenvalues (log)")
    axes[1].legend(loc="upper right", fontsize="x-small", ncol=2)
    if error:
        t_err, err = _error(reproduction, demo)  # type: ignore[arg-type]
        axes[2].plot(t_err, err, "-", color="tab:orange", lw=1.0, label="affine-invariant")
        axes[2].set_ylabel("error")
        axes[2].legend(loc="upper right", fontsize="x-small")
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("t (s)")
    if shapes:
        _draw_shapes(fig, grid, panels, reproduction, demo, period_s)
    if title:
        fig.suptitle(title)
    return fig


def _draw_shapes(
    fig: Figure,
    grid,
    row: int,
    reproduction: MatrixSeries,
    demo: MatrixSeries | None,
    period_s: float | None,
) -> None:
    t0 = float(reproduction.t_s[0])
    span = float(reproduction.t_s[-1] - t0)
    cycle = period_s if period_s is not None and period_s <= span else span
    times = np.array([t0 + f * cycle for f in ELLIPSOID_PHASES])
    repro_k = at_times(reproduction, times)
    demo_k = None
    if demo is not None and demo.t_s[0] <= times[0] and times[-1] <= demo.t_s[-1]:
        demo_k = at_times(demo, times)
    reach = float(np.max(np.linalg.eigvalsh(repro_k)))
    if demo_k is not None:
        reach = max(reach, float(np.max(np.linalg.eigvalsh(demo_k))))
    n = repro_k.shape[-1]
    for j, (t, k) in enumerate(zip(times, repro_k, strict=True)):
        if n == 3:
            ax = fig.add_subplot(grid[row, j], projection="3d")
            ax.plot_surface(*_ellipsoid(k), color="tab:blue", alpha=0.35, linewidth=0)
            if demo_k is not None:
                ax.plot_wireframe(*_ellipsoid(demo_k[j], 12), color="0.2", lw=0.5, linestyle="--")
            for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
                setter(-reach, reach)
            ax.set_box_aspect((1, 1, 1))
            ax.tick_params(labelsize="xx-small")
        else:
            ax = fig.add_subplot(grid[row, j])
            circle = np.linspace(0.0, 2.0 * np.pi, 200)
            unit = np.stack([np.cos(circle), np.sin(circle)])
            ax.plot(*(k @ unit), "-", color="tab:blue")
            if demo_k is not None:
                ax.plot(*(demo_k[j] @ unit), "--", color="0.2", lw=1.6)
            ax.set_xlim(-reach, reach)
            ax.set_ylim(-reach, reach)
            ax.set_aspect("equal")
            ax.tick_params(labelsize="x-small")
        ax.set_title(f"t = {t:.3g} s (phase {ELLIPSOID_PHASES[j]:g})", fontsize="small")
