"""The method table: the one place a method is registered, with its hyperparameter schema, its
estimator and its kind (the other declared options are in :mod:`pdmp_cli.core.options`).

``METHODS`` maps a method name (``--method``, the model file's ``"method"``) to a
:class:`MethodSpec`: its schema and its estimator class, imported on first use (so that
``pdmp fit --help`` reads the schema without loading numpy). Adding a method is one new core
module with the estimator and one entry here.

Standard library only.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from pdmp_cli.core.schema import Param

if TYPE_CHECKING:
    from pdmp_cli.core.dmp.estimator import Estimator

__all__ = [
    "DEFAULT_METHOD",
    "MATRIX",
    "METHODS",
    "ORIENTATION",
    "SHARED",
    "STIFFNESS_METHOD",
    "MethodSpec",
    "method_spec",
    "methods_of",
]

MAX_BASIS = 1000
"""Most kernels: the fit's phase grid is 16 N x N (128 MB at N = 1000)."""

SHARED: tuple[Param, ...] = (
    Param(
        "alpha_z",
        "float",
        48.0,
        "Damping gain alpha_z of the transformation system.",
        "--alpha-z",
        lo=0.0,
        hi=1e4,
        lo_open=True,
    ),
    Param(
        "beta_z",
        "float",
        None,
        "Stiffness gain beta_z.",
        "--beta-z",
        lo=0.0,
        hi=1e4,
        lo_open=True,
        auto="alpha_z / 4 (critical damping)",
        derive=lambda hp: hp["alpha_z"] / 4.0,
    ),
    Param(
        "n_basis",
        "int",
        50,
        "Number of von Mises kernels N.",
        "--basis",
        lo=3,
        hi=MAX_BASIS,
    ),
    Param(
        "h",
        "float",
        None,
        "Kernel width h of psi_i = exp(h (cos(phi - c_i) - 1)).",
        "--width",
        lo=0.0,
        hi=1e6,
        lo_open=True,
        auto="2.5 N",
        derive=lambda hp: 2.5 * hp["n_basis"],
    ),
    Param(
        "amplitude",
        "amplitude",
        1.0,
        "Amplitude modulation r (diagonal of A_r), per axis.",
        "--amplitude",
        lo=1e-3,
        hi=1e3,
        metavar="R[,R,R]",
    ),
    Param(
        "regression",
        "choice",
        "lstsq",
        "Weights: lstsq (global least squares), lwr (locally weighted regression) or rls "
        "(recursive least squares over the samples in time order, with forgetting).",
        "--regression",
        choices=("lstsq", "lwr", "rls"),
    ),
    Param("ridge", "float", 0.0, "Ridge penalty ridge * ‖w‖² of lstsq.", "--ridge", lo=0.0, hi=1e6),
    Param(
        "forgetting",
        "float",
        0.994,
        "Forgetting factor lambda of rls (1: no forgetting).",
        "--forgetting",
        lo=0.5,
        hi=1.0,
    ),
    Param(
        "harmonics",
        "int",
        None,
        "Fourier harmonics kept when smoothing the demonstration (fewer smooth more noise).",
        "--harmonics",
        lo=1,
        hi=500,
        auto="chosen by generalised cross-validation, up to "
        "min(N / 2, (samples per cycle - 1) / 2)",
    ),
    Param(
        "substeps",
        "int",
        None,
        "Integration steps per output sample.",
        "--substeps",
        lo=1,
        hi=1000,
        auto="chosen from the stiffness and the step",
    ),
)


def _integrator(choices: tuple[str, ...], help_: str) -> Param:
    return Param(
        "integrator",
        "choice",
        choices[0],
        "Integrator: " + help_,
        "--integrator",
        choices=choices,
    )


ORIENTATION = "orientation"
"""The kind of a method that learns a unit-quaternion trajectory (and, optionally, positions and
a carried stiffness profile): its estimator follows, generates poses and plots on S³."""
MATRIX = "matrix"
"""The kind of a method that learns a symmetric positive-definite matrix profile (stiffness,
damping): it is fitted from a profile table and replays matrices; there is no motion to follow."""


