"""Figures: content checked on the figure object, files checked as real images."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.io.plot import Series, orientation_figure, save_figure

T = np.linspace(0, 2, 200)
Q = quat.exp(np.column_stack([0.3 * np.sin(np.pi * T), 0.2 * np.cos(np.pi * T), 0 * T]))


def test_figure_has_the_papers_panels_with_demo_dashed() -> None:
    fig = orientation_figure(Series("repro", T, Q), Series("demo", T, -Q), spread_rad=0.01)
    axes = fig.axes
    assert [a.get_ylabel() for a in axes] == [
        "qw",
        "qx",
        "qy",
        "qz",
        "ω (rad/s)",
        "ω̇ (rad/s²)",
        "| ‖q‖ − 1 |",
        "error (rad)",
    ]
    for i in range(4):
        dashed, solid = axes[i].get_lines()
        assert solid.get_linestyle() == "-" and dashed.get_linestyle() == "--"
        np.testing.assert_allclose(solid.get_ydata(), Q[:, i])
        # The demo's sign is aligned to the reproduction before drawing.
        np.testing.assert_allclose(dashed.get_ydata(), Q[:, i])
        # Drawn first, thicker: visible under the reproduction where the two coincide.
        assert dashed.get_linewidth() > 2 * solid.get_linewidth()
    assert len(axes[4].get_lines()) == 6  # 3 axes x (reproduction, demo)
    assert max(axes[6].get_lines()[0].get_ydata()) < 1e-15
    error, level = axes[7].get_lines()
    assert max(error.get_ydata()) < 1e-12  # the two coincide
    assert list(level.get_ydata()) == [0.01, 0.01]
    assert "cycle spread 0.01 rad" in level.get_label()


def test_error_panel_measures_the_reproduction_against_the_demo() -> None:
    """The error is the geodesic distance at the demonstration's times, over the span both
    cover (the reproduction slerped there)."""
    off = quat.multiply(quat.exp(np.array([0.05, 0.0, 0.0])), Q)  # 0.1 rad away
    fig = orientation_figure(Series("repro", T[:150], Q[:150]), Series("demo", T[::2], off[::2]))
    (error,) = fig.axes[7].get_lines()
    np.testing.assert_allclose(error.get_ydata(), 0.1, atol=1e-12)
    assert error.get_xdata()[-1] <= T[149]


@pytest.mark.parametrize("suffix", ["png", "svg", "pdf"])
def test_save_writes_a_real_file_atomically(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"fig.{suffix}"
    save_figure(orientation_figure(Series("repro", T, Q)), str(path))
    data = path.read_bytes()
    magic = {"png": b"\x89PNG", "svg": b"<?xml", "pdf": b"%PDF"}[suffix]
    assert data.startswith(magic)
    if suffix == "png":
        assert matplotlib.image.imread(str(path)).shape[0] > 500
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temp file left behind


def test_unknown_format_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"expected a \.png, \.svg or \.pdf"):
        save_figure(orientation_figure(Series("r", T, Q)), str(tmp_path / "fig.bmp"))
    assert not list(tmp_path.iterdir())


def test_pose_figure_adds_a_position_panel() -> None:
    p = np.column_stack([T, 2 * T, 0 * T])
    fig = orientation_figure(Series("repro", T, Q, p_xyz=p), Series("demo", T, Q, p_xyz=p))
    assert len(fig.axes) == 10 and fig.axes[8].get_ylabel() == "p (m)"
    assert fig.axes[7].get_ylabel() == "error (rad)"
    assert len(fig.axes[8].get_lines()) == 6
    path3d = fig.axes[9]
    assert path3d.name == "3d" and len(path3d.get_lines()) == 2  # reproduction and demo paths


def _profile(n: int, t: np.ndarray, offset: float = 0.0) -> np.ndarray:
    from pdmp_cli import synthetic

    if n == 3:
        return synthetic.stiffness().k(t + offset)
    phi = 2 * np.pi * (t + offset) / 2.0
    lam = np.exp(np.column_stack([np.sin(phi + i) + i for i in range(n)]))
    return np.stack([np.diag(row) for row in lam])


@pytest.mark.parametrize("n", [2, 3, 4])
def test_spd_figure_draws_entries_eigenvalues_error_and_ellipsoids(n: int) -> None:
    from pdmp_cli.core.methods import spd
    from pdmp_cli.io.spd_plot import ELLIPSOID_PHASES, MatrixSeries, spd_figure

    t = np.linspace(0.0, 4.0, 401)
    truth = _profile(n, t)
    off = np.diag(np.full(n, np.exp(0.05)))  # 0.05 sqrt(n) away from a diagonal matrix
    repro = MatrixSeries("repro", t, off @ truth)  # diagonal scaling commutes with diagonals
    fig = spd_figure(repro, MatrixSeries("demo", t[::2], truth[::2]), period_s=2.0)
    entries, eig, err = fig.axes[:3]
    labels = [a.get_ylabel() for a in (entries, eig, err)]
    assert labels == ["entries", "eigenvalues (log)", "error"]
    rows, cols = np.triu_indices(n)
    solid = [line for line in entries.get_lines() if line.get_linestyle() == "-"]
    assert len(solid) == len(rows)  # one per entry of the upper triangle
    np.testing.assert_allclose(solid[-1].get_ydata(), (off @ truth)[:, rows[-1], cols[-1]])
    assert eig.get_yscale() == "log"
    assert len(eig.get_lines()) == 2 * n  # demonstration and reproduction
    (error,) = err.get_lines()
    if n == 3:  # a general profile: the distance of the scaled matrices is not constant
        expected = spd.distance(off @ truth[::2], truth[::2])
    else:
        expected = np.full(len(t[::2]), 0.05 * np.sqrt(n))
    np.testing.assert_allclose(error.get_ydata(), expected, atol=1e-9)
    shapes = fig.axes[3:]
    assert len(shapes) == (len(ELLIPSOID_PHASES) if n in (2, 3) else 0)
    for ax, f in zip(shapes, ELLIPSOID_PHASES, strict=False):
        assert f"t = {2.0 * f:.3g} s" in ax.get_title()
    if n == 2:  # the ellipse K u of the unit circle: its extent is the largest eigenvalue
        curve = shapes[0].get_lines()[0]
        radius = np.hypot(curve.get_xdata(), curve.get_ydata())
        np.testing.assert_allclose(radius.max(), np.linalg.eigvalsh(off @ truth[0])[-1], rtol=1e-3)
