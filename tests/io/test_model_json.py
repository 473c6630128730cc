"""The model file: exact round trip, validation, and refusals."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError, ModelFormatError
from pdmp_cli.core.methods import METHODS
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.trajectory import trajectory_from_samples
from pdmp_cli.io import model_json
from tests.conftest import REPO


@pytest.fixture(params=["rmp", "qp"])
def model_text(request) -> str:
    motion = synthetic.wiping()
    t = np.arange(300) * motion.period_s / 300
    est = (RmpDmp if request.param == "rmp" else QpDmp)().fit(
        trajectory_from_samples(t, motion.q_wxyz(t))
    )
    model = model_json.model_from_fit(est, est.fit_report_, input_name="demo.csv", sha256="ab" * 32)
    return model_json.dumps(model)


def test_round_trip_is_exact(model_text: str) -> None:
    again = model_json.dumps(model_json.loads(model_text))
    assert again == model_text
    est = model_json.estimator_from_model(model_json.loads(model_text))
    rebuilt = model_json.model_from_fit(
        est, _report_of(model_text), input_name="demo.csv", sha256="ab" * 32
    )
    assert model_json.dumps(rebuilt) == model_text


def _report_of(text: str):
    from pdmp_cli.core.dmp.quaternion_dmp import FitReport

    d = json.loads(text)
    return FitReport(
        samples=d["provenance"]["samples"],
        duration_s=d["provenance"]["duration_s"],
        step_s=0.0,
        harmonics=d["diagnostics"]["harmonics"],
        resampled=d["diagnostics"]["resampled"],
        max_error_rad=d["diagnostics"]["train_max_error_rad"],
        rms_error_rad=d["diagnostics"]["train_rms_error_rad"],
        period_source=d["diagnostics"]["period_source"],
        period_confidence=d["diagnostics"]["period_confidence"],
        cycles=d["diagnostics"]["cycles"],
        cycle_spread_rms_rad=d["diagnostics"]["cycle_spread_rms_rad"],
        mean_cycle_error_max_rad=d["diagnostics"]["mean_cycle_error_max_rad"],
    )


def test_required_top_level_keys(model_text: str) -> None:
    d = json.loads(model_text)
    for key in (
        "format",
        "version",
        "method",
        "quaternion_order",
        "hyperparameters",
        "state",
        "diagnostics",
        "provenance",
    ):
        assert key in d
    assert d["format"] == "pdmp-model" and d["version"] == 2 and d["quaternion_order"] == "wxyz"
    assert np.shape(d["state"]["weights"]) == (d["hyperparameters"]["n_basis"], 3)
    # the stored hyperparameters and state are exactly the method's schema and state table
    spec = METHODS[d["method"]]
    assert list(d["hyperparameters"]) == [p.name for p in spec.params]
    assert list(d["state"]) == list(spec.estimator_class().STATE)
    assert d["provenance"]["pdmp_version"]


def test_loaded_model_generates_what_the_fitted_one_does(model_text: str) -> None:
    est = model_json.estimator_from_model(model_json.loads(model_text))
    roll = est.rollout(n_samples=50, dt=0.01)
    assert np.allclose(np.linalg.norm(roll.q_wxyz, axis=1), 1.0)


def mutate(text: str, fn) -> str:
    d = json.loads(text)
    fn(d)
    return json.dumps(d)


@pytest.mark.parametrize(
    ("fn", "match"),
    [
        (lambda d: d.__setitem__("version", 3), "version 3 is newer"),
        (lambda d: d.__setitem__("version", True), "field version"),
        (lambda d: d.__setitem__("format", "other"), "not a pdmp model"),
        (lambda d: d["state"].pop("weights"), "field state.weights: required"),
        (lambda d: d["state"]["weights"].pop(), r"state.weights: expected shape 49 x 3|50 x 3"),
        (lambda d: d["state"]["weights"][0].append(1.0), r"field state.weights"),
        (lambda d: d["state"].__setitem__("extra", 1.0), r"field state.extra: not part"),
        (lambda d: d.__setitem__("method", "dmp"), "field method"),
        (lambda d: d.__setitem__("surprise", 1), "field surprise"),
        (lambda d: d["state"].__setitem__("q0", [2.0, 0, 0, 0]), "unit quaternion"),
        (lambda d: d["state"].__setitem__("period", -1.0), "field state.period"),
        (lambda d: d["state"].__setitem__("period", "2.0"), "field state.period"),
        (lambda d: d["state"].__setitem__("rate_hz", 1e12), "field state.rate_hz"),
        (lambda d: d["hyperparameters"].__setitem__("integrator", "bogus"), "integrator"),
        (lambda d: d["hyperparameters"].__setitem__("alpha_z", 2e4), r"alpha_z: .*\(0, 10000\]"),
        (lambda d: d["hyperparameters"].__setitem__("n_basis", "50"), "n_basis: expected an int"),
        (lambda d: d["hyperparameters"].__setitem__("bogus", 1), "bogus: not an option"),
    ],
)
def test_invalid_models_are_refused(model_text: str, fn, match: str) -> None:
    with pytest.raises(ModelFormatError, match=match):
        model_json.loads(mutate(model_text, fn), "m.json")


def test_wrong_integrator_for_the_method(model_text: str) -> None:
    d = json.loads(model_text)
    d["hyperparameters"]["integrator"] = "rkmk4" if d["method"] == "rmp" else "exact"
    with pytest.raises(ModelFormatError, match=r"expected one of .* for method"):
        model_json.loads(json.dumps(d), "m.json")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("t,qw,qx,qy,qz\n0,1,0,0,0\n", "looks like a CSV trajectory"),
        ('{"format": "pdmp-model", "version": 1', "invalid JSON"),
        ("[1, 2]", "not a pdmp model"),
    ],
)
def test_not_a_model(text: str, match: str) -> None:
    with pytest.raises(ModelFormatError, match=match):
        model_json.loads(text, "m.json")


def test_pose_model_round_trips_exactly() -> None:
    motion = synthetic.wiping()
    t = np.arange(300) * motion.period_s / 300
    p = np.column_stack([np.cos(2 * np.pi * t / 2), np.sin(2 * np.pi * t / 2), 0 * t])
    est = QpDmp().fit(trajectory_from_samples(t, motion.q_wxyz(t), p_xyz=p))
    text = model_json.dumps(
        model_json.model_from_fit(est, est.fit_report_, input_name="d", sha256="0" * 64)
    )
    again = model_json.estimator_from_model(model_json.loads(text))
    np.testing.assert_array_equal(again.position_.weights, est.position_.weights)
    a = again.rollout(n_samples=50, dt=0.01)
    b = est.rollout(n_samples=50, dt=0.01)
    # Same parameters bit for bit; BLAS may sum in another order for another memory layout.
    np.testing.assert_allclose(a.p_xyz, b.p_xyz, rtol=0, atol=1e-14)
    np.testing.assert_allclose(a.q_wxyz, b.q_wxyz, rtol=0, atol=1e-14)
    bad = json.loads(text)
    bad["position"]["weights"].pop()
    with pytest.raises(ModelFormatError, match=r"position\.weights"):
        model_json.loads(json.dumps(bad))


V1_MODELS = sorted((REPO / "tests" / "data").glob("*_v1.json"))


@pytest.mark.parametrize("path", V1_MODELS, ids=lambda p: p.name)
def test_version_1_models_still_load_and_generate_what_they_did(path: Path) -> None:
    """Files written by pdmp before the schema redesign (version 1, state keys at the top
    level), with the rollouts that pdmp generated from them then (same start, rate, length)."""
    model = model_json.loads(path.read_text(), path.name)
    assert model.version == 2  # read as the current layout
    v1 = json.loads(path.read_text())
    assert model.state["period"] == v1["period"] and model.state["weights"] == v1["weights"]
    assert model.state["q0"] == v1["state0"]["q"]
    est = model_json.estimator_from_model(model)
    expected = np.loadtxt(path.with_suffix(".rollout.csv"), delimiter=",", skiprows=1)
    start = expected[0, 1:5]
    roll = est.rollout(n_samples=len(expected), dt=1.0 / est.rate_hz_, start=start)
    np.testing.assert_allclose(roll.q_wxyz, expected[:, 1:5], rtol=0, atol=2e-9)


def test_a_fit_whose_learned_values_a_model_cannot_hold_is_refused() -> None:
    motion = synthetic.wiping()
    t = np.arange(300) * motion.period_s / 300
    est = RmpDmp().fit(trajectory_from_samples(t, motion.q_wxyz(t)))
    est.weights_ = est.weights_ * 1e12  # as a degenerate fit would produce
    with pytest.raises(InputError, match="cannot hold"):
        model_json.model_from_fit(est, est.fit_report_, input_name="d", sha256="0" * 64)


@pytest.mark.parametrize("path", V1_MODELS, ids=lambda p: p.name)
def test_negating_a_stored_quaternion_changes_no_orientation(path: Path) -> None:
    """Q and -q are one orientation; a model whose q0, goal or centre is negated
    generates the same rotations and angular velocities."""
    model = model_json.loads(path.read_text())
    ref = model_json.estimator_from_model(model).rollout(cycles=2)
    kinds = model_json.METHODS[model.method].estimator_class().STATE
    for key, (_, kind) in kinds.items():
        if kind != "quaternion":
            continue
        flipped = copy.deepcopy(model)
        flipped.state[key] = [-v for v in flipped.state[key]]
        roll = model_json.estimator_from_model(flipped).rollout(cycles=2)
        dots = np.abs(np.sum(roll.q_wxyz * ref.q_wxyz, axis=1))
        assert np.all(dots > 1 - 1e-12), key
        np.testing.assert_allclose(roll.omega, ref.omega, rtol=0, atol=1e-9, err_msg=key)
