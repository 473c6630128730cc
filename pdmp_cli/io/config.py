"""Fit configurations: YAML files (``configs/*.yaml``) of hyperparameters, validated with pydantic.

Every key is optional; command-line flags override what a file sets. YAML is read with
``yaml.safe_load`` only.
"""

from __future__ import annotations

from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from pdmp_cli.core.errors import InputError
from pdmp_cli.io.tabular import read_bytes

__all__ = ["FitConfig", "load_config"]

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class FitConfig(BaseModel):
    """Hyperparameters of ``pdmp fit`` (see ``configs/default.yaml`` for what each one does)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    method: Literal["rmp", "qp"] | None = None
    period: Positive | None = None
    alpha_z: Positive | None = None
    beta_z: Positive | None = None
    n_basis: Annotated[int, Field(ge=3)] | None = None
    h: Positive | None = None
    amplitude: Positive | Annotated[list[Positive], Field(min_length=3, max_length=3)] | None = None
    regression: Literal["lstsq", "lwr", "rls"] | None = None
    ridge: Annotated[float, Field(ge=0)] | None = None
    forgetting: Annotated[float, Field(gt=0, le=1)] | None = None
    harmonics: Annotated[int, Field(ge=1)] | None = None
    integrator: Literal["exact", "euler", "rkmk4"] | None = None
    substeps: Annotated[int, Field(ge=1)] | None = None
    centre: Literal["mean", "first"] | None = None
    goal: (
        Literal["mean", "identity"]
        | Annotated[list[float], Field(min_length=4, max_length=4)]
        | None
    ) = None


def load_config(path: str) -> FitConfig:
    """Read a YAML config; errors name the file and the key."""
    data = read_bytes(path)
    try:
        raw = yaml.safe_load(data) if data.strip() else {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{path}: invalid YAML{where}") from None
    if not isinstance(raw, dict):
        raise InputError(f"{path}: expected a mapping of hyperparameters, got {type(raw).__name__}")
    try:
        return FitConfig.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"])
        raise InputError(f"{path}: key {key}: {err['msg']}") from None
