"""RMP-DMP's amplitude modulation stays within the tangent space that holds its cycle: an
amplitude whose scaled cycle turns past MAX_REACH_DEG from the centre is refused, naming the
largest that fits, and that one rolls out continuously (start and streamed pieces alike)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import pdmp_cli as pdmp
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.rotations import quaternion as quat

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def model() -> pdmp.RmpDmp:
    return pdmp.fit(ROOT / "sample_data" / "wiping.csv", n_basis=30)


def _largest(model) -> float:
    with pytest.raises(InputError, match="past the 350 deg its tangent space holds") as err:
        model.rollout(cycles=1, amplitude=1000.0)
    return float(re.search(r"largest amplitude that fits is ([0-9.e+]+)", str(err.value))[1])


def test_an_amplitude_past_the_chart_is_refused_and_the_largest_one_named(model) -> None:
    largest = _largest(model)
    assert 2.0 < largest < 1000.0
    with pytest.raises(InputError, match=r"amplitude=[0-9.]+: RMP-DMP"):
        model.rollout(cycles=1, amplitude=largest * 1.01)
    with pytest.raises(InputError, match="largest amplitude"):
        model.rollout_many(model.q0_[None], n_samples=50, dt=0.01, amplitude=largest * 1.01)


def test_the_largest_amplitude_rolls_out_continuously(model) -> None:
    largest = float(f"{_largest(model):.3g}") * 0.999
    out = model.rollout(cycles=2, amplitude=largest)
    steps = quat.geodesic_distance(out.q_wxyz[1:], out.q_wxyz[:-1])
    omega = np.linalg.norm(out.omega, axis=1)
    dt = out.t_s[1] - out.t_s[0]
    assert steps.max() <= 1.5 * omega.max() * dt  # no jump: every step as fast as omega says
    pieces = list(model.rollout_stream(n_samples=800, dt=dt, amplitude=largest, chunk_samples=97))
    whole = np.concatenate([p.q_wxyz for p in pieces])
    np.testing.assert_allclose(np.abs(np.sum(whole * out.q_wxyz, axis=1)), 1.0, atol=1e-9)


def test_a_cycle_past_180_deg_streams_as_it_rolls_out() -> None:
    """q and -q have different tangent coordinates past 180 deg from the centre: a streamed
    piece continues from its predecessor's own coordinates, never from the nearer lift of a
    sign-aligned quaternion (a 50 deg jump at every piece boundary)."""
    phase0 = 0.3  # the phase-0 point 59 deg out; the cycle swings 200 deg
    t = np.arange(0.0, 6.0, 0.005)
    angle = np.radians(200.0) * np.sin(2.0 * np.pi * t / 2.0 + phase0)
    zeros = np.zeros_like(t)
    model = pdmp.fit((t, np.column_stack([np.cos(angle / 2), zeros, zeros, np.sin(angle / 2)])))
    out = model.rollout(cycles=3)
    reach = 2.0 * np.linalg.norm(quat.log_mu(out.q_wxyz, model.mu_), axis=1)
    assert np.degrees(reach.max()) > 190.0  # the check can fail: the cycle does pass 180 deg
    dt = out.t_s[1] - out.t_s[0]
    pieces = model.rollout_stream(n_samples=len(out.t_s), dt=dt, chunk_samples=97)
    whole = np.concatenate([p.q_wxyz for p in pieces])
    np.testing.assert_allclose(np.sum(whole * out.q_wxyz, axis=1), 1.0, atol=1e-12)
    steps = quat.geodesic_distance(whole[1:], whole[:-1])
    assert np.degrees(steps.max()) < 4.0  # 200 deg amplitude at 2 s, 5 ms steps: ~3.1 deg
    demo_start = np.array([np.cos(angle[0] / 2), 0.0, 0.0, np.sin(angle[0] / 2)])
    assert quat.geodesic_distance(out.q_wxyz[0], demo_start) < 0.01


@pytest.mark.parametrize("cls", [pdmp.RmpDmp, pdmp.QpDmp])
def test_a_refit_forgets_what_it_derived_from_the_last_fit(cls) -> None:
    """The amplitude's cycle and the known tangent points are the last fit's: fitting again
    on the same estimator starts from nothing, as a new estimator does."""
    from pdmp_cli import synthetic

    t = np.arange(0.0, 4.0, 0.005)
    small, large = (synthetic.wiping(), synthetic.shaking(period_s=1.0))
    reused = cls(n_basis=30).fit((t, small.q_wxyz(t)))
    reused.rollout(cycles=1, amplitude=1.5)  # derives the small motion's scaled cycle
    reused.fit((t, large.q_wxyz(t)))
    fresh = cls(n_basis=30).fit((t, large.q_wxyz(t)))
    a, b = reused.rollout(cycles=1, amplitude=1.5), fresh.rollout(cycles=1, amplitude=1.5)
    np.testing.assert_array_equal(a.q_wxyz, b.q_wxyz)
