"""The model file's structural validator against pydantic, the oracle.

pdmp checks a model file's structure with its own small validators (importing pydantic costs more
than a short rollout). Here the same schema is written as pydantic models in strict mode,
as pdmp used before, and thousands of mutated model files must be accepted or refused alike, with
the same values (integers in float fields become floats) and the same first problem's location.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from typing import Annotated, Any, Literal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from pdmp_cli import synthetic
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.trajectory import trajectory_from_samples
from pdmp_cli.io import model_json

LIMIT = model_json.LIMIT
Bounded = Annotated[float, Field(ge=-LIMIT, le=LIMIT, allow_inf_nan=False)]
Vec3 = Annotated[list[Bounded], Field(min_length=3, max_length=3)]
Array = Bounded | list[Bounded] | list[list[Bounded]]
NonNegative = Annotated[float, Field(ge=0)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class PositionModel(_Strict):
    weights: list[Vec3]
    goal: Vec3
    scale: Vec3
    p0: Vec3
    velocity0: Vec3
    train_max_error_m: NonNegative
    train_rms_error_m: NonNegative


class StiffnessModel(_Strict):
    hyperparameters: dict[str, Any]
    state: dict[str, Array]
    train_max_error: NonNegative
    train_rms_error: NonNegative


class Diagnostics(_Strict):
    train_max_error_rad: NonNegative | None = None  # orientation models (check_content)
    train_rms_error_rad: NonNegative | None = None
    train_max_error: NonNegative | None = None  # SPD profiles
    train_rms_error: NonNegative | None = None
    harmonics: Annotated[int, Field(ge=1)]
    resampled: bool
    period_source: Literal["given", "estimated", "one-cycle", "oscillator"] = "given"
    period_confidence: Annotated[float, Field(ge=-1, le=1)] | None = None
    cycles: Annotated[int, Field(ge=1)] | None = None
    cycle_spread_rms_rad: NonNegative | None = None
    mean_cycle_error_max_rad: NonNegative | None = None
    fit_window_s: Annotated[list[Bounded], Field(min_length=2, max_length=2)] | None = None


class InputRecord(_Strict):
    input: str
    sha256: str
    samples: Annotated[int, Field(ge=1)]


class Provenance(_Strict):
    input: str
    sha256: str
    samples: Annotated[int, Field(ge=1)]
    duration_s: NonNegative
    pdmp_version: str
    inputs: Annotated[list[InputRecord], Field(min_length=2, max_length=1000)] | None = None


class ModelFile(_Strict):
    format: Literal["pdmp-model"]
    version: Literal[2]
    method: str
    quaternion_order: Literal["wxyz"] | None = None  # orientation models (check_content)
    hyperparameters: dict[str, Any]
    state: dict[str, Array]
    position: PositionModel | None = None
    stiffness: StiffnessModel | None = None
    diagnostics: Diagnostics
    provenance: Provenance


def _fitted(cls: type, pose: bool, several: bool, stiffness: bool = False) -> dict[str, Any]:
    from pdmp_cli.core.methods.spd import SpdDemo

    motion = synthetic.wiping()
    t = np.linspace(0.0, 2.0, 200, endpoint=False)
    p = 0.1 * np.sin(np.c_[t, 2 * t, 3 * t]) if pose else None
    traj = trajectory_from_samples(t, motion.q_wxyz(t), p_xyz=p)
    k = SpdDemo(t, synthetic.stiffness(period_s=2.0).k(t)) if stiffness else None
    est = cls(n_basis=8).fit(traj, period=2.0, stiffness=k)
    if several:
        est.inputs_ = [("a.csv", "0" * 64, 100), ("b.csv", "1" * 64, 100)]
    return json.loads(model_json.dumps(model_json.model_from_fit(est)))


VALID = [
    _fitted(RmpDmp, False, False),
    _fitted(QpDmp, True, False),
    _fitted(RmpDmp, True, True),
    _fitted(QpDmp, True, False, stiffness=True),
]

# Values a hand-edited or corrupted file may hold in any position.
ODD = [
    None,
    True,
    False,
    0,
    1,
    -1,
    2,
    3,
    1.5,
    -0.5,
    2e9,
    -2e9,
    math.nan,
    math.inf,
    "2.0",
    "",
    "x",
    "given",
    "pdmp-model",
    "wxyz",
    [],
    [1],
    [1, 2],
    [1, 2, 3],
    [1.0, "a", 3],
    [[1, 2, 3]],
    [[1], [2, 3]],
    [1, [2]],
    [[]],
    {},
    {"a": 1},
    {"weights": []},
]


def _nodes(value: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [path]
    if isinstance(value, dict):
        for k, v in value.items():
            out += _nodes(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value[:4]):
            out += _nodes(v, (*path, i))
    return out


def _mutate(doc: dict[str, Any], path: tuple[Any, ...], action: int, odd: Any) -> dict[str, Any]:
    doc = copy.deepcopy(doc)
    if not path:
        return doc
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    last = path[-1]
    if action == 0:
        parent[last] = copy.deepcopy(odd)
    elif action == 1:
        del parent[last]
    elif action == 2 and isinstance(parent, dict):
        parent["extra"] = copy.deepcopy(odd)
    elif action == 3 and isinstance(parent[last], list):
        parent[last] = parent[last][:-1]
    else:
        parent[last] = [copy.deepcopy(parent[last])]
    return doc


def _compare(doc: dict[str, Any]) -> None:
    model, problems = model_json.validate(doc)
    try:
        oracle = ModelFile.model_validate(doc)
    except ValidationError as exc:
        assert model is None, f"pdmp accepted what pydantic refuses: {exc.errors()[0]}"
        # pydantic names the union branch inside state's arrays ("state.w.list[...]").
        first = tuple(p for p in exc.errors()[0]["loc"] if "constrained-float" not in str(p))
        got = problems[0][0]
        assert first[: len(got)] == got or got[: len(first)] == first, (first, got, problems[0])
        return
    assert model is not None, f"pdmp refused what pydantic accepts: {problems[0]}"
    ours = json.dumps(dataclasses.asdict(model))
    theirs = json.dumps(oracle.model_dump())
    assert ours == theirs


@pytest.mark.parametrize(
    "doc", VALID, ids=["rmp", "qp-pose", "rmp-pose-several", "qp-pose-stiffness"]
)
def test_fitted_models_validate_alike(doc: dict[str, Any]) -> None:
    _compare(doc)
    model, problems = model_json.validate(doc)
    assert model is not None and problems == []


@settings(max_examples=3000, deadline=None, derandomize=True)
@given(
    which=st.integers(0, len(VALID) - 1),
    pick=st.integers(0, 10_000),
    action=st.integers(0, 4),
    odd=st.sampled_from(ODD),
    twice=st.booleans(),
)
def test_mutated_models_are_judged_as_pydantic_judges_them(
    which: int, pick: int, action: int, odd: Any, twice: bool
) -> None:
    doc = VALID[which]
    nodes = _nodes(doc)
    doc = _mutate(doc, nodes[pick % len(nodes)], action, odd)
    if twice:
        nodes = _nodes(doc)
        doc = _mutate(doc, nodes[(pick * 7919) % len(nodes)], (action + 1) % 5, odd)
    _compare(doc)


def test_every_problem_is_counted() -> None:
    doc = copy.deepcopy(VALID[0])
    doc["diagnostics"]["harmonics"] = 2.0
    doc["provenance"]["samples"] = True
    doc["zz"] = 1
    model, problems = model_json.validate(doc)
    assert model is None
    assert [".".join(map(str, p)) for p, _ in problems] == [
        "diagnostics.harmonics",
        "provenance.samples",
        "zz",
    ]
    with pytest.raises(ValidationError) as exc:
        ModelFile.model_validate(doc)
    assert len(exc.value.errors()) == len(problems)
