"""Several demonstrations of one task make one model."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.api import fit
from pdmp_cli.core.dmp.combine import combine_demonstrations
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import trajectory_from_samples
from pdmp_cli.io.bagwriter import Series, write_recording
from tests.conftest import write_csv

MOTION = synthetic.shaking(period_s=0.8)
DT = 0.005


def copy(seed: int, offset: float, *, period: float = 0.8, cycles: int = 4, noise: float = 0.01):
    """The shaking cycle from phase ``offset`` (rad), ``cycles`` cycles, noise rad per axis."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(cycles * period / DT)) * DT
    q = MOTION.q_at_phase(2.0 * np.pi * t / period + offset)
    q = quat.multiply(quat.exp(0.5 * rng.normal(0.0, noise, (len(t), 3))), q)
    return trajectory_from_samples(t, q)


def cycle_error(model) -> float:
    """Largest distance (rad) of the model's limit cycle from the clean one, best phase shift."""
    n = 720
    cycle = model.rollout(n_samples=8 * n, dt=model.period_ / n).q_wxyz[-n:]
    truth = MOTION.q_at_phase(2.0 * np.pi * np.arange(n) / n)
    return min(
        float(quat.geodesic_distance(cycle, np.roll(truth, -s, axis=0)).max()) for s in range(n)
    )


OFFSETS = (0.0, 1.3, -2.2)


@pytest.mark.parametrize("method", ["rmp", "qp"])
def test_three_noisy_copies_beat_each_one(method: str) -> None:
    demos = [copy(seed, off) for seed, off in zip((1, 2, 3), OFFSETS, strict=True)]
    singles = [cycle_error(fit(d, method=method)) for d in demos]
    model = fit(demos, method=method)
    combined = cycle_error(model)
    # Measured (rmp): 4.9, 3.9, 4.1 mrad alone; 3.2 mrad together.
    assert combined < min(singles)
    assert model.period_ == pytest.approx(0.8, rel=1e-3)
    assert model.fit_report_.period_source == "estimated"
    assert model.fit_report_.samples == sum(len(d) for d in demos)
    assert model.inputs_ is not None and len(model.inputs_) == 3
    note = next(n for n in model.fit_report_.notes if n.startswith("combined 3"))
    assert "aligned to the first" in note


def test_phases_are_aligned_to_the_first() -> None:
    demos = [copy(seed, off, noise=0.002) for seed, off in zip((1, 2, 3), OFFSETS, strict=True)]
    combined = combine_demonstrations(demos)
    # A copy starting at phase o is the first one moved by -o.
    for shift, offset in zip(combined.shifts_rad[1:], OFFSETS[1:], strict=True):
        assert np.angle(np.exp(1j * (shift + offset))) == pytest.approx(0.0, abs=0.01)
    assert np.all(np.diff(combined.phase) > 0)


def test_a_copy_recorded_as_minus_q_is_the_same_motion() -> None:
    a, b = copy(1, 0.0), copy(2, 0.7)
    flipped = trajectory_from_samples(b.t_s, -b.q_wxyz)
    together = cycle_error(fit([a, flipped]))
    assert together == pytest.approx(cycle_error(fit([a, b])), abs=1e-9)


def test_periods_more_than_5_percent_apart_are_refused() -> None:
    demos = [copy(1, 0.0), copy(2, 0.5, period=0.9)]
    with pytest.raises(
        InputError,
        match=r"periods differ by 1\d % \(#1 0\.(8|7999) s, #2 0\.(9|899\d) s\), more than 5 %: "
        r".*period=",
    ):
        fit(demos)
    # Given one period, they are fitted at it (the user says they are one rhythm).
    model = fit(demos, period=0.85)
    assert model.period_ == pytest.approx(0.85)
    assert model.fit_report_.period_source == "given"
    with pytest.raises(InputError, match="phase='oscillator' follows one demonstration"):
        fit([copy(1, 0.0), copy(2, 0.5)], phase="oscillator")


def _pdmp(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdmp_cli", *args], capture_output=True, text=True, cwd=cwd
    )


