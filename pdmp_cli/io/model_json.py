"""The model file: versioned JSON, validated with pydantic on load.

Format ``pdmp-model``, version 1 (the README's "Model file" section documents every key). The loader
maps ``method`` through a closed table and never imports or evaluates anything named in the file.
"""

from __future__ import annotations

import json
import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from pdmp_cli import __version__
from pdmp_cli.core.errors import InputError, ModelFormatError
from pdmp_cli.core.qp import QpDmp
from pdmp_cli.core.quaternion_dmp import FitReport, PeriodicQuaternionDmp
from pdmp_cli.core.rmp import RmpDmp

__all__ = [
    "FORMAT",
    "VERSION",
    "ModelFile",
    "dumps",
    "estimator_from_model",
    "loads",
    "model_from_fit",
]

FORMAT = "pdmp-model"
VERSION = 1
ESTIMATORS: dict[str, type[PeriodicQuaternionDmp]] = {"rmp": RmpDmp, "qp": QpDmp}

Bounded = Annotated[float, Field(ge=-1e9, le=1e9, allow_inf_nan=False)]
Vec3 = Annotated[list[Bounded], Field(min_length=3, max_length=3)]
Quat = Annotated[list[float], Field(min_length=4, max_length=4)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Hyperparameters(_Strict):
    """Resolved hyperparameters (scikit-learn style: configuration, not learned state)."""

    alpha_z: Annotated[float, Field(gt=0, le=1e4)]
    beta_z: Annotated[float, Field(gt=0, le=1e4)]
    n_basis: Annotated[int, Field(ge=3, le=10_000)]
    h: Annotated[float, Field(gt=0, le=1e7)]
    amplitude: Vec3
    regression: Literal["lstsq", "lwr", "rls"]
    ridge: Annotated[float, Field(ge=0)]
    forgetting: Annotated[float, Field(gt=0, le=1)] = 0.994
    harmonics: Annotated[int, Field(ge=1)] | None
    integrator: Literal["exact", "euler", "rkmk4"]
    substeps: Annotated[int, Field(ge=1, le=10_000)] | None
    centre: Literal["mean", "first"] | None = None
    goal: Literal["mean", "identity"] | Quat | None = None


class State(_Strict):
    """The learned cycle's state at phase 0."""

    q: Quat
    velocity: Vec3


class PositionModel(_Strict):
    """The position DMP of a pose model (metres): kernel weights, goal, phase-0 state."""

    weights: list[Vec3]
    goal: Vec3
    scale: Vec3
    p0: Vec3
    velocity0: Vec3
    train_max_error_m: Annotated[float, Field(ge=0)]
    train_rms_error_m: Annotated[float, Field(ge=0)]


class Diagnostics(_Strict):
    train_max_error_rad: Annotated[float, Field(ge=0)]
    train_rms_error_rad: Annotated[float, Field(ge=0)]
    harmonics: Annotated[int, Field(ge=1)]
    resampled: bool
    period_source: Literal["given", "estimated", "one-cycle", "oscillator"] = "given"
    period_confidence: Annotated[float, Field(ge=-1, le=1)] | None = None


class Provenance(_Strict):
    input: str
    sha256: str
    samples: Annotated[int, Field(ge=1)]
    duration_s: Annotated[float, Field(ge=0)]
    pdmp_version: str


class ModelFile(_Strict):
    """A fitted periodic quaternion DMP (all quaternions w x y z)."""

    format: Literal["pdmp-model"]
    version: Literal[1]
    method: Literal["rmp", "qp"]
    quaternion_order: Literal["wxyz"]
    period: Annotated[float, Field(ge=1e-3, le=1e6)]
    rate_hz: Annotated[float, Field(gt=0, le=1e7)]
    hyperparameters: Hyperparameters
    weights: list[Vec3]
    centre: Quat | None = None
    tangent_goal: Vec3 | None = None
    goal: Quat | None = None
    state0: State
    position: PositionModel | None = None
    diagnostics: Diagnostics
    provenance: Provenance


def model_from_fit(
    est: PeriodicQuaternionDmp, report: FitReport, *, input_name: str, sha256: str
) -> ModelFile:
    """The model file of a fitted estimator."""
    s = est.learned_state()
    method_keys: dict[str, Any] = (
        {"centre": s["mu"].tolist(), "tangent_goal": s["goal"].tolist()}
        if est.method == "rmp"
        else {"goal": s["goal"].tolist()}
    )
    pos = getattr(est, "position_", None)
    if pos is not None:
        method_keys["position"] = PositionModel(
            weights=pos.weights.tolist(),
            goal=pos.goal.tolist(),
            scale=pos.scale.tolist(),
            p0=pos.p0.tolist(),
            velocity0=pos.velocity0.tolist(),
            train_max_error_m=report.position_max_error_m or 0.0,
            train_rms_error_m=report.position_rms_error_m or 0.0,
        )
    return ModelFile(
        format=FORMAT,
        version=VERSION,
        method=est.method,  # type: ignore[arg-type]
        quaternion_order="wxyz",
        period=s["period"],
        rate_hz=s["rate_hz"],
        hyperparameters=Hyperparameters(**est.hp_),
        weights=s["weights"].tolist(),
        state0=State(q=s["q0"].tolist(), velocity=s["velocity0"].tolist()),
        diagnostics=Diagnostics(
            train_max_error_rad=report.max_error_rad,
            train_rms_error_rad=report.rms_error_rad,
            harmonics=report.harmonics,
            resampled=report.resampled,
            period_source=report.period_source,  # type: ignore[arg-type]
            period_confidence=report.period_confidence,
        ),
        provenance=Provenance(
            input=input_name,
            sha256=sha256,
            samples=report.samples,
            duration_s=report.duration_s,
            pdmp_version=__version__,
        ),
        **method_keys,
    )


def dumps(model: ModelFile) -> str:
    """JSON text of a model; floats are written with ``repr`` so they load back bit for bit."""
    return json.dumps(model.model_dump(mode="json"), indent=1) + "\n"


def _unit(q: list[float], where: str) -> None:
    n = math.sqrt(sum(v * v for v in q))
    if abs(n - 1.0) > 1e-9:
        raise ModelFormatError(f"{where}: expected a unit quaternion, got norm {n:.12g}")


def loads(text: str | bytes, name: str = "<model>") -> ModelFile:
    """Parse and validate a model file.

    Raises
    ------
    ModelFormatError
        Not JSON, not a pdmp model (e.g. a trajectory CSV), an unknown version, a missing or
        malformed field (named), or arrays of inconsistent shapes.
    """
    try:
        raw = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        stripped = (
            text.lstrip()[:1] if isinstance(text, str) else text.lstrip()[:1].decode("latin-1")
        )
        if stripped and stripped != "{":
            raise ModelFormatError(
                f"{name}: not a pdmp model (this looks like a CSV trajectory or other text); "
                "expected the JSON written by pdmp fit"
            ) from None
        if isinstance(exc, UnicodeDecodeError):
            raise ModelFormatError(f"{name}: not UTF-8 text, expected a JSON model") from None
        raise ModelFormatError(f"{name}: invalid JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise ModelFormatError(f'{name}: not a pdmp model (expected "format": "{FORMAT}")')
    version = raw.get("version")
    if isinstance(version, int) and version > VERSION:
        raise ModelFormatError(
            f"{name}: model version {version} is newer than this pdmp ({__version__}) reads "
            f"(version {VERSION}); upgrade pdmp"
        )
    try:
        model = ModelFile.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "(top level)"
        raise ModelFormatError(
            f"{name}: field {where}: {err['msg']} ({len(exc.errors())} problem(s) in all)"
        ) from None
    hp = model.hyperparameters
    if len(model.weights) != hp.n_basis:
        raise ModelFormatError(
            f"{name}: field weights: expected {hp.n_basis} x 3 (n_basis x 3), got "
            f"{len(model.weights)} x 3"
        )
    integrators = ESTIMATORS[model.method].integrators
    if hp.integrator not in integrators:
        raise ModelFormatError(
            f"{name}: field hyperparameters.integrator: expected one of {', '.join(integrators)} "
            f"for method {model.method}, got {hp.integrator}"
        )
    required = ("centre", "tangent_goal") if model.method == "rmp" else ("goal",)
    for key in required:
        if getattr(model, key) is None:
            raise ModelFormatError(f"{name}: field {key}: required for method {model.method}")
    if model.position is not None and len(model.position.weights) != hp.n_basis:
        raise ModelFormatError(
            f"{name}: field position.weights: expected {hp.n_basis} x 3 (n_basis x 3), got "
            f"{len(model.position.weights)} x 3"
        )
    _unit(model.state0.q, f"{name}: field state0.q")
    for key in ("centre", "goal"):
        if getattr(model, key) is not None:
            _unit(getattr(model, key), f"{name}: field {key}")
    try:
        estimator_from_model(model)  # the hyperparameters must make a valid estimator too
    except InputError as exc:
        raise ModelFormatError(f"{name}: field hyperparameters: {exc}") from None
    return model


def estimator_from_model(model: ModelFile) -> PeriodicQuaternionDmp:
    """A fitted :class:`RmpDmp` or :class:`QpDmp` from a validated model file."""
    cls = ESTIMATORS[model.method]
    hp = model.hyperparameters.model_dump()
    if model.method == "rmp":
        hp.pop("goal")
    else:
        hp.pop("centre")
    state: dict[str, Any] = {
        "period": model.period,
        "rate_hz": model.rate_hz,
        "weights": np.asarray(model.weights, dtype=float),
        "q0": np.asarray(model.state0.q, dtype=float),
        "velocity0": np.asarray(model.state0.velocity, dtype=float),
    }
    if model.method == "rmp":
        state["mu"] = np.asarray(model.centre, dtype=float)
        state["goal"] = np.asarray(model.tangent_goal, dtype=float)
    else:
        state["goal"] = np.asarray(model.goal, dtype=float)
    est = cls.from_learned_state(hp, state)
    est.position_ = None
    if model.position is not None:
        from pdmp_cli.core.position import PositionPart

        mp = model.position
        est.position_ = PositionPart(
            weights=np.asarray(mp.weights, dtype=float),
            goal=np.asarray(mp.goal, dtype=float),
            p0=np.asarray(mp.p0, dtype=float),
            velocity0=np.asarray(mp.velocity0, dtype=float),
            scale=np.asarray(mp.scale, dtype=float),
        )
    return est
