"""Fixtures of the command-line tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from tests.conftest import write_csv


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    """A model of the 2 s synthetic wiping cycle, fitted by ``pdmp fit``."""
    tmp = tmp_path_factory.mktemp("follow")
    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(400) / 200.0
    demo = write_csv(tmp / "wiping.csv", t, motion.q_wxyz(t))
    res = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "fit", str(demo), "-o", str(tmp / "model.json")],
        capture_output=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr.decode()
    return tmp / "model.json"
