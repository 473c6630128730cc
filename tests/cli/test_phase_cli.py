"""``pdmp phase``, ``fit --phase/--regression rls/--online``, generation changes, as processes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.rotations import quaternion as quat
from tests.conftest import REPO, write_csv

PDMP = [sys.executable, "-m", "pdmp_cli"]
SHAKING = REPO / "sample_data" / "shaking.csv"


def run(*args: str, stdin: bytes | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*PDMP, *args], input=stdin, capture_output=True, timeout=300)


def flat(err: bytes) -> str:
    """Usage errors come in a box, wrapped; the words are what matter."""
    return re.sub(r"[\s│╭╮╰╯─]+", " ", err.decode())


def test_phase_prints_the_period() -> None:
    res = run("phase", str(SHAKING))
    assert res.returncode == 0
    text = res.stdout.decode()
    period = r"period 0\.(8000|7999)\d* s, frequency 1\.2(50|49)\d* Hz, confidence 0\.99"
    assert re.search(period, text)


def test_phase_oscillator_track_and_its_plot(tmp_path: Path) -> None:
    track = tmp_path / "track.csv"
    res = run("phase", str(SHAKING), "--oscillator", "-o", str(track))
    assert res.returncode == 0, res.stderr.decode()
    lines = track.read_text().splitlines()
    assert lines[0] == "t,phase,frequency_hz" and len(lines) == 1601
    table = np.loadtxt(lines[1:], delimiter=",")
    assert np.all(np.abs(table[800:, 2] - 1.25) < 0.05)
    fig = tmp_path / "f.png"
    assert run("plot", str(track), "-o", str(fig)).returncode == 0
    assert fig.read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize(
    ("args", "match"), [(["--k", "0"], "--k"), (["--eta", "-1"], "--eta"), (["--m", "-2"], "--m")]
)
def test_phase_bad_parameters(args, match) -> None:
    res = run("phase", str(SHAKING), "--oscillator", *args)
    assert res.returncode == 2 and match in flat(res.stderr)


def test_fit_without_period_estimates_it_and_records_it() -> None:
    res = run("fit", str(SHAKING))
    model = json.loads(res.stdout)
    assert model["state"]["period"] == pytest.approx(0.8, rel=1e-3)
    assert model["diagnostics"]["period_source"] == "estimated"
    assert model["diagnostics"]["period_confidence"] > 0.99
    assert re.search(rb"estimated period 0\.(7999|8000)\d", res.stderr)


def test_fit_with_oscillator_phase_and_rls() -> None:
    model = json.loads(run("fit", str(SHAKING), "--phase", "oscillator").stdout)
    assert model["diagnostics"]["period_source"] == "oscillator"
    assert model["state"]["period"] == pytest.approx(0.8, rel=2e-2)
    rls = json.loads(run("fit", str(SHAKING), "--regression", "rls", "--forgetting", "0.99").stdout)
    assert rls["hyperparameters"]["regression"] == "rls"
    assert rls["hyperparameters"]["forgetting"] == 0.99
    res = run("fit", str(SHAKING), "--regression", "rls", "--forgetting", "1.5")
    assert res.returncode == 2 and "forgetting" in flat(res.stderr)


def test_online_fit_from_a_pipe_with_checkpoints(tmp_path: Path) -> None:
    model = tmp_path / "m.json"
    res = run(
        "fit",
        "-",
        "--online",
        "--checkpoint",
        "2",
        "--period",
        "0.8",
        "-o",
        str(model),
        stdin=SHAKING.read_bytes(),
    )
    assert res.returncode == 0, res.stderr.decode()
    assert res.stderr.count(b"fitted rmp model") == 4  # at 2, 4 and 6 s of data, and at the end
    assert json.loads(model.read_text())["provenance"]["samples"] == 1600
    res = run("fit", "-", "--online", "--checkpoint", "2", stdin=SHAKING.read_bytes())
    assert res.returncode == 2 and "give -o MODEL" in flat(res.stderr)


def test_generation_changes(tmp_path: Path) -> None:
    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(400) / 200.0
    demo = write_csv(tmp_path / "d.csv", t, motion.q_wxyz(t))
    model = tmp_path / "m.json"
    assert run("fit", str(demo), "--method", "qp", "-o", str(model)).returncode == 0

    def gen(*args: str) -> np.ndarray:
        res = run("generate", str(model), *args)
        assert res.returncode == 0, res.stderr.decode()
        return np.loadtxt(res.stdout.decode().splitlines()[1:], delimiter=",")

    fast = gen("--frequency-scale", "2", "--cycles", "2")
    assert len(fast) == 400  # two cycles of 1 s at 200 Hz
    err = quat.geodesic_distance(fast[:, 1:5], motion.q_wxyz(2 * fast[:, 0]))
    assert err.max() < 5e-3
    same = gen("--period", "1", "--cycles", "2")
    np.testing.assert_array_equal(same, fast)
    goal = quat.exp(np.array([0.0, 0.3, 0.0]))
    moved = gen("--goal", ",".join(repr(float(v)) for v in goal))
    assert quat.geodesic_distance(moved[:, 1:5], motion.q_wxyz(moved[:, 0])).min() > 0.1
    wide = gen("--amplitude", "1.3")
    assert len(wide) == 400
    for args, hint in (
        (["--frequency-scale", "0"], "--frequency-scale"),
        (["--frequency-scale", "2", "--period", "1"], "not both"),
        (["--amplitude", "-1"], "--amplitude"),
        (["--goal", "2,0,0,0"], "unit"),
    ):
        res = run("generate", str(model), *args)
        assert res.returncode == 2 and hint in flat(res.stderr)