def test_fit_takes_a_csv_a_bag_and_an_mcap_folder(tmp_path: Path) -> None:
    """`pdmp fit a.csv b.bag c/ --topic ...`: the input options apply to each; the model's
    provenance lists every input with its digest."""
    a, b, c = (copy(seed, off) for seed, off in zip((1, 2, 3), OFFSETS, strict=True))
    write_csv(tmp_path / "a.csv", a.t_s, a.q_wxyz)
    stamps = 1_700_000_000_000_000_000 + np.round(b.t_s * 1e9).astype(np.int64)
    write_recording(
        tmp_path / "b.bag",
        "ros1",
        [Series("/pose", "geometry_msgs/msg/PoseStamped", stamps, b.q_wxyz)],
    )
    write_recording(
        tmp_path / "c_mcap",
        "mcap",
        [Series("/pose", "geometry_msgs/msg/PoseStamped", stamps, c.q_wxyz)],
    )
    res = _pdmp(
        "fit", "a.csv", "b.bag", "c_mcap", "--orientation-only", "-o", "m.json", cwd=tmp_path
    )
    assert res.returncode == 0, res.stderr
    assert "combined 3 demonstrations (a.csv: 640 samples" in res.stderr
    model = json.loads((tmp_path / "m.json").read_text())
    inputs = model["provenance"]["inputs"]
    assert [i["input"] for i in inputs] == ["a.csv", "b.bag", "c_mcap"]
    assert all(len(i["sha256"]) == 64 for i in inputs)
    assert model["provenance"]["input"] == "a.csv + b.bag + c_mcap"
    gen = _pdmp("generate", "m.json", "--cycles", "2", cwd=tmp_path)
    assert gen.returncode == 0, gen.stderr
    for args, hint in [
        (("a.csv", "a.csv"), "given twice"),
        (("a.csv", "b.bag", "--online"), "give one DEMO"),
        (("a.csv", "b.bag", "--phase", "oscillator"), "phased by their own periods"),
    ]:
        res = _pdmp("fit", *args, cwd=tmp_path)
        assert res.returncode == 2 and hint in res.stderr, res.stderr
    slow = copy(4, 0.0, period=0.9)
    write_csv(tmp_path / "slow.csv", slow.t_s, slow.q_wxyz)
    res = _pdmp("fit", "a.csv", "slow.csv", cwd=tmp_path)
    assert res.returncode == 3
    assert re.search(r"\(a\.csv 0\.(8|7999) s, slow\.csv 0\.(9|899)", res.stderr)
    assert res.stdout == ""


def _cycle_error(model, motion) -> float:
    """RMS distance of the model's cycle to the true one, at the best phase offset."""
    roll = model.rollout(cycles=1, rate=500)
    q = roll.q_wxyz[:1000]
    truth = motion.q_wxyz(np.arange(1000) / 500.0)
    return min(
        float(np.sqrt(np.mean(quat.geodesic_distance(np.roll(q, s, axis=0), truth) ** 2)))
        for s in range(1000)
    )


def _noisy_demo(motion, t, sigma: float, seed: int, name: str):
    from dataclasses import replace

    from pdmp_cli.core.trajectory import trajectory_from_samples

    rng = np.random.default_rng(seed)
    noise = quat.exp(rng.normal(scale=sigma, size=(len(t), 3)))
    q = quat.normalize(quat.multiply(noise, motion.q_wxyz(t + 0.3 * seed)))
    return replace(trajectory_from_samples(t, q), source=name, sha256=name)


def test_demonstrations_at_mixed_rates_combine_better_than_each_alone() -> None:
    """Four noisy demonstrations at 100 and 250 Hz: cross-validation over all their samples
    had chosen 9 harmonics and left the model worse than the best one alone; at the order one
    demonstration alone supports, on their own samples, the model beats each of them."""
    motion = synthetic.wiping(period_s=2.0)
    demos = [
        _noisy_demo(motion, np.arange(int(6 * rate)) / rate, 0.002, i, f"d{i}")
        for i, rate in enumerate((100, 250, 100, 250))
    ]
    alone = [_cycle_error(fit(d), motion) for d in demos]
    both = fit(demos)
    assert _cycle_error(both, motion) < min(alone)
    # What they span together, whatever their rates: 4 x 6 s, 12 cycles.
    assert both.fit_report_.duration_s == pytest.approx(24.0, abs=0.05)
    assert both.fit_report_.cycles == 12
    assert any("the most cross-validation chooses for any one" in n for n in both.fit_report_.notes)
    assert both.get_params()["harmonics"] is None  # the estimator's own setting is kept


@pytest.mark.parametrize("period", [None, 2.0])
def test_one_cycle_demonstrations_combine(period) -> None:
    """Each alone fits as one closed cycle; together they were refused ("each must hold several
    cycles"). Combined, the model beats every one of them."""
    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(200) / 100.0
    demos = [_noisy_demo(motion, t, 0.004, 10 + i, f"o{i}") for i in range(3)]
    alone = [_cycle_error(fit(d, period=2.0), motion) for d in demos]
    both = fit(demos, period=period)
    assert both.period_ == pytest.approx(2.0, rel=1e-3)
    assert _cycle_error(both, motion) < min(alone)
