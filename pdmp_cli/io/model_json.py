"""The model file: versioned JSON, validated on load.

Format ``pdmp-model``, version 2 (the README's "Model file" section documents every key):
``hyperparameters`` are checked against the method's schema (:mod:`pdmp_cli.core.methods`) and
``state`` against the estimator's :attr:`~pdmp_cli.core.quaternion_dmp.PeriodicQuaternionDmp.STATE`
table, so no key list of a method is repeated here. Version-1 files (state keys at the top level)
still load. The loader maps ``method`` through the closed method table and never imports or
evaluates anything named in the file.
"""

from __future__ import annotations

import json
import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from pdmp_cli import __version__
from pdmp_cli.core.demo import FitReport
from pdmp_cli.core.errors import InputError, ModelFormatError
from pdmp_cli.core.methods import METHODS, PERIOD
from pdmp_cli.core.quaternion_dmp import PeriodicQuaternionDmp
from pdmp_cli.core.schema import ParameterError, resolve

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
VERSION = 2
READS = (1, 2)
"""Versions this pdmp loads."""

LIMIT = 1e9
"""Largest magnitude of any learned number."""

RATE_MAX_HZ = 1e7

Bounded = Annotated[float, Field(ge=-LIMIT, le=LIMIT, allow_inf_nan=False)]
Vec3 = Annotated[list[Bounded], Field(min_length=3, max_length=3)]
Array = Bounded | list[Bounded] | list[list[Bounded]]


class _Strict(BaseModel):
    # strict: "2.0" is not a number, true is not 1
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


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
    cycles: Annotated[int, Field(ge=1)] | None = None
    cycle_spread_rms_rad: Annotated[float, Field(ge=0)] | None = None
    mean_cycle_error_max_rad: Annotated[float, Field(ge=0)] | None = None
    # Recording time (s) of the first and last sample fitted, when the segment rule kept a part.
    fit_window_s: Annotated[list[Bounded], Field(min_length=2, max_length=2)] | None = None


class InputRecord(_Strict):
    """One of several demonstrations a model was fitted on."""

    input: str
    sha256: str
    samples: Annotated[int, Field(ge=1)]


class Provenance(_Strict):
    input: str
    sha256: str
    samples: Annotated[int, Field(ge=1)]
    duration_s: Annotated[float, Field(ge=0)]
    pdmp_version: str
    inputs: Annotated[list[InputRecord], Field(min_length=2, max_length=1000)] | None = None


class ModelFile(_Strict):
    """A fitted periodic quaternion DMP (all quaternions w x y z)."""

    format: Literal["pdmp-model"]
    version: Literal[2]
    method: str  # a name of the method table, checked by _check_content
    quaternion_order: Literal["wxyz"]
    hyperparameters: dict[str, Any]
    state: dict[str, Array]
    position: PositionModel | None = None
    diagnostics: Diagnostics
    provenance: Provenance


