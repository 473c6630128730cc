"""The steady rhythmic segment: found, kept by fit, reported by phase."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.api import fit
from pdmp_cli.core.rhythm.segment import rhythmic_segments, steady_window
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import crop, trajectory_from_samples
from tests.conftest import write_csv

DT = 0.005
PERIOD = 0.8
HEAD_S, CYCLES, TAIL_S = 3.0, 8, 3.0


def recording(noise: float = 0.004, seed: int = 0, head: bool = True, tail: bool = True):
    """A shaking rhythm of 8 cycles between a still head (3 s at the rhythm's phase-0 pose) and a
    non-periodic tail (3 s drifting away from the last pose); noise in rad per axis. Returns the
    motion, the samples and the rhythm's first and last sample times."""
    motion = synthetic.shaking(period_s=PERIOD)
    zero = motion.tangent_at_phase(np.zeros(1))
    parts = []
    if head:
        parts.append(np.repeat(quat.exp_mu(zero, motion.base_wxyz), round(HEAD_S / DT), axis=0))
    rhythm_t = np.arange(round(CYCLES * PERIOD / DT)) * DT
    parts.append(motion.q_wxyz(rhythm_t))
    if tail:
        s = np.arange(round(TAIL_S / DT)) * DT
        drift = np.column_stack([0.6 * np.sin(0.9 * s), 0.4 * (1 - np.cos(1.3 * s)), 0.1 * s])
        parts.append(quat.exp_mu(zero + drift, motion.base_wxyz))
    q = np.vstack(parts)
    if noise:
        rng = np.random.default_rng(seed)
        q = quat.multiply(quat.exp(0.5 * rng.normal(0.0, noise, (len(q), 3))), q)
    t = np.arange(len(q)) * DT
    first = HEAD_S if head else 0.0
    return motion, t, q, (first, first + rhythm_t[-1])


def cycle_error(model, motion: synthetic.PeriodicMotion) -> float:
    """Largest distance (rad) of the model's limit cycle from the true cycle, best phase shift."""
    n = 720
    cycle = model.rollout(n_samples=8 * n, dt=model.period_ / n).q_wxyz[-n:]
    truth = motion.q_at_phase(2.0 * np.pi * np.arange(n) / n)
    return min(
        float(quat.geodesic_distance(cycle, np.roll(truth, -s, axis=0)).max()) for s in range(n)
    )


def test_a_still_head_and_a_drifting_tail_are_left_out() -> None:
    motion, t, q, (first, last) = recording()
    segments = rhythmic_segments(t, q, PERIOD)
    assert len(segments) == 1
    # Placed at full resolution: within a few samples of the truth at either end.
    assert segments[0].start_s == pytest.approx(first, abs=4 * DT)
    assert segments[0].end_s == pytest.approx(last, abs=4 * DT)
    auto = fit((t, q))
    whole = fit((t, q), segment="all")
    keep = (t >= first - 1e-9) & (t <= last + 1e-9)
    clean = fit((t[keep] - first, q[keep]), segment="all")
    e_auto, e_whole, e_clean = (cycle_error(m, motion) for m in (auto, whole, clean))
    # Measured: 0.0031 rad (auto), 0.0030 (the clean part), 0.72 (everything).
    assert e_auto <= 2.0 * e_clean
    assert e_whole > 20.0 * e_clean  # what the rule is for
    note = next(n for n in auto.fit_report_.notes if n.startswith("kept the steady"))
    assert "kept the steady rhythmic part, 3-9.4 s of the recording" in note
    assert "start=3.0 end=9.4" in note and "segment='all'" in note
    # (The tail's first sample is the rhythm's next pose: it may count as rhythm.)
    assert abs(auto.fit_report_.samples - (round((last - first) / DT) + 1)) <= 2
    assert not any(n.startswith("kept the steady") for n in whole.fit_report_.notes)


@pytest.mark.parametrize("noise", [0.0, 0.004])
def test_a_steady_recording_is_fitted_whole(noise: float) -> None:
    _, t, q, _ = recording(noise=noise, head=False, tail=False)
    segments = rhythmic_segments(t, q, PERIOD)
    assert len(segments) == 1
    assert segments[0].start_s == 0.0 and segments[0].end_s == pytest.approx(t[-1])
    assert steady_window(t, q, PERIOD, min_cycles=3) is None
    model = fit((t, q))
    assert not any("kept the steady" in n for n in model.fit_report_.notes)
    assert model.fit_report_.samples == len(t)


def test_a_noise_free_still_head_is_left_out_too() -> None:
    """Without noise the typical mismatch is zero; the floor (2 % of the motion's extent) is
    the scale then."""
    _, t, q, (first, last) = recording(noise=0.0, tail=False)
    window = steady_window(t, q, PERIOD, min_cycles=3)
    assert window is not None
    assert window.start_s == pytest.approx(first, abs=4 * DT)
    assert window.end_s == pytest.approx(last, abs=DT)


def test_a_given_period_keeps_the_steady_part_too() -> None:
    _, t, q, _ = recording()
    model = fit((t, q), period=PERIOD)
    assert model.period_ == PERIOD
    assert any(
        n.startswith("kept the steady rhythmic part, 3-9.4 s") for n in model.fit_report_.notes
    )


def test_too_little_rhythm_is_not_cropped() -> None:
    """Fewer than 3 steady cycles: fit keeps everything (no window is better than a guess)."""
    motion = synthetic.shaking(period_s=PERIOD)
    t = np.arange(round(2.5 * PERIOD / DT)) * DT
    q = np.vstack([motion.q_wxyz(t), np.repeat(motion.q_wxyz(t[-1:]), 400, axis=0)])
    t = np.arange(len(q)) * DT
    assert steady_window(t, q, PERIOD, min_cycles=3) is None


def test_segment_option_is_checked() -> None:
    _, t, q, _ = recording()
    from pdmp_cli.core.errors import InputError

    with pytest.raises(InputError, match=r"segment=\.\.\.: expected one of 'auto', 'all'"):
        fit((t, q), segment="some")


def test_recording_time_survives_dropped_rows_and_crops() -> None:
    """``start_s`` is the first kept sample's time from the recording's first row, dropped or
    not; crop counts in that time and carries it on."""
    t = np.arange(100) * 10_000_000 + 1_700_000_000_000_000_000  # int64 ns, 100 Hz
    q = np.tile([1.0, 0.0, 0.0, 0.0], (100, 1))
    q[:, 1] = 0.1 * np.sin(np.arange(100) / 5)
    q[:3] = np.nan
    traj = trajectory_from_samples(t, q, drop_invalid=True, origin=t[0])
    assert traj.t_s[0] == 0.0 and traj.start_s == pytest.approx(0.03)
    part = crop(traj, 0.5, 0.8)
    assert part.start_s == pytest.approx(0.5) and part.t_s[0] == 0.0
    assert part.duration_s == pytest.approx(0.3)
    again = crop(part, 0.6, 0.7)
    assert again.start_s == pytest.approx(0.6) and len(again) == 11


def _pdmp(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdmp_cli", *args], capture_output=True, text=True, cwd=cwd
    )


def test_phase_reports_segments_and_fit_keeps_the_window(tmp_path: Path) -> None:
    _, t, q, (first, last) = recording()
    write_csv(tmp_path / "rec.csv", t, q)
    res = _pdmp("phase", "rec.csv", "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)
    assert report["period_source"] == "estimated"
    (segment,) = report["segments"]
    assert segment["start_s"] == pytest.approx(first, abs=4 * DT)
    assert segment["end_s"] == pytest.approx(last, abs=4 * DT)
    assert segment["period_s"] == pytest.approx(PERIOD, rel=1e-3)
    window = report["fit_window"]
    text = _pdmp("phase", "rec.csv", cwd=tmp_path)
    assert "rhythmic segment 3-9.4 s: 8.0 cycles" in text.stdout
    assert "fit keeps 3-9.4 s at period" in text.stdout
    res = _pdmp("fit", "rec.csv", "-o", "m.json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "kept the steady rhythmic part, 3-9.4 s" in res.stderr
    assert "--start 3.0 --end 9.4 chooses a window yourself, --segment all" in res.stderr
    model = json.loads((tmp_path / "m.json").read_text())
    assert model["state"]["period"] == pytest.approx(window["period_s"], rel=1e-12)
    # The suggested crop gives the same model; --segment all fits the 2479 samples.
    res = _pdmp("fit", "rec.csv", "--start", "3.0", "--end", "9.4", "-o", "c.json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    cropped = json.loads((tmp_path / "c.json").read_text())
    assert cropped["state"]["period"] == pytest.approx(model["state"]["period"], rel=1e-9)
    res = _pdmp("fit", "rec.csv", "--segment", "all", "-o", "a.json", cwd=tmp_path)
    assert "kept the steady" not in res.stderr
    assert json.loads((tmp_path / "a.json").read_text())["provenance"]["samples"] == len(t)
    res = _pdmp("phase", "rec.csv", "--json", "--oscillator", cwd=tmp_path)
    assert res.returncode == 2 and "choose one" in res.stderr


def test_plot_draws_the_part_the_model_was_fitted_on(tmp_path: Path) -> None:
    """The model records its window (diagnostics.fit_window_s, recording time); plot --demo
    draws that part, so reproduction and demonstration start at the same phase."""
    import matplotlib.image

    _, t, q, (first, last) = recording()
    write_csv(tmp_path / "rec.csv", t, q)
    assert _pdmp("fit", "rec.csv", "-o", "m.json", cwd=tmp_path).returncode == 0
    model = json.loads((tmp_path / "m.json").read_text())
    start, end = model["diagnostics"]["fit_window_s"]
    assert start == pytest.approx(first, abs=4 * DT) and end == pytest.approx(last, abs=4 * DT)
    res = _pdmp("plot", "m.json", "--demo", "rec.csv", "-o", "f.png", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "was fitted on 3-9.4 s of the recording" in res.stderr
    assert matplotlib.image.imread(str(tmp_path / "f.png")).shape[0] > 1000
    from pdmp_cli.api import load_model
    from pdmp_cli.io.plot import Series, orientation_figure

    est = load_model(tmp_path / "m.json")
    roll = est.rollout(duration=last - first)
    keep = (t >= start - 1e-9) & (t <= end + 1e-9)
    fig = orientation_figure(
        Series("r", roll.t_s, roll.q_wxyz), Series("d", t[keep] - t[keep][0], q[keep])
    )
    (error,) = fig.axes[7].get_lines()
    assert max(error.get_ydata()) < 0.05  # aligned: noise and the 3 mrad cycle error only
