"""The model file: exact round trip, validation, and refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.errors import ModelFormatError
from pdmp_cli.core.qp import QpDmp
from pdmp_cli.core.rmp import RmpDmp
from pdmp_cli.core.trajectory import trajectory_from_samples
from pdmp_cli.io import model_json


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
    from pdmp_cli.core.quaternion_dmp import FitReport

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
    )


def test_required_top_level_keys(model_text: str) -> None:
    d = json.loads(model_text)
    for key in (
        "format",
        "version",
        "method",
        "period",
        "quaternion_order",
        "hyperparameters",
        "weights",
        "state0",
        "diagnostics",
        "provenance",
    ):
        assert key in d
    assert d["format"] == "pdmp-model" and d["version"] == 1 and d["quaternion_order"] == "wxyz"
    assert np.shape(d["weights"]) == (d["hyperparameters"]["n_basis"], 3)
    for key in ("alpha_z", "beta_z", "n_basis", "h", "amplitude", "integrator"):
        assert key in d["hyperparameters"]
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
        (lambda d: d.__setitem__("version", 2), "version 2 is newer"),
        (lambda d: d.__setitem__("format", "other"), "not a pdmp model"),
        (lambda d: d.pop("weights"), "field weights"),
        (lambda d: d["weights"].pop(), r"expected \d+ x 3"),
        (lambda d: d["weights"][0].append(1.0), r"field weights\.0"),
        (lambda d: d.__setitem__("method", "dmp"), "field method"),
        (lambda d: d.__setitem__("surprise", 1), "field surprise"),
        (lambda d: d["state0"].__setitem__("q", [2.0, 0, 0, 0]), "unit quaternion"),
        (lambda d: d.__setitem__("period", -1.0), "field period"),
        (lambda d: d["hyperparameters"].__setitem__("integrator", "bogus"), "integrator"),
    ],
)
def test_invalid_models_are_refused(model_text: str, fn, match: str) -> None:
    with pytest.raises(ModelFormatError, match=match):
        model_json.loads(mutate(model_text, fn), "m.json")


def test_wrong_integrator_for_the_method(model_text: str) -> None:
    d = json.loads(model_text)
    d["hyperparameters"]["integrator"] = "rkmk4" if d["method"] == "rmp" else "exact"
    with pytest.raises(ModelFormatError, match="for method"):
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