def model_from_fit(
    est: PeriodicQuaternionDmp,
    report: FitReport | None = None,
    *,
    input_name: str | None = None,
    sha256: str | None = None,
) -> ModelFile:
    """The model file of a fitted estimator (its own fit report and input by default).

    Raises
    ------
    InputError
        When a learned value falls outside what a model file holds (e.g. weights beyond
        +-1e9 from a degenerate demonstration): the fit is refused, not written unloadable.
    """
    report = est.fit_report_ if report is None else report
    input_name = est.input_ if input_name is None else input_name
    sha256 = est.input_sha256_ if sha256 is None else sha256
    state = {
        k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in est.learned_state().items()
    }
    pos = getattr(est, "position_", None)
    try:
        position = None
        if pos is not None:
            position = PositionModel(
                weights=pos.weights.tolist(),
                goal=pos.goal.tolist(),
                scale=pos.scale.tolist(),
                p0=pos.p0.tolist(),
                velocity0=pos.velocity0.tolist(),
                train_max_error_m=report.position_max_error_m or 0.0,
                train_rms_error_m=report.position_rms_error_m or 0.0,
            )
        model = ModelFile(
            format=FORMAT,
            version=VERSION,
            method=est.method,
            quaternion_order="wxyz",
            hyperparameters=dict(est.hp_),
            state=state,
            position=position,
            diagnostics=Diagnostics(
                train_max_error_rad=report.max_error_rad,
                train_rms_error_rad=report.rms_error_rad,
                harmonics=report.harmonics,
                resampled=report.resampled,
                period_source=report.period_source,  # type: ignore[arg-type]
                period_confidence=report.period_confidence,
                cycles=report.cycles,
                cycle_spread_rms_rad=report.cycle_spread_rms_rad,
                mean_cycle_error_max_rad=report.mean_cycle_error_max_rad,
                fit_window_s=None if report.window_s is None else list(report.window_s),
            ),
            provenance=Provenance(
                input=input_name,
                sha256=sha256,
                samples=report.samples,
                duration_s=report.duration_s,
                pdmp_version=__version__,
                inputs=None
                if getattr(est, "inputs_", None) is None
                else [InputRecord(input=n, sha256=h, samples=k) for n, h, k in est.inputs_],
            ),
        )
        _check_content(model, "the fitted model")
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise InputError(
            f"the fit produced a value a model file cannot hold ({where}: {err['msg']}); "
            "the demonstration or the hyperparameters are degenerate"
        ) from None
    except ModelFormatError as exc:
        raise InputError(f"the fit produced an invalid model: {exc}") from None
    return model


def dumps(model: ModelFile) -> str:
    """JSON text of a model; floats are written with ``repr`` so they load back bit for bit."""
    return json.dumps(model.model_dump(mode="json"), indent=1) + "\n"


def _unit(q: Any, where: str) -> None:
    n = math.sqrt(sum(v * v for v in q))
    if abs(n - 1.0) > 1e-9:
        raise ModelFormatError(f"{where}: expected a unit quaternion, got norm {n:.12g}")


def _from_version_1(raw: dict[str, Any]) -> dict[str, Any]:
    """A version-1 model as version 2: the learned state moved under ``"state"``."""
    raw = dict(raw)
    state: dict[str, Any] = {}
    for key in ("period", "rate_hz", "weights"):
        if key in raw:
            state[key] = raw.pop(key)
    state0 = raw.pop("state0", None)
    if isinstance(state0, dict):
        state.update({"q0": state0.get("q"), "velocity0": state0.get("velocity")})
    renames = {"centre": "mu", "tangent_goal": "goal"} if raw.get("method") == "rmp" else {}
    for old in ("centre", "tangent_goal", "goal"):
        if old in raw:
            value = raw.pop(old)
            if value is not None:
                state[renames.get(old, old)] = value
    hp = raw.get("hyperparameters")
    spec = METHODS.get(raw.get("method"))  # type: ignore[arg-type]
    if isinstance(hp, dict) and spec is not None:  # it wrote the other method's option as null
        names = {p.name for p in spec.params}
        raw["hyperparameters"] = {k: v for k, v in hp.items() if v is not None or k in names}
    raw["state"] = state
    raw["version"] = 2
    return raw


class _DuplicateKey(Exception):
    """A JSON object with one key twice (``json`` would keep the last silently)."""


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


