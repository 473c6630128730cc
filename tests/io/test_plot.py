"""Figures: content checked on the figure object, files checked as real images."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from pdmp_cli.core import quaternion as quat
from pdmp_cli.core.errors import InputError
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
