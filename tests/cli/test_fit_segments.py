"""The rhythmic part, on every path: recordings whose whole does not repeat clearly (a still
head, a drifting or reorienting tail, a twitch, pauses between bursts) are fitted on their
steady part, announced, and ``pdmp phase`` leads with the period that fit uses.

Each recording is a synthetic shape of a kind seen in public recordings (a gait with a long
reorientation tail, a pendulum between a still head and a drifting tail, a robot tracing a circle
or a triangle three times, bursts of a rhythm between pauses), not a copy of anyone's file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.core.rotations import quaternion as quat
from tests.cli.test_follow_cli import run
from tests.conftest import write_csv


def _save(path: Path, t: np.ndarray, r: np.ndarray, seed: int, noise: float) -> Path:
    r = r + np.random.default_rng(seed).normal(scale=noise, size=r.shape)
    return write_csv(path, t, quat.make_continuous(quat.exp(0.5 * r)))


def gait_with_a_long_tail(path: Path) -> Path:
    """Nine 6 s gait cycles (three harmonics), then 36 s of slow, large reorientation."""
    t = np.arange(90 * 60) / 60.0
    ph = 2 * np.pi * t / 6.0
    on = t < 54
    tail = np.clip(t - 54, 0, None)
    r = np.zeros((len(t), 3))
    r[:, 0] = np.where(on, 0.3 * np.sin(ph) + 0.12 * np.sin(2 * ph + 0.5), 0.9 * np.sin(tail / 3.7))
    r[:, 1] = np.where(on, 0.1 * np.cos(ph) + 0.06 * np.sin(3 * ph), 0.0)
    r[:, 2] = np.where(on, 0.0, 1.5 * np.sin(2 * np.pi * tail / 50.0))
    return _save(path, t, r, 1, 0.01)


def pendulum(path: Path) -> Path:
    """20 s still, 14 swings of 2.247 s, then 45 s of large drift."""
    t = np.arange(110 * 100) / 100.0
    swing = (t >= 20) & (t < 20 + 14 * 2.247)
    after = t - (20 + 14 * 2.247)
    r = np.zeros((len(t), 3))
    r[:, 0] = np.where(swing, 0.3 * np.sin(2 * np.pi * (t - 20) / 2.247), 0.0)
    r[:, 1] = np.where(after >= 0, 1.2 * np.sin(2 * np.pi * after / 31.0), 0.0)
    r[:, 2] = np.where(after >= 0, 0.9 * np.sin(2 * np.pi * after / 17.0), 0.0)
    return _save(path, t, r, 2, 0.003)


def shape_traced_three_times(path: Path, shape: str) -> Path:
    """A robot tracing a circle or a triangle: 4.37 s still, three 12.1 s cycles, a twitch at
    42.5 s, a slow tail."""
    t = np.arange(50 * 50) / 50.0
    on = (t >= 4.37) & (t < 4.37 + 3 * 12.1)
    ph = 2 * np.pi * (t - 4.37) / 12.1
    if shape == "circle":
        xy = 0.27 * np.column_stack([np.cos(ph) - 1, np.sin(ph)])
    else:
        corners = np.array([[0, 0], [0.5, 0.0], [0.25, 0.43], [0, 0]])
        frac = np.mod(ph / (2 * np.pi), 1.0) * 3
        k = np.floor(frac).astype(int).clip(0, 2)
        u = (frac - k)[:, None]
        xy = corners[k] * (1 - u) + corners[k + 1] * u
    r = np.zeros((len(t), 3))
    r[:, :2] = np.where(on[:, None], xy, 0.0)
    r[:, 2] = 0.25 * np.exp(-(((t - 42.5) / 0.3) ** 2))
    r[:, 0] += np.where(t > 44, 0.1 * np.sin(0.5 * (t - 44)), 0.0)
    return _save(path, t, r, 3, 0.002)


def bursts(path: Path) -> Path:
    """Nine bursts of four 1.475 s cycles, 2.1 s at rest between them."""
    ts, rs, t0 = [], [], 0.0
    for _ in range(9):
        tt = t0 + np.arange(int(4 * 1.475 * 100)) / 100.0
        ph = 2 * np.pi * (tt - t0) / 1.475
        ts.append(tt)
        rs.append(
            np.column_stack(
                [0.4 * np.sin(ph) + 0.1 * np.sin(2 * ph), 0.2 * (1 - np.cos(ph)), 0 * ph]
            )
        )
        rest = tt[-1] + 0.01 + np.arange(210) / 100.0
        ts.append(rest)
        rs.append(np.zeros((210, 3)))
        t0 = rest[-1] + 0.01
    return _save(path, np.concatenate(ts), np.concatenate(rs), 4, 0.003)


def _fit(demo: Path, tmp_path: Path) -> tuple[dict, str]:
    out = tmp_path / (demo.stem + ".json")
    res = run("fit", str(demo), "-o", str(out))
    assert res.returncode == 0, res.stderr.decode()
    return json.loads(out.read_text()), res.stderr.decode()


def _phase_headline(demo: Path) -> float:
    res = run("phase", str(demo), "--json")
    assert res.returncode == 0, res.stderr.decode()
    return json.loads(res.stdout)["period_s"]


@pytest.mark.parametrize(
    ("make", "period", "window", "worst"),
    [
        (gait_with_a_long_tail, 6.0, (0.0, 54.0), 0.06),
        (pendulum, 2.247, (20.0, 20 + 14 * 2.247), 0.03),
        # (The circle and the triangle start from the still pose itself: a few samples of the
        # still head are alike to the cycle's first and stay in.)
        (lambda p: shape_traced_three_times(p, "circle"), 12.1, (4.37, 4.37 + 3 * 12.1), 0.1),
        (lambda p: shape_traced_three_times(p, "triangle"), 12.1, (4.37, 4.37 + 3 * 12.1), 0.1),
    ],
    ids=["gait-tail", "pendulum", "circle", "triangle"],
)
def test_a_weak_whole_is_fitted_on_its_steady_part(
    make, period, window, worst, tmp_path: Path
) -> None:
    """Before: the gait and the pendulum were refused ("no clear period"), the circle and the
    triangle fitted on every sample at a period 5-6 % off (0.18 / 0.13 rad RMS)."""
    demo = make(tmp_path / "demo.csv")
    model, err = _fit(demo, tmp_path)
    assert "its steady rhythmic part" in err and "--start" in err and "--period" in err
    fitted = model["state"]["period"]
    assert fitted == pytest.approx(period, rel=0.005)
    start, end = model["diagnostics"]["fit_window_s"]
    assert window[0] - 2.5 <= start <= window[0] + 0.5 and window[1] - 0.5 <= end <= window[1] + 2.5
    assert model["diagnostics"]["train_rms_error_rad"] < 0.03
    assert model["diagnostics"]["train_max_error_rad"] < worst  # (a still sample costs 0.1-0.4)
    assert _phase_headline(demo) == pytest.approx(fitted, rel=1e-9)  # one story


def test_phase_leads_with_the_period_fit_uses(tmp_path: Path) -> None:
    """Pauses between bursts pull the whole record's estimate to 1.455 s; the segments and the
    part fit keeps read 1.475 s, and so does phase's headline."""
    demo = bursts(tmp_path / "bursts.csv")
    model, _ = _fit(demo, tmp_path)
    assert model["state"]["period"] == pytest.approx(1.475, rel=0.003)
    res = run("phase", str(demo))
    headline = res.stdout.decode().splitlines()[0]
    assert f"period {model['state']['period']:.6g} s" in headline and "which fit keeps" in headline
    window = model["diagnostics"]["fit_window_s"]
    listed = [line for line in res.stdout.decode().splitlines() if "rhythmic segment" in line]
    assert any(f"{window[0]:.6g}-" in line for line in listed)  # the part fit keeps is one listed


def test_a_record_with_no_rhythm_anywhere_is_still_refused(tmp_path: Path) -> None:
    """A smooth random reorientation repeats nowhere: no segment is made up for it."""
    t = np.arange(6000) / 100.0
    rng = np.random.default_rng(5)
    knots = rng.normal(scale=0.6, size=(13, 3))
    r = np.column_stack([np.interp(t, np.linspace(0, 60, 13), knots[:, i]) for i in range(3)])
    r[:, 0] += t / 30.0  # ends 2 rad away: no closed cycle either
    demo = _save(tmp_path / "drift.csv", t, r, 6, 0.002)
    res = run("fit", str(demo), "-o", str(tmp_path / "m.json"))
    assert res.returncode == 3 and b"no clear period" in res.stderr
    assert not (tmp_path / "m.json").exists()
