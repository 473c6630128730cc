"""Periodic DMPs on SPD matrices: the geometry against scipy, the known commuting case,
and the method's accuracy and guarantees on a profile with a known truth."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods import spd
from pdmp_cli.io import model_json
from tests.conftest import assert_one_run


def random_spd(rng: np.random.Generator, n: int, spread: float = 2.0) -> np.ndarray:
    a = rng.normal(size=(n, n))
    q, _ = np.linalg.qr(a)
    lam = np.exp(rng.uniform(-spread, spread, n))
    return (q * lam) @ q.T


# scipy's general logm (the oracle) warns when its own error estimate reaches ~2e-13: far below
# the 1e-9 the comparison allows.
@pytest.mark.filterwarnings("ignore:logm result may be inaccurate")
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 6))
def test_maps_match_scipy_expm_logm(seed: int, n: int) -> None:
    """Log and Exp at a point, built from scipy's general expm/logm/sqrtm, equal pdmp's
    eigendecomposition maps; Mandel coordinates carry the metric's norm."""
    rng = np.random.default_rng(seed)
    sigma, k = random_spd(rng, n), random_spd(rng, n)
    root = scipy.linalg.sqrtm(sigma).real
    inv_root = np.linalg.inv(root)
    w = scipy.linalg.logm(inv_root @ k @ inv_root).real
    xi = spd.log_at(spd.sqrtm(sigma), k)
    np.testing.assert_allclose(spd.from_mandel(xi), w, atol=1e-9 * max(1.0, np.abs(w).max()))
    np.testing.assert_allclose(np.linalg.norm(xi), np.linalg.norm(w, "fro"), rtol=1e-9)
    back = spd.exp_at(spd.sqrtm(sigma), xi)
    np.testing.assert_allclose(back, k, rtol=1e-9, atol=1e-9 * np.abs(k).max())
    np.testing.assert_allclose(
        back, root @ scipy.linalg.expm(w) @ root, rtol=1e-8, atol=1e-9 * np.abs(k).max()
    )
    assert spd.distance(sigma, k) == pytest.approx(np.linalg.norm(w, "fro"), rel=1e-9)


def test_commuting_matrices_follow_the_log_euclidean_geodesic() -> None:
    """For commuting A, B the affine-invariant geodesic is exp((1-s) log A + s log B) and the
    distance is |log A - log B|_F."""
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a = (q * np.array([100.0, 500.0, 2000.0])) @ q.T
    b = (q * np.array([300.0, 150.0, 1200.0])) @ q.T
    log_euclid = np.linalg.norm(spd.logm(a) - spd.logm(b), "fro")
    assert spd.distance(a, b) == pytest.approx(log_euclid, rel=1e-12)
    root = spd.sqrtm(a)
    v = spd.log_at(root, b)
    for s in (0.25, 0.5, 0.75):
        geodesic = spd.exp_at(root, s * v)
        expected = spd.expm((1 - s) * spd.logm(a) + s * spd.logm(b))
        np.testing.assert_allclose(geodesic, expected, rtol=1e-11)


def test_karcher_mean_is_the_stationary_point() -> None:
    rng = np.random.default_rng(5)
    k = np.stack([random_spd(rng, 3, 1.0) for _ in range(20)])
    sigma = spd.karcher_mean(k)
    assert np.linalg.norm(spd.log_at(spd.sqrtm(sigma), k).mean(axis=0)) < 1e-12
    scale = 7.0  # affine invariance: the mean of c K is c times the mean
    np.testing.assert_allclose(spd.karcher_mean(scale * k), scale * sigma, rtol=1e-11)


def fitted(
    n_basis: int | None = None, cycles: int = 4
) -> tuple[spd.SpdDmp, synthetic.StiffnessProfile]:
    """The sample profile fitted (N: the method's default, 100, unless given)."""
    profile = synthetic.stiffness(period_s=2.0)
    t = np.arange(cycles * 200) / 100.0
    est = spd.SpdDmp() if n_basis is None else spd.SpdDmp(n_basis=n_basis)
    return est.fit(spd.SpdDemo(t, profile.k(t))), profile


