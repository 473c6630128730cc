"""What a model file's structure cannot say: its hyperparameters against the method's schema,
its state against the estimator's table (shapes, unit quaternions, SPD matrices, bounds), a
carried stiffness profile as a model of the stiffness method on the same period."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from pdmp_cli.core.errors import ModelFormatError
from pdmp_cli.core.methods import MATRIX, METHODS, STIFFNESS_METHOD
from pdmp_cli.core.options import PERIOD
from pdmp_cli.core.schema import ParameterError, resolve

if TYPE_CHECKING:
    from pdmp_cli.io.model_json import ModelFile

__all__ = ["RATE_MAX_HZ", "check_content"]

RATE_MAX_HZ = 1e7
"""Largest sample rate (Hz) a model file may record."""


def _unit(q: Any, where: str) -> None:
    n = math.sqrt(sum(v * v for v in q))
    if abs(n - 1.0) > 1e-9:
        raise ModelFormatError(f"{where}: expected a unit quaternion, got norm {n:.12g}")


def _spd(m: Any, where: str) -> None:
    a = np.asarray(m, dtype=float)
    scale = float(np.max(np.abs(a)))
    if not np.all(a == a.T):
        raise ModelFormatError(f"{where}: expected a symmetric matrix")
    lam = np.linalg.eigvalsh(a)
    if not (lam[0] > 0.0 and lam[-1] <= 1e8 * lam[0]):
        raise ModelFormatError(
            f"{where}: expected a positive-definite matrix with condition number at most 1e8, "
            f"got eigenvalues {lam[0]:.6g} to {lam[-1]:.6g} (largest entry {scale:.6g})"
        )


def check_content(model: ModelFile, name: str) -> None:
    """What the structure cannot say: hyperparameters against the method's schema, the state
    against the estimator's table (shapes, unit quaternions, bounds); a carried stiffness
    profile as an ``spd`` model on the same period."""
    if model.method not in METHODS:
        raise ModelFormatError(
            f"{name}: field method: expected one of {', '.join(METHODS)}, got {model.method!r}"
        )
    _check_kind_fields(model, name)
    hp = _check_state(model.method, model.hyperparameters, model.state, name, "")
    if model.stiffness is not None:
        if METHODS[model.method].kind == MATRIX:
            raise ModelFormatError(
                f"{name}: field stiffness: an {model.method} model is a profile itself "
                "(expected null)"
            )
        carried = model.stiffness
        _check_state(STIFFNESS_METHOD, carried.hyperparameters, carried.state, name, "stiffness.")
        if carried.state["period"] != model.state["period"]:
            raise ModelFormatError(
                f"{name}: field stiffness.state.period: expected the model's period "
                f"{model.state['period']!r}, got {carried.state['period']!r}"
            )
    if model.position is not None and len(model.position.weights) != hp["n_basis"]:
        raise ModelFormatError(
            f"{name}: field position.weights: expected {hp['n_basis']} x 3 (n_basis x 3), got "
            f"{len(model.position.weights)} x 3"
        )


def _check_kind_fields(model: ModelFile, name: str) -> None:
    """The fields of the model's kind present, the other kind's absent: an orientation model's
    ``quaternion_order`` and errors in radians, an SPD profile's unitless errors."""
    d = model.diagnostics
    radians = ("train_max_error_rad", "train_rms_error_rad")
    plain = ("train_max_error", "train_rms_error")
    if METHODS[model.method].kind == MATRIX:
        wanted, other = plain, radians
        if model.quaternion_order is not None:
            raise ModelFormatError(
                f"{name}: field quaternion_order: a model of method {model.method} holds "
                "matrices, not quaternions (expected no such field)"
            )
    else:
        wanted, other = radians, plain
        if model.quaternion_order is None:
            raise ModelFormatError(f'{name}: field quaternion_order: missing (expected "wxyz")')
    for key in wanted:
        if getattr(d, key) is None:
            raise ModelFormatError(
                f"{name}: field diagnostics.{key}: missing or null (expected a number >= 0)"
            )
    for key in other:
        if getattr(d, key) is not None:
            raise ModelFormatError(
                f"{name}: field diagnostics.{key}: not a field of a model of method "
                f"{model.method} (its errors are diagnostics.{wanted[0]} and {wanted[1]})"
            )


def _check_state(
    method: str, hyperparameters: dict, state: dict, name: str, prefix: str
) -> dict[str, Any]:
    """Hyperparameters against ``method``'s schema and the state against its estimator's table;
    fields named ``prefix`` + key. Returns the resolved hyperparameters."""
    spec = METHODS[method]
    try:
        hp = resolve(spec.params, hyperparameters, owner=f"method {method}")
    except ParameterError as exc:
        raise ModelFormatError(
            f"{name}: field {prefix}hyperparameters.{exc.param}: {exc.reason}"
        ) from None
    cls = spec.estimator_class()
    table = cls.STATE
    for key in state:
        if key not in table:
            raise ModelFormatError(
                f"{name}: field {prefix}state.{key}: not part of a {method} model "
                f"(expected {', '.join(table)})"
            )
    for key, (shape, kind) in table.items():
        where = f"{name}: field {prefix}state.{key}"
        if key not in state:
            raise ModelFormatError(f"{where}: required for method {method}")
        try:
            want = cls.state_shape(key, hp)
        except KeyError as exc:
            raise ModelFormatError(
                f"{name}: field {prefix}hyperparameters.{exc.args[0]}: required for method {method}"
            ) from None
        got = _shape(state[key])
        if got != want:
            dims = " x ".join(str(d) for d in shape)
            raise ModelFormatError(
                f"{where}: expected shape {' x '.join(map(str, want))} ({dims}), got "
                f"{_shape_text(got)}"
            )
        value = state[key]
        if kind == "quaternion":
            _unit(value, where)
        elif kind == "spd":
            _spd(value, where)
        elif kind == "seconds":
            try:
                PERIOD.check(value)
            except ParameterError as exc:
                raise ModelFormatError(f"{where}: {exc.reason}") from None
        elif kind == "hertz" and not 0.0 < value <= RATE_MAX_HZ:
            raise ModelFormatError(
                f"{where}: expected a rate in (0, {RATE_MAX_HZ:.0e}] Hz, got {value!r}"
            )
    return hp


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
