"""pdmp: periodic Dynamic Movement Primitives for unit-quaternion (orientation) trajectories.

The Python API (:mod:`pdmp_cli.api`)::

    import pdmp_cli as pdmp
    demo = pdmp.read_trajectory("demo.bag", topic="/ee_pose")
    model = pdmp.fit(demo, method="qp", period=2.0)
    out = model.rollout(cycles=3, rate=200.0, start=demo.q_wxyz[0])
    pdmp.save_model(model, "model.json"); same = pdmp.load_model("model.json")

Quaternions are ``[w, x, y, z]`` (Hamilton), angles in radians, times in seconds.

Layers (imports run one way): :mod:`pdmp_cli.cli` (typer commands) -> :mod:`pdmp_cli.io` (files,
formats, figures) -> :mod:`pdmp_cli.core` (numerics, no I/O). The names below load on first use,
so ``import pdmp_cli`` (and ``pdmp --help``) stays light.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "Estimator",
    "FitOptions",
    "FollowState",
    "Follower",
    "InputError",
    "ModelFormatError",
    "OnlineLearning",
    "PdmpError",
    "PeriodicQuaternionDmp",
    "PhaseStepping",
    "QpDmp",
    "RmpDmp",
    "Rollout",
    "SpdDemo",
    "SpdDmp",
    "Trajectory",
    "__version__",
    "fit",
    "load_model",
    "methods",
    "read_spd_profile",
    "read_trajectory",
    "save_model",
    "write_trajectory",
]

_EXPORTS = {
    "METHODS": "pdmp_cli.core.methods",
    "Estimator": "pdmp_cli.core.dmp.estimator",
    "OnlineLearning": "pdmp_cli.core.dmp.stepping",
    "PeriodicQuaternionDmp": "pdmp_cli.core.dmp.quaternion_dmp",
    "PhaseStepping": "pdmp_cli.core.dmp.stepping",
    "FollowState": "pdmp_cli.core.online.playback",
    "Follower": "pdmp_cli.core.online.follow",
    "FitOptions": "pdmp_cli.core.options",
    "InputError": "pdmp_cli.core.errors",
    "ModelFormatError": "pdmp_cli.core.errors",
    "PdmpError": "pdmp_cli.core.errors",
    "QpDmp": "pdmp_cli.core.methods.qp",
    "RmpDmp": "pdmp_cli.core.methods.rmp",
    "Rollout": "pdmp_cli.core.dmp.rollout",
    "SpdDemo": "pdmp_cli.core.methods.spd",
    "SpdDmp": "pdmp_cli.core.methods.spd",
    "Trajectory": "pdmp_cli.core.trajectory",
    "fit": "pdmp_cli.api",
    "load_model": "pdmp_cli.api",
    "methods": "pdmp_cli.api",
    "read_spd_profile": "pdmp_cli.api",
    "read_trajectory": "pdmp_cli.api",
    "save_model": "pdmp_cli.api",
    "write_trajectory": "pdmp_cli.io.export",
}

if TYPE_CHECKING:
    from pdmp_cli.api import (
        fit,
        load_model,
        methods,
        read_spd_profile,
        read_trajectory,
        save_model,
    )
    from pdmp_cli.core.dmp.estimator import Estimator
    from pdmp_cli.core.dmp.quaternion_dmp import PeriodicQuaternionDmp
    from pdmp_cli.core.dmp.rollout import Rollout
    from pdmp_cli.core.dmp.stepping import OnlineLearning, PhaseStepping
    from pdmp_cli.core.errors import InputError, ModelFormatError, PdmpError
    from pdmp_cli.core.methods import METHODS
    from pdmp_cli.core.methods.qp import QpDmp
    from pdmp_cli.core.methods.rmp import RmpDmp
    from pdmp_cli.core.methods.spd import SpdDemo, SpdDmp
    from pdmp_cli.core.online.follow import Follower
    from pdmp_cli.core.online.playback import FollowState
    from pdmp_cli.core.options import FitOptions
    from pdmp_cli.core.trajectory import Trajectory
    from pdmp_cli.io.export import write_trajectory


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'pdmp_cli' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
