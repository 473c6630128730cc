"""Shared fixtures: synthetic demonstrations written as real CSV files, and the real recordings."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.rotations import quaternion as quat

REPO = Path(__file__).resolve().parents[1]
REAL_DATA = Path(os.environ.get("PDMP_REAL_DATA", REPO.parent / "shared" / "real_data"))


def write_csv(path: Path, t: np.ndarray, q_wxyz: np.ndarray, header: str = "t,qw,qx,qy,qz") -> Path:
    """Write ``t`` and ``q`` (w x y z) as a CSV with the given column names (in that order)."""
    names = header.split(",")
    cols = {"w": q_wxyz[:, 0], "x": q_wxyz[:, 1], "y": q_wxyz[:, 2], "z": q_wxyz[:, 3]}
    table = [t] + [cols[n[-1].lower()] for n in names[1:]]
    np.savetxt(path, np.column_stack(table), fmt="%.17g", delimiter=",", header=header, comments="")
    return path


@pytest.fixture
def wiping_motion() -> synthetic.PeriodicMotion:
    return synthetic.wiping(period_s=2.0)


@pytest.fixture
def wiping_csv(tmp_path: Path, wiping_motion: synthetic.PeriodicMotion) -> Path:
    """One closed cycle, 400 samples at 200 Hz."""
    t = np.arange(400) / 200.0
    return write_csv(tmp_path / "wiping.csv", t, wiping_motion.q_wxyz(t))


def rotate_by(q: np.ndarray, angle: float, seed: int = 0) -> np.ndarray:
    """``q`` rotated by ``angle`` rad about a random axis (world frame)."""
    axis = np.random.default_rng(seed).normal(size=3)
    axis /= np.linalg.norm(axis)
    return quat.multiply(quat.exp(0.5 * angle * axis), q)


@pytest.fixture
def real_data() -> Path:
    if not REAL_DATA.is_dir():
        pytest.skip(f"real recordings not found at {REAL_DATA} (set PDMP_REAL_DATA)")
    return REAL_DATA


def documents() -> str:
    """The README and every page of docs/, one text: where the tests find the blocks and tables
    the documentation holds (generated tables, the ROS examples), wherever they live."""
    pages = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    return "\n".join(page.read_text() for page in pages)


def assert_one_run(pieces: np.ndarray, whole: np.ndarray) -> None:
    """Pieces of a streamed rollout against the whole: the same bits with the compiled kernels;
    on the reference paths (``PDMP_KERNELS=python``) within 1e-11 of the largest value, as the
    reference recurrence is an FFT convolution whose rounding depends on its length."""
    from pdmp_cli.core import native

    if native.kernels() is not None:
        np.testing.assert_array_equal(pieces, whole)
    else:
        np.testing.assert_allclose(pieces, whole, rtol=0, atol=1e-11 * np.abs(whole).max())
