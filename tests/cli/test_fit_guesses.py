"""What ``pdmp fit`` guesses, and what it says when a guess of the user's looks wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cli.test_follow_cli import run
from tests.conftest import REPO


@pytest.mark.parametrize("period", ["0.75", "0.4"])
def test_a_wrong_period_is_blamed_not_the_data(tmp_path: Path, period: str) -> None:
    """The 0.8 s shaking sample with --period 0.75 or 0.4: pdmp's own estimate fits over 100x
    better, and the warning says so instead of suggesting the data drifts."""
    demo = str(REPO / "sample_data" / "shaking.csv")
    res = run("fit", demo, "--period", period, "-o", str(tmp_path / "m.json"))
    err = res.stderr.decode()
    assert res.returncode == 0, err
    assert f"the given period, {period} s, fits" in err and "pdmp's own estimate, 0.8" in err
    assert "no fixed-period model does better" not in err
    right = run("fit", demo, "--period", "0.8", "-o", str(tmp_path / "m.json"))
    assert b"warning" not in right.stderr
