"""The model file: versioned JSON, validated on load.

Format ``pdmp-model``, version 2 (the README's "Model file" section documents every key):
``hyperparameters`` are checked against the method's schema (:mod:`pdmp_cli.core.methods`) and
``state`` against the estimator's :attr:`~pdmp_cli.core.dmp.estimator.Estimator.STATE`
table, so no key list of a method is repeated here. Version-1 files (state keys at the top level)
still load. The loader maps ``method`` through the closed method table and never imports or
evaluates anything named in the file.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pdmp_cli import __version__
from pdmp_cli.core.dmp.demo import FitReport
from pdmp_cli.core.dmp.estimator import Estimator
from pdmp_cli.core.errors import InputError, ModelFormatError
from pdmp_cli.core.methods import MATRIX, METHODS, STIFFNESS_METHOD
from pdmp_cli.io.model_check import check_content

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

# The structure of a model file is checked by the small validators below, not by pydantic:
# importing pydantic and building its validators cost ~90 ms, more than the whole rollout of a
# short model. The rules are pydantic's strict mode (``"2.0"`` is not a number, ``true``
# is not 1, integers are accepted as floats and stored as floats, unknown keys are refused), and
# ``tests/io/test_model_schema.py`` holds them to pydantic models of the same schema over
# thousands of mutated model files: the same files accepted, the same values, the same first
# problem.

Path = tuple[Any, ...]
Problems = list[tuple[Path, str]]
Check = Callable[[Any, Path, Problems], Any]
_BAD = object()


def _number(ge: float = -LIMIT, le: float = LIMIT) -> Check:
    def check(value: Any, where: Path, problems: Problems) -> Any:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            problems.append((where, "Input should be a valid number"))
            return _BAD
        value = float(value)
        if not math.isfinite(value):
            problems.append((where, "Input should be a finite number"))
        elif value < ge:
            problems.append((where, f"Input should be greater than or equal to {ge:g}"))
        elif value > le:
            problems.append((where, f"Input should be less than or equal to {le:g}"))
        else:
            return value
        return _BAD

    return check


def _integer(ge: int) -> Check:
    def check(value: Any, where: Path, problems: Problems) -> Any:
        if isinstance(value, bool) or not isinstance(value, int):
            problems.append((where, "Input should be a valid integer"))
        elif value < ge:
            problems.append((where, f"Input should be greater than or equal to {ge}"))
        else:
            return value
        return _BAD

    return check


def _kind(kind: type, name: str) -> Check:
    def check(value: Any, where: Path, problems: Problems) -> Any:
        if type(value) is not kind:
            problems.append((where, f"Input should be a valid {name}"))
            return _BAD
        return value

    return check


def _literal(*choices: Any) -> Check:
    def check(value: Any, where: Path, problems: Problems) -> Any:
        if not any(type(value) is type(c) and value == c for c in choices):
            want = " or ".join(repr(c) for c in choices)
            problems.append((where, f"Input should be {want}"))
            return _BAD
        return value

    return check


def _optional(inner: Check) -> Check:
    def check(value: Any, where: Path, problems: Problems) -> Any:
        return None if value is None else inner(value, where, problems)

    return check


def _items(value: Any, inner: Check, where: Path, problems: Problems) -> Any:
    out = [inner(v, (*where, i), problems) for i, v in enumerate(value)]
    return _BAD if any(v is _BAD for v in out) else out


def _list(inner: Check, min_length: int = 0, max_length: int | None = None) -> Check:
    def check(value: Any, where: Path, problems: Problems) -> Any:
        if not isinstance(value, list):
            problems.append((where, "Input should be a valid list"))
            return _BAD
        if len(value) < min_length:
            problems.append(
                (where, f"List should have at least {min_length} items, not {len(value)}")
            )
            return _BAD
        if max_length is not None and len(value) > max_length:
            problems.append(
                (where, f"List should have at most {max_length} items, not {len(value)}")
            )
            return _BAD
        return _items(value, inner, where, problems)

    return check


_BOUNDED = _number()
_NONNEGATIVE = _number(ge=0.0, le=math.inf)
_VEC3 = _list(_BOUNDED, 3, 3)


def _array(value: Any, where: Path, problems: Problems) -> Any:
    """A learned array: a number, a list of numbers or a list of lists of numbers (a matrix;
    its shape is checked against the method's state table afterwards)."""
    if not isinstance(value, list):
        return _BOUNDED(value, where, problems)
    if all(isinstance(v, list) for v in value) and value:
        return _items(value, _list(_BOUNDED), where, problems)
    if any(isinstance(v, list) for v in value):
        problems.append((where, "Input should be a list of numbers or a list of lists of numbers"))
        return _BAD
    return _items(value, _BOUNDED, where, problems)


def _mapping(inner: Check | None) -> Check:
    def check(value: Any, where: Path, problems: Problems) -> Any:
        if not isinstance(value, dict):
            problems.append((where, "Input should be a valid dictionary"))
            return _BAD
        if inner is None:
            return dict(value)
        out = {k: inner(v, (*where, k), problems) for k, v in value.items()}
        return _BAD if any(v is _BAD for v in out.values()) else out

    return check


def _rule(check: Check) -> dict[str, Check]:
    """The metadata of a model-file field: its validator."""
    return {"check": check}


def _record(cls: type) -> Check:
    """The validator of a record class: every field by its own rule, unknown keys refused."""
    fields = dataclasses.fields(cls)
    names = {f.name for f in fields}

    def check(value: Any, where: Path, problems: Problems) -> Any:
        if not isinstance(value, dict):
            problems.append((where, "Input should be a valid dictionary or instance"))
            return _BAD
        before = len(problems)
        out = {}
        for f in fields:
            if f.name in value:
                out[f.name] = f.metadata["check"](value[f.name], (*where, f.name), problems)
            elif f.default is dataclasses.MISSING:
                problems.append(((*where, f.name), "Field required"))
        problems.extend(
            ((*where, k), "Extra inputs are not permitted") for k in value if k not in names
        )
        return _BAD if len(problems) > before else cls(**out)

    return check


@dataclass(kw_only=True)
class PositionModel:
    """The position DMP of a pose model (metres): kernel weights, goal, phase-0 state."""

    weights: list[list[float]] = field(metadata=_rule(_list(_VEC3)))
    goal: list[float] = field(metadata=_rule(_VEC3))
    scale: list[float] = field(metadata=_rule(_VEC3))
    p0: list[float] = field(metadata=_rule(_VEC3))
    velocity0: list[float] = field(metadata=_rule(_VEC3))
    train_max_error_m: float = field(metadata=_rule(_NONNEGATIVE))
    train_rms_error_m: float = field(metadata=_rule(_NONNEGATIVE))


@dataclass(kw_only=True)
class StiffnessModel:
    """The stiffness (or damping) profile a model carries on its phase: an ``spd`` model's
    hyperparameters and learned state, and its fit errors (affine-invariant)."""

    hyperparameters: dict[str, Any] = field(metadata=_rule(_mapping(None)))
    state: dict[str, Any] = field(metadata=_rule(_mapping(_array)))
    train_max_error: float = field(metadata=_rule(_NONNEGATIVE))
    train_rms_error: float = field(metadata=_rule(_NONNEGATIVE))


@dataclass(kw_only=True)
class Diagnostics:
    # The limit cycle against the demonstration: geodesic angles (rad) for an orientation
    # model, affine-invariant distances (no unit) for an SPD profile; each model has its pair.
    train_max_error_rad: float | None = field(default=None, metadata=_rule(_optional(_NONNEGATIVE)))
    train_rms_error_rad: float | None = field(default=None, metadata=_rule(_optional(_NONNEGATIVE)))
    train_max_error: float | None = field(default=None, metadata=_rule(_optional(_NONNEGATIVE)))
    train_rms_error: float | None = field(default=None, metadata=_rule(_optional(_NONNEGATIVE)))
    harmonics: int = field(metadata=_rule(_integer(1)))
    resampled: bool = field(metadata=_rule(_kind(bool, "boolean")))
    period_source: str = field(
        default="given", metadata=_rule(_literal("given", "estimated", "one-cycle", "oscillator"))
    )
    period_confidence: float | None = field(
        default=None, metadata=_rule(_optional(_number(-1.0, 1.0)))
    )
    cycles: int | None = field(default=None, metadata=_rule(_optional(_integer(1))))
    cycle_spread_rms_rad: float | None = field(
        default=None, metadata=_rule(_optional(_NONNEGATIVE))
    )
    mean_cycle_error_max_rad: float | None = field(
        default=None, metadata=_rule(_optional(_NONNEGATIVE))
    )
    # Recording time (s) of the first and last sample fitted, when the segment rule kept a part.
    fit_window_s: list[float] | None = field(
        default=None, metadata=_rule(_optional(_list(_BOUNDED, 2, 2)))
    )


_STRING = _kind(str, "string")
_SAMPLES = _integer(1)


@dataclass(kw_only=True)
class InputRecord:
    """One of several demonstrations a model was fitted on."""

    input: str = field(metadata=_rule(_STRING))
    sha256: str = field(metadata=_rule(_STRING))
    samples: int = field(metadata=_rule(_SAMPLES))


@dataclass(kw_only=True)
class Provenance:
    input: str = field(metadata=_rule(_STRING))
    sha256: str = field(metadata=_rule(_STRING))
    samples: int = field(metadata=_rule(_SAMPLES))
    duration_s: float = field(metadata=_rule(_NONNEGATIVE))
    pdmp_version: str = field(metadata=_rule(_STRING))
    inputs: list[InputRecord] | None = field(
        default=None, metadata=_rule(_optional(_list(_record(InputRecord), 2, 1000)))
    )


@dataclass(kw_only=True)
class ModelFile:
    """A fitted periodic quaternion DMP (all quaternions w x y z)."""

    format: str = field(metadata=_rule(_literal(FORMAT)))
    version: int = field(metadata=_rule(_literal(2)))
    # a name of the method table, checked by check_content
    method: str = field(metadata=_rule(_STRING))
    # An orientation model's quaternions are w x y z; an SPD profile's file has none.
    quaternion_order: str | None = field(default=None, metadata=_rule(_optional(_literal("wxyz"))))
    hyperparameters: dict[str, Any] = field(metadata=_rule(_mapping(None)))
    state: dict[str, Any] = field(metadata=_rule(_mapping(_array)))
    position: PositionModel | None = field(
        default=None, metadata=_rule(_optional(_record(PositionModel)))
    )
    stiffness: StiffnessModel | None = field(
        default=None, metadata=_rule(_optional(_record(StiffnessModel)))
    )
    diagnostics: Diagnostics = field(metadata=_rule(_record(Diagnostics)))
    provenance: Provenance = field(metadata=_rule(_record(Provenance)))


_MODEL = _record(ModelFile)


def validate(raw: Any) -> tuple[ModelFile | None, Problems]:
    """A model file's structure checked: the model (ints in float fields made floats) and no
    problems, or None and every problem as (path of keys and indices, message)."""
    problems: Problems = []
    model = _MODEL(raw, (), problems)
    return (None, problems) if model is _BAD else (model, problems)


def _where(path: Path) -> str:
    return ".".join(str(p) for p in path)


def _listed(state: dict[str, Any]) -> dict[str, Any]:
    """A learned state with its arrays as (nested) lists, as the file holds them."""
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in state.items()}


