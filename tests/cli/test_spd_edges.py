"""SPD inputs at their edges: a profile given a period it cannot hold, a header with no rows, a
demonstration of another size, and an output larger than the disk: one-line refusals."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import pdmp_cli as pdmp
from tests.conftest import REPO

PDMP = [sys.executable, "-m", "pdmp_cli"]
PROFILE = REPO / "sample_data" / "stiffness.csv"


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*PDMP, *args], cwd=cwd, capture_output=True, text=True)


@pytest.mark.parametrize("period", [0, -0.0, float("nan"), float("inf"), "2", 1e9, True])
def test_an_spd_fit_refuses_a_period_out_of_bounds(period) -> None:
    profile = pdmp.read_spd_profile(PROFILE)
    with pytest.raises(pdmp.PdmpError, match=r"^period: expected a number in \[0.001, 1e\+06\]"):
        pdmp.fit(profile, method="spd", period=period)


def test_an_spd_period_longer_than_the_profile_is_refused(tmp_path: Path) -> None:
    res = run("fit", str(PROFILE), "--method", "spd", "--period", "100", "-o", "m.json",
              cwd=tmp_path)  # fmt: skip
    assert res.returncode == 3
    assert "period: 100 s is longer than the profile (8 s with one step)" in res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "m.json").exists()


def test_spd_headers_without_rows_and_other_sizes_are_refused(tmp_path: Path) -> None:
    (tmp_path / "hdr.csv").write_text(PROFILE.read_text().splitlines()[0] + "\n")
    assert run("fit", str(PROFILE), "--method", "spd", "-o", "m.json", cwd=tmp_path).returncode == 0
    check = run("check", "hdr.csv", cwd=tmp_path)
    assert check.returncode == 3 and "hdr.csv: no samples to check (a header only)" in check.stderr
    plot = run("plot", "m.json", "--demo", "hdr.csv", "-o", "p.png", cwd=tmp_path)
    assert plot.returncode == 3 and "expected at least 2 samples to draw, got 0" in plot.stderr
    two = tmp_path / "two.csv"
    rows = ["t,k11,k12,k22", *(f"{i / 100},{2 + (i % 7) / 10},0.1,3" for i in range(50))]
    two.write_text("\n".join(rows) + "\n")
    plot = run("plot", "m.json", "--demo", "two.csv", "-o", "p.png", cwd=tmp_path)
    assert plot.returncode == 3, plot.stderr
    assert "holds 2 x 2 matrices; m.json is a model of 3 x 3 ones" in plot.stderr
    assert not (tmp_path / "p.png").exists()


def test_an_spd_rollout_larger_than_the_disk_is_refused_before_writing(tmp_path: Path) -> None:
    assert run("fit", str(PROFILE), "--method", "spd", "-o", "m.json", cwd=tmp_path).returncode == 0
    res = run("generate", "m.json", "--duration", "1e10", "-o", "big.csv", cwd=tmp_path)
    assert res.returncode == 74, res.stderr
    assert "the output needs at least" in res.stderr and not (tmp_path / "big.csv").exists()