def loads(text: str | bytes, name: str = "<model>") -> ModelFile:
    """Parse and validate a model file (version 1 or 2; a version-1 file is returned as 2).

    Raises
    ------
    ModelFormatError
        Not JSON, not a pdmp model (e.g. a trajectory CSV), an unknown version, a missing or
        malformed field (named), or arrays of inconsistent shapes.
    """
    try:
        raw = json.loads(text, object_pairs_hook=_unique_keys)
    except _DuplicateKey as exc:
        raise ModelFormatError(
            f"{name}: key {exc.args[0]!r} appears twice in one object; a model file has each "
            "field once"
        ) from None
    except RecursionError:
        raise ModelFormatError(
            f"{name}: JSON nested too deeply to be a pdmp model (expected the JSON written by "
            "pdmp fit)"
        ) from None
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
    except ValueError:  # an integer beyond Python's 4300-digit conversion limit
        raise ModelFormatError(
            f"{name}: a number with more than 4300 digits; not a pdmp model"
        ) from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise ModelFormatError(f'{name}: not a pdmp model (expected "format": "{FORMAT}")')
    version = raw.get("version")
    if type(version) is int and version > VERSION:
        raise ModelFormatError(
            f"{name}: model version {version} is newer than this pdmp ({__version__}) reads "
            f"(version {VERSION}); upgrade pdmp"
        )
    if type(version) is not int or version not in READS:
        raise ModelFormatError(
            f"{name}: field version: expected one of {', '.join(map(str, READS))}, got {version!r}"
        )
    if version == 1:
        raw = _from_version_1(raw)
    try:
        model = ModelFile.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "(top level)"
        raise ModelFormatError(
            f"{name}: field {where}: {err['msg']} ({len(exc.errors())} problem(s) in all)"
        ) from None
    _check_content(model, name)
    return model


def _check_content(model: ModelFile, name: str) -> None:
    """What the structure cannot say: hyperparameters against the method's schema, the state
    against the estimator's table (shapes, unit quaternions, bounds)."""
    spec = METHODS.get(model.method)
    if spec is None:
        raise ModelFormatError(
            f"{name}: field method: expected one of {', '.join(METHODS)}, got {model.method!r}"
        )
    try:
        hp = resolve(spec.params, model.hyperparameters, owner=f"method {model.method}")
    except ParameterError as exc:
        raise ModelFormatError(f"{name}: field hyperparameters.{exc.param}: {exc.reason}") from None
    table = spec.estimator_class().STATE
    for key in model.state:
        if key not in table:
            raise ModelFormatError(
                f"{name}: field state.{key}: not part of a {model.method} model "
                f"(expected {', '.join(table)})"
            )
    for key, (shape, kind) in table.items():
        if key not in model.state:
            raise ModelFormatError(f"{name}: field state.{key}: required for method {model.method}")
        want = tuple(hp[d] if isinstance(d, str) else d for d in shape)
        got = _shape(model.state[key])
        if got != want:
            dims = " x ".join(str(d) for d in shape)
            raise ModelFormatError(
                f"{name}: field state.{key}: expected shape {' x '.join(map(str, want))} "
                f"({dims}), got {_shape_text(got)}"
            )
        value = model.state[key]
        if kind == "quaternion":
            _unit(value, f"{name}: field state.{key}")
        elif kind == "seconds":
            try:
                PERIOD.check(value)
            except ParameterError as exc:
                raise ModelFormatError(f"{name}: field state.{key}: {exc.reason}") from None
        elif kind == "hertz" and not 0.0 < value <= RATE_MAX_HZ:
            raise ModelFormatError(
                f"{name}: field state.{key}: expected a rate in (0, {RATE_MAX_HZ:.0e}] Hz, "
                f"got {value!r}"
            )
    if model.position is not None and len(model.position.weights) != hp["n_basis"]:
        raise ModelFormatError(
            f"{name}: field position.weights: expected {hp['n_basis']} x 3 (n_basis x 3), got "
            f"{len(model.position.weights)} x 3"
        )


def _shape(value: Any) -> tuple[int, ...] | None:
    """The shape of nested lists, or None when ragged."""
    if not isinstance(value, list):
        return ()
    inner = {_shape(v) for v in value}
    if len(inner) > 1 or None in inner:
        return None
    return (len(value), *(inner.pop() if inner else ()))


def _shape_text(shape: tuple[int, ...] | None) -> str:
    if shape is None:
        return "rows of different lengths"
    return " x ".join(map(str, shape)) or "a number"


def estimator_from_model(model: ModelFile) -> PeriodicQuaternionDmp:
    """A fitted estimator of the model's method from a validated model file."""
    cls = METHODS[model.method].estimator_class()
    est = cls.from_learned_state(model.hyperparameters, model.state)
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