def model_from_fit(
    est: Estimator,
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
    state = _listed(est.learned_state())
    pos = getattr(est, "position_", None)
    position = None
    if pos is not None:
        position = {
            "weights": pos.weights.tolist(),
            "goal": pos.goal.tolist(),
            "scale": pos.scale.tolist(),
            "p0": pos.p0.tolist(),
            "velocity0": pos.velocity0.tolist(),
            "train_max_error_m": report.position_max_error_m or 0.0,
            "train_rms_error_m": report.position_rms_error_m or 0.0,
        }
    inputs = getattr(est, "inputs_", None)
    carried = getattr(est, "stiffness_", None)
    stiffness = None
    if carried is not None:
        stiffness = {
            "hyperparameters": dict(carried.hp_),
            "state": _listed(carried.learned_state()),
            "train_max_error": carried.fit_report_.max_error_rad,
            "train_rms_error": carried.fit_report_.rms_error_rad,
        }
    matrix = METHODS[est.method].kind == MATRIX
    errors = ("train_max_error", "train_rms_error")
    if not matrix:
        errors = ("train_max_error_rad", "train_rms_error_rad")
    raw = {
        "format": FORMAT,
        "version": VERSION,
        "method": est.method,
        "quaternion_order": None if matrix else "wxyz",
        "hyperparameters": dict(est.hp_),
        "state": state,
        "position": position,
        "stiffness": stiffness,
        "diagnostics": {
            errors[0]: report.max_error_rad,
            errors[1]: report.rms_error_rad,
            "harmonics": report.harmonics,
            "resampled": report.resampled,
            "period_source": report.period_source,
            "period_confidence": report.period_confidence,
            "cycles": report.cycles,
            "cycle_spread_rms_rad": report.cycle_spread_rms_rad,
            "mean_cycle_error_max_rad": report.mean_cycle_error_max_rad,
            "fit_window_s": None if report.window_s is None else list(report.window_s),
        },
        "provenance": {
            "input": input_name,
            "sha256": sha256,
            "samples": report.samples,
            "duration_s": report.duration_s,
            "pdmp_version": __version__,
            "inputs": None
            if inputs is None
            else [{"input": n, "sha256": h, "samples": k} for n, h, k in inputs],
        },
    }
    model, problems = validate(raw)
    if model is None:
        where, message = problems[0]
        field = _where(where)
        holder = getattr(est, "stiffness_", None) if field.startswith("stiffness") else est
        if "state.mean" in field and getattr(holder, "mean_", None) is not None:
            raise InputError(
                f"the profile's matrices reach {float(np.max(np.abs(holder.mean_))):.3g}, more "
                f"than the {LIMIT:.0e} a model file holds ({field}): give them in a larger unit "
                "(e.g. kN/m for N/m); the fit does not depend on it"
            )
        raise InputError(
            f"the fit produced a value a model file cannot hold ({field}: {message}); "
            "the demonstration or the hyperparameters are degenerate"
        )
    try:
        check_content(model, "the fitted model")
    except ModelFormatError as exc:
        raise InputError(f"the fit produced an invalid model: {exc}") from None
    return model


def dumps(model: ModelFile) -> str:
    """JSON text of a model; floats are written with ``repr`` so they load back bit for bit.
    ``stiffness`` is left out when the model carries none (as files without one are), and so are
    the fields of the other kind of model (``quaternion_order`` and the ``_rad`` errors of an SPD
    profile, the unitless errors of an orientation model)."""
    raw = dataclasses.asdict(model)
    if raw["stiffness"] is None:
        del raw["stiffness"]
    if raw["quaternion_order"] is None:
        del raw["quaternion_order"]
    for key in ("train_max_error_rad", "train_rms_error_rad", "train_max_error", "train_rms_error"):
        if raw["diagnostics"][key] is None:
            del raw["diagnostics"][key]
    return json.dumps(raw, indent=1) + "\n"


def _profile_names(raw: dict[str, Any]) -> dict[str, Any]:
    """An SPD profile's model as written before it had names of its own: its errors under
    ``train_max_error_rad``/``train_rms_error_rad`` (unitless all the same) and a
    ``quaternion_order``; read as ``train_max_error``/``train_rms_error``, without it."""
    method = raw.get("method")
    spec = METHODS.get(method) if isinstance(method, str) else None
    diagnostics = raw.get("diagnostics")
    if spec is None or spec.kind != MATRIX or not isinstance(diagnostics, dict):
        return raw
    old = ("train_max_error_rad", "train_rms_error_rad")
    if any(k in diagnostics for k in ("train_max_error", "train_rms_error")) or not all(
        k in diagnostics for k in old
    ):
        return raw  # the current names, or a mixture: checked as it is
    if raw.get("quaternion_order", "wxyz") != "wxyz":
        return raw
    diagnostics = dict(diagnostics)
    for unit, plain in zip(old, ("train_max_error", "train_rms_error"), strict=True):
        diagnostics[plain] = diagnostics.pop(unit)
    raw = {k: v for k, v in raw.items() if k != "quaternion_order"}
    raw["diagnostics"] = diagnostics
    return raw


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
    raw = _profile_names(raw)
    model, problems = validate(raw)
    if model is None:
        where, message = problems[0]
        raise ModelFormatError(
            f"{name}: field {_where(where) or '(top level)'}: {message} "
            f"({len(problems)} problem(s) in all)"
        )
    check_content(model, name)
    return model


def estimator_from_model(model: ModelFile) -> Any:
    """A fitted estimator of the model's method from a validated model file."""
    cls = METHODS[model.method].estimator_class()
    est = cls.from_learned_state(model.hyperparameters, model.state)
    est.position_ = None
    if model.position is not None:
        from pdmp_cli.core.dmp.position import PositionPart

        mp = model.position
        est.position_ = PositionPart(
            weights=np.asarray(mp.weights, dtype=float),
            goal=np.asarray(mp.goal, dtype=float),
            p0=np.asarray(mp.p0, dtype=float),
            velocity0=np.asarray(mp.velocity0, dtype=float),
            scale=np.asarray(mp.scale, dtype=float),
        )
    est.stiffness_ = None
    if model.stiffness is not None:
        carried = METHODS[STIFFNESS_METHOD].estimator_class()
        est.stiffness_ = carried.from_learned_state(
            model.stiffness.hyperparameters, model.stiffness.state
        )
    return est