@dataclass(frozen=True)
class MethodSpec:
    """A registered method: its name, one-line summary, schema, estimator and kind.

    ``estimator`` is ``"module:Class"`` inside pdmp (a closed table: never a name from a file).
    ``kind`` (:data:`ORIENTATION` or :data:`MATRIX`) is what the commands dispatch on: which
    demonstrations a fit reads, what a rollout writes, whether a model can be followed.
    """

    name: str
    summary: str
    params: tuple[Param, ...]
    estimator: str
    kind: str = ORIENTATION

    def estimator_class(self) -> type[Estimator]:
        """The estimator, checked to be a complete :class:`~pdmp_cli.core.dmp.estimator.Estimator`
        of this method (every abstract hook supplied); a :class:`TypeError` names what is
        missing, before any data is read."""
        module, _, name = self.estimator.partition(":")
        cls = getattr(importlib.import_module(module), name)
        from pdmp_cli.core.dmp.estimator import Estimator

        if not (isinstance(cls, type) and issubclass(cls, Estimator)) or cls.method != self.name:
            raise TypeError(
                f"method {self.name}: {self.estimator} is not an Estimator with method = "
                f"{self.name!r}"
            )
        from pdmp_cli.core.dmp.stepping import PhaseStepping

        missing = sorted(getattr(cls, "__abstractmethods__", ()))
        if issubclass(cls, PhaseStepping) and not isinstance(getattr(cls, "PHASE_SIZE", None), int):
            missing.append("PHASE_SIZE")
        if missing:
            raise TypeError(f"method {self.name}: {self.estimator} lacks {', '.join(missing)}")
        return cls

    def steps_in_phase(self) -> bool:
        """Whether the method's models can be followed (``pdmp follow``):
        :class:`~pdmp_cli.core.dmp.stepping.PhaseStepping`."""
        from pdmp_cli.core.dmp.stepping import PhaseStepping

        return issubclass(self.estimator_class(), PhaseStepping)

    def learns_online(self) -> bool:
        """Whether the method learns row by row (``follow --learn``, ``fit --online``):
        :class:`~pdmp_cli.core.dmp.stepping.OnlineLearning`."""
        from pdmp_cli.core.dmp.stepping import OnlineLearning

        return issubclass(self.estimator_class(), OnlineLearning)

    def param(self, name: str) -> Param:
        return next(p for p in self.params if p.name == name)


METHODS: dict[str, MethodSpec] = {
    "rmp": MethodSpec(
        "rmp",
        "RMP-DMP: a classic periodic DMP in the tangent space at a centre",
        (
            *SHARED,
            _integrator(
                ("exact", "euler"),
                "exact (exact linear step, quadratic hold of the forcing term) or euler (the "
                "paper's explicit Euler).",
            ),
            Param(
                "centre",
                "orientation",
                "mean",
                "Tangent-space centre mu: the mean of the demonstration's path, its first sample, "
                "or a quaternion.",
                "--centre",
                choices=("mean", "first"),
                metavar="CENTRE",
            ),
        ),
        "pdmp_cli.core.methods.rmp:RmpDmp",
    ),
    "qp": MethodSpec(
        "qp",
        "QP-DMP: a periodic DMP integrated directly on unit quaternions",
        (
            *SHARED,
            _integrator(
                ("rkmk4", "euler"),
                "rkmk4 (Runge-Kutta-Munthe-Kaas, order 4, on the sphere) or euler (the paper's "
                "scheme).",
            ),
            Param(
                "goal",
                "orientation",
                "mean",
                "Goal orientation g: the mean of the demonstration's path, the identity, or a "
                "quaternion.",
                "--goal",
                choices=("mean", "identity"),
                metavar="GOAL",
            ),
        ),
        "pdmp_cli.core.methods.qp:QpDmp",
    ),
    "spd": MethodSpec(
        "spd",
        "SPD-DMP: a periodic DMP of a symmetric positive-definite matrix profile (stiffness, "
        "damping) in the affine-invariant tangent space at its mean",
        (
            # 100 kernels: the six whitened coordinates of a stiffness profile need them (50
            # reach 1.7e-5 on the sample profile, 100 reach 5e-8, against a 1e-5 target).
            *(
                replace(p, default=100) if p.name == "n_basis" else p
                for p in SHARED
                if p.name != "amplitude"
            ),
            _integrator(
                ("exact", "euler"),
                "exact (exact linear step, quadratic hold of the forcing term) or euler (the "
                "paper's explicit Euler).",
            ),
            Param(
                "size",
                "int",
                None,
                "Matrix size n of an SPD profile.",
                "--matrix-size",
                lo=2,
                hi=6,
                auto="from the demonstration's columns",
            ),
        ),
        "pdmp_cli.core.methods.spd:SpdDmp",
        MATRIX,
    ),
}

STIFFNESS_METHOD = "spd"
"""The method a stiffness profile carried by an orientation model is learned with."""

DEFAULT_METHOD = "rmp"
"""The method of a fit that names none."""


def method_spec(name: str) -> MethodSpec:
    """The table entry of ``name``, or :class:`ParameterError` listing the methods."""
    if name not in METHODS:
        from pdmp_cli.core.schema import ParameterError

        raise ParameterError("method", f"expected one of {', '.join(METHODS)}, got {name!r}")
    return METHODS[name]


def methods_of(name: str) -> tuple[str, ...]:
    """The methods whose schema has the hyperparameter ``name``."""
    return tuple(m.name for m in METHODS.values() if any(p.name == name for p in m.params))