def test_converges_to_the_cycle_from_a_start_20_percent_off() -> None:
    """The target: noiseless profile, eigenvalues 150-1950 N/m turning with the phase,
    last of 5 cycles from a start 20 % off: affine-invariant distance <= 1e-5 with the method's
    default N = 100 (the orientation methods' N = 50 reaches 1.7e-5 here, measured below)."""
    est, profile = fitted()
    assert est.hp_["n_basis"] == 100
    assert est.period_ == pytest.approx(2.0, rel=1e-7)
    start = 1.2 * profile.k(np.zeros(1))[0]
    roll = est.rollout(cycles=5, start=start)
    assert spd.distance(roll.k[0], start) < 1e-12
    assert spd.distance(roll.k[0], profile.k(np.zeros(1))[0]) > 0.1
    last = slice(-200, None)
    assert float(np.max(spd.distance(roll.k[last], profile.k(roll.t_s[last])))) <= 1e-5
    default, _ = fitted(n_basis=50)
    assert 5e-6 < default.fit_report_.max_error_rad < 5e-5


def test_every_output_is_spd_and_exactly_symmetric_over_a_million_steps() -> None:
    est, _ = fitted(n_basis=50)
    n, dt = est.samples_for(duration=1_000_000 / est.rate_hz_)
    assert n == 1_000_000
    worst_min, worst_asym = np.inf, 0.0
    for piece in est.rollout_stream(n_samples=n, dt=dt, chunk_samples=1 << 17):
        k = piece.k
        worst_asym = max(worst_asym, float(np.max(np.abs(k - np.swapaxes(k, 1, 2)))))
        worst_min = min(worst_min, float(np.min(np.linalg.eigvalsh(k)[:, 0])))
    assert worst_asym == 0.0  # symmetrised: exactly symmetric
    assert worst_min > 140.0  # the profile's smallest eigenvalue is 150


def test_pieces_are_one_run_and_the_model_file_round_trips_exactly() -> None:
    est, _ = fitted(n_basis=20)
    whole = est.rollout(cycles=3)
    n, dt = est.samples_for(cycles=3)
    pieces = list(est.rollout_stream(n_samples=n, dt=dt, chunk_samples=77))
    assert_one_run(np.concatenate([p.k for p in pieces]), whole.k)
    text = model_json.dumps(model_json.model_from_fit(est))
    again = model_json.estimator_from_model(model_json.loads(text, "m.json"))
    np.testing.assert_array_equal(again.rollout(cycles=3).k, whole.k)
    assert model_json.dumps(model_json.model_from_fit(est)) == text


@pytest.mark.kernels
def test_the_compiled_and_reference_rollouts_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    from pdmp_cli.core import native

    est, _ = fitted(n_basis=20)
    kw = {"duration": 7.3, "rate": 333.0}  # not a whole number of steps per cycle
    assert native.kernels() is not None, "pdmp_cli._kernels was not built"
    fast = est.rollout(**kw)
    monkeypatch.setenv("PDMP_KERNELS", "python")
    slow = est.rollout(**kw)
    scale = np.abs(slow.k).max()
    np.testing.assert_allclose(fast.k, slow.k, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(fast.eigenvalues, slow.eigenvalues, rtol=0, atol=1e-12 * scale)


def test_a_model_file_with_a_non_spd_mean_is_refused() -> None:
    import json

    est, _ = fitted(n_basis=20)
    doc = json.loads(model_json.dumps(model_json.model_from_fit(est)))
    doc["state"]["mean"][0][0] = -1.0
    with pytest.raises(Exception, match=r"state\.mean: expected a positive-definite"):
        model_json.loads(json.dumps(doc), "m.json")


def test_amplitude_scales_the_cycle_about_its_mean() -> None:
    est, _ = fitted(n_basis=50)
    base = est.rollout(cycles=1)
    double = est.rollout(cycles=1, amplitude=2.0)
    np.testing.assert_allclose(
        double.xi - est.goal_, 2.0 * (base.xi - est.goal_), atol=1e-9, rtol=1e-9
    )


def test_period_is_found_or_one_closed_cycle_or_refused() -> None:
    profile = synthetic.stiffness(period_s=2.0)
    t = np.arange(200) / 100.0
    one = spd.SpdDmp(n_basis=50).fit(spd.SpdDemo(t, profile.k(t)))
    assert one.fit_report_.period_source == "one-cycle"
    assert one.period_ == pytest.approx(2.0)
    half = np.arange(100) / 100.0  # half a cycle: neither repeats nor closes
    with pytest.raises(InputError, match="neither repeats nor closes"):
        spd.SpdDmp().fit(spd.SpdDemo(half, profile.k(half)))
    with pytest.raises(InputError, match="no change"):
        spd.SpdDmp().fit(spd.SpdDemo(t, np.repeat(np.eye(3)[None], len(t), axis=0)))


def test_bad_starts_are_refused() -> None:
    est, _ = fitted(n_basis=20)
    with pytest.raises(InputError, match="3 x 3"):
        est.rollout(start=np.eye(2))
    with pytest.raises(InputError, match="positive-definite"):
        est.rollout(start=np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(InputError, match="symmetric"):
        est.rollout(start=np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]))


