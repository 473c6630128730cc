"""The code base stays ruff clean (the configuration is in pyproject.toml)."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from tests.conftest import REPO


def test_ruff_check_passes() -> None:
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (pip install '.[test]' installs it)")
    res = subprocess.run([ruff, "check", "--no-cache", str(REPO)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