def test_several_demonstrations_are_aligned_and_fitted_as_one_cycle() -> None:
    """Two recordings of one profile, the second started 0.7 s (126 deg) into the cycle and 2 %
    slower: the model is the profile's cycle from the first one's phase 0, and its training
    error (the second's samples fall between the diagnostic rollout's steps) is as small."""
    profile = synthetic.stiffness(period_s=2.0)
    t1 = np.arange(800) / 100.0
    t2 = np.arange(900) / 100.0
    slow = synthetic.stiffness(period_s=2.04)
    second = slow.k(t2 + 0.7 * 1.02)
    est = spd.SpdDmp(n_basis=100).fit(
        [spd.SpdDemo(t1, profile.k(t1), "a.csv"), spd.SpdDemo(t2, second, "b.csv")]
    )
    weighted = (800 * 2.0 + 900 * 2.04) / 1700
    assert est.period_ == pytest.approx(weighted, rel=1e-5)
    notes = " ".join(str(n) for n in est.fit_report_.notes)
    assert "combined 2 demonstrations" in notes and "phase +234.0 deg" in notes  # -126 deg
    roll = est.rollout(cycles=1, rate=100.0)
    truth = profile.at_phase(2 * np.pi * roll.t_s / est.period_)
    assert float(np.max(spd.distance(roll.k, truth))) < 1e-5  # measured 3.4e-7
    assert est.fit_report_.max_error_rad < 1e-5  # 3.0e-7; 5.4e-4 if interpolated linearly
    assert [name for name, _, _ in est.inputs_] == ["a.csv", "b.csv"]
    assert est.fit_report_.cycles == 4 + 4  # 8 s / 2 s and 9 s / 2.04 s


def test_several_demonstrations_that_disagree_are_refused() -> None:
    profile = synthetic.stiffness(period_s=2.0)
    t = np.arange(800) / 100.0
    a = spd.SpdDemo(t, profile.k(t), "a.csv")
    fast = synthetic.stiffness(period_s=1.8)
    with pytest.raises(InputError, match=r"periods differ by 11 % \(a.csv 2 s, b.csv 1.8 s\)"):
        spd.SpdDmp().fit([a, spd.SpdDemo(t, fast.k(t), "b.csv")])
    one = np.arange(200) / 100.0
    with pytest.raises(InputError, match=r"b\.csv: no period estimate .* one closed cycle"):
        spd.SpdDmp().fit([a, spd.SpdDemo(one, profile.k(one), "b.csv")])
    two = np.stack([np.diag([100.0 + np.sin(x), 200.0]) for x in t])
    with pytest.raises(InputError, match=r"different sizes: a\.csv 3 x 3, c\.csv 2 x 2"):
        spd.SpdDmp().fit([a, spd.SpdDemo(t, two, "c.csv")])
    # With a period given, a one-cycle demonstration joins.
    est = spd.SpdDmp().fit([a, spd.SpdDemo(one, profile.k(one), "b.csv")], period=2.0)
    assert est.period_ == 2.0 and est.fit_report_.period_source == "given"


@pytest.mark.parametrize("method", ["rmp", "qp"])
def test_a_pose_model_carries_a_stiffness_profile_on_its_phase(method: str) -> None:
    """The motion and a stiffness recorded with it, one model: the stiffness is replayed on the
    motion's phase (also when only part of the motion has stiffness samples), streamed in the
    same pieces, and saved and loaded with the model."""
    from pdmp_cli.core.methods.qp import QpDmp
    from pdmp_cli.core.methods.rmp import RmpDmp
    from pdmp_cli.core.trajectory import trajectory_from_samples

    motion = synthetic.wiping(period_s=2.0)
    profile = synthetic.stiffness(period_s=2.0)
    t = np.arange(1200) / 200.0
    traj = trajectory_from_samples(t, motion.q_wxyz(t), p_xyz=0.1 * np.sin(np.c_[t, t, t]))
    cls = RmpDmp if method == "rmp" else QpDmp
    late = t >= 1.3  # the stiffness recorded from 1.3 s on: its phase still follows the motion
    est = cls(n_basis=100).fit(traj, period=2.0, stiffness=spd.SpdDemo(t[late], profile.k(t[late])))
    assert est.stiffness_.period_ == est.period_ == 2.0
    assert est.fit_report_.stiffness_max_error < 1e-5
    roll = est.rollout(cycles=2.5, rate=333.0, frequency_scale=1.25)
    truth = profile.k(1.25 * roll.t_s)
    assert float(np.max(spd.distance(roll.stiffness.k, truth))) < 1e-5
    n, dt = est.samples_for(cycles=2.5, rate=333.0, frequency_scale=1.25)
    pieces = list(est.rollout_stream(n_samples=n, dt=dt, chunk_samples=97, frequency_scale=1.25))
    assert_one_run(np.concatenate([p.stiffness.k for p in pieces]), roll.stiffness.k)
    text = model_json.dumps(model_json.model_from_fit(est))
    again = model_json.estimator_from_model(model_json.loads(text, "m.json"))
    back = again.rollout(cycles=2.5, rate=333.0, frequency_scale=1.25)
    np.testing.assert_array_equal(back.stiffness.k, roll.stiffness.k)
    np.testing.assert_array_equal(back.q_wxyz, roll.q_wxyz)
    plain = cls(n_basis=100).fit(traj, period=2.0)
    assert "stiffness" not in model_json.dumps(model_json.model_from_fit(plain))


def test_a_carried_stiffness_that_disagrees_with_its_model_is_refused() -> None:
    import json

    from pdmp_cli.core.methods.rmp import RmpDmp
    from pdmp_cli.core.trajectory import trajectory_from_samples
    from pdmp_cli.io.model_json import ModelFormatError

    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(800) / 200.0
    k = spd.SpdDemo(t, synthetic.stiffness(period_s=2.0).k(t))
    est = RmpDmp().fit(trajectory_from_samples(t, motion.q_wxyz(t)), period=2.0, stiffness=k)
    good = json.loads(model_json.dumps(model_json.model_from_fit(est)))
    cases = [
        (("state", "period"), 2.5, "stiffness.state.period: expected the model's period"),
        (("state", "mean"), [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "positive-def"),
        (("hyperparameters", "n_basis"), 0, "stiffness.hyperparameters.n_basis"),
        (("state", "weights"), [[0.0] * 6], "stiffness.state.weights: expected shape 50 x 6"),
    ]
    for (part, key), value, message in cases:
        doc = json.loads(json.dumps(good))
        doc["stiffness"][part][key] = value
        with pytest.raises(
            ModelFormatError, match=re.escape(message) if "." in message else message
        ):
            model_json.loads(json.dumps(doc), "m.json")
    with pytest.raises(InputError, match="fall within the fitted motion"):
        RmpDmp().fit(
            trajectory_from_samples(t, motion.q_wxyz(t)),
            period=2.0,
            stiffness=spd.SpdDemo(t + 100.0, k.k),
        )
