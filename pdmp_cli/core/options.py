"""The declared options besides a method's hyperparameters: a fit's (and :class:`FitOptions`,
which carries them to the rules), the adaptive oscillator's
and a rollout request's, each a :class:`~pdmp_cli.core.schema.Param` with its bounds (every
command and the API check a value against the same declaration), and :func:`all_params`, what a
config file may set.

Standard library only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from pdmp_cli.core.errors import InputError, expect_one_of, option
from pdmp_cli.core.methods import DEFAULT_METHOD, METHODS
from pdmp_cli.core.schema import Param

__all__ = [
    "AMPLITUDE",
    "CYCLES",
    "DURATION",
    "FIT_OPTIONS",
    "FREQUENCY_SCALE",
    "OSCILLATOR_OPTIONS",
    "PERIOD",
    "RATE",
    "REPLAY_PERIOD",
    "FitOptions",
    "all_params",
]

PERIOD = Param(
    "period",
    "float",
    None,
    "Period of the demonstration in seconds.",
    "--period",
    lo=1e-3,
    hi=1e6,
    auto="estimated from several cycles, or one closed cycle",
)

FIT_OPTIONS: tuple[Param, ...] = (
    Param(
        "method",
        "choice",
        DEFAULT_METHOD,
        "Formulation: " + "; ".join(f"{m.name} ({m.summary})" for m in METHODS.values()) + ".",
        "--method",
        choices=tuple(METHODS),
    ),
    PERIOD,
    Param(
        "phase",
        "choice",
        "time",
        "Phase of each sample: 2 pi t / period, or the adaptive oscillator's (for a "
        "demonstration whose speed drifts).",
        "--phase",
        choices=("time", "oscillator"),
    ),
    Param(
        "segment",
        "choice",
        "auto",
        "auto: fit the steady rhythmic part of a recording with a still or non-rhythmic head or "
        "tail (a note names it); all: every sample.",
        "--segment",
        choices=("auto", "all"),
    ),
    Param(
        "force",
        "bool",
        False,
        "Fit a demonstration pdmp would refuse as beyond the methods' reach (e.g. full "
        "revolutions), with a warning.",
        "--force",
    ),
    Param(
        "position",
        "bool",
        True,
        "Learn the positions of a pose demonstration too (a model of the pose).",
        "--orientation-only",
        flag_help="Ignore positions in the demonstration (no pose model).",
    ),
)
"""What a fit takes besides the method's hyperparameters (also settable in a config file): the
method, and the fields of :class:`FitOptions`."""

_FIT = {p.name: p for p in FIT_OPTIONS}


@dataclass(frozen=True)
class FitOptions:
    """How a demonstration is fitted, besides the method's hyperparameters: one field for each
    entry of :data:`FIT_OPTIONS` but ``method``, its default that entry's, checked against it
    when built.

    ``pdmp fit`` builds one from its flags and the config file, :func:`pdmp_cli.fit` from its
    keywords; it travels unchanged through the estimator's ``fit`` to the rules that read it
    (:func:`pdmp_cli.core.rhythm.steady.period_and_part` the period and the segment rule,
    :func:`pdmp_cli.core.dmp.demo.build_profile` ``force``, the estimator ``phase`` and
    ``position``). An estimator refuses, naming it, an option it does not honour.
    """

    period: float | None = _FIT["period"].default
    phase: str = _FIT["phase"].default
    segment: str = _FIT["segment"].default
    force: bool = _FIT["force"].default
    position: bool = _FIT["position"].default

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _checked(_FIT[f.name], getattr(self, f.name)))

    @classmethod
    def split(
        cls, settings: Mapping[str, Any], base: FitOptions | None = None
    ) -> tuple[FitOptions, dict[str, Any]]:
        """The fit options among ``settings`` (over ``base``) and the other settings (the
        method's hyperparameters), each option checked."""
        if base is not None and not isinstance(base, FitOptions):
            raise InputError(
                f"{option('options')}: expected a FitOptions (e.g. pdmp_cli.FitOptions(segment="
                f"'all')), or the options by name, got {type(base).__name__}"
            )
        names = {f.name for f in fields(cls)}
        given = {k: v for k, v in settings.items() if k in names}
        rest = {k: v for k, v in settings.items() if k not in names}
        return replace(cls() if base is None else base, **given), rest

    def given(self) -> dict[str, Any]:
        """The options set to other than their defaults."""
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if getattr(self, f.name) != _FIT[f.name].default
        }

    def refused(self, honoured: frozenset[str] | None) -> tuple[str, Any] | None:
        """The first option given, and its value, that is not among ``honoured`` (None: all
        are), or None."""
        for name, value in self.given().items():
            if honoured is not None and name not in honoured:
                return name, value
        return None

    def refuse_except(self, honoured: frozenset[str] | None, what: str) -> None:
        """An :class:`InputError` naming the first option given that is not among ``honoured``
        (``what`` names the estimator, e.g. ``method spd``)."""
        refused = self.refused(honoured)
        if refused is not None:
            taken = ", ".join(sorted(honoured or ()))
            raise InputError(
                f"{option(*refused)} does not apply to {what} (its fit options: {taken})"
            )


def _checked(p: Param, value: Any) -> Any:
    """``value`` checked against ``p``: a choice's error in the words of every keyword of the
    API (``segment=...: expected one of 'auto', 'all', got ...``), others as the schema's."""
    if p.kind == "choice":
        return expect_one_of(value, p.choices, p.name)
    return p.check(value)


OSCILLATOR_OPTIONS = (
    Param("k", "float", 10.0, "Oscillator coupling gain K.", "--k", lo=0.0, hi=1e4, lo_open=True),
    Param("m", "int", 10, "Oscillator Fourier terms M.", "--m", lo=0, hi=100),
    Param(
        "eta",
        "float",
        2.0,
        "Oscillator learning rate eta.",
        "--eta",
        lo=0.0,
        hi=1e4,
        lo_open=True,
    ),
    Param(
        "period",
        "float",
        None,
        "Start the oscillator at this period (s).",
        "--period",
        lo=1e-3,
        hi=1e6,
        auto="the estimate",
    ),
)
"""The adaptive oscillator's options (the paper's K, M, eta) and their bounds, declared once."""

# The bounds of a rollout request, declared once: the estimators' rollout methods and
# ``pdmp generate``'s options check these (a flag names its option, the API its keyword).
RATE = Param(
    "rate",
    "float",
    None,
    "Samples per second.",
    "--rate",
    lo=0.0,
    hi=1e6,
    lo_open=True,
    auto="the demonstration's",
)
CYCLES = Param(
    "cycles",
    "float",
    None,
    "Length in cycles.",
    "--cycles",
    lo=0.0,
    hi=1e9,
    lo_open=True,
    auto="1",
)
DURATION = Param(
    "duration",
    "float",
    None,
    "Length in seconds (instead of cycles).",
    "--duration",
    lo=0.0,
    hi=1e10,
    lo_open=True,
)
FREQUENCY_SCALE = Param(
    "frequency_scale",
    "float",
    1.0,
    "Replay K times faster.",
    "--frequency-scale",
    lo=1e-3,
    hi=1e3,
)
REPLAY_PERIOD = Param(
    "period",
    "float",
    None,
    "Replay with this period in seconds.",
    "--period",
    lo=1e-3,
    hi=1e6,
)
AMPLITUDE = Param(
    "amplitude", "float", 1.0, "Scale the amplitude A_r by A.", "--amplitude", lo=1e-3, hi=1e3
)


def all_params() -> tuple[Param, ...]:
    """Every fit option and hyperparameter of any method, once each: what a config file may set.

    A name declared by several methods takes the union of their choices; where their defaults
    differ, the default is ``None`` ("the method's") and ``auto`` says each one.
    """
    merged: dict[str, Param] = {p.name: p for p in FIT_OPTIONS}
    for spec in METHODS.values():
        for p in spec.params:
            seen = merged.get(p.name)
            if seen is None:
                merged[p.name] = p
                continue
            choices = tuple(dict.fromkeys((*seen.choices, *p.choices)))
            help_ = seen.help if seen.help == p.help else _merged_help(p.name)
            if seen.default != p.default:
                auto = "; ".join(
                    f"{m.name}: {m.param(p.name).default_text()}"
                    for m in METHODS.values()
                    if any(q.name == p.name for q in m.params)
                )
                merged[p.name] = replace(seen, choices=choices, default=None, auto=auto, help=help_)
            else:
                merged[p.name] = replace(seen, choices=choices, help=help_)
    return tuple(merged.values())


def _merged_help(name: str) -> str:
    """``"Integrator: rmp: exact (...); qp: rkmk4 (...)"`` from each method's own help."""
    parts = [
        (m.name, m.param(name).help.partition(": "))
        for m in METHODS.values()
        if name in {q.name for q in m.params}
    ]
    prefix = parts[0][1][0]
    if all(sep and head == prefix for _, (head, sep, _) in parts):
        return (
            f"{prefix}: " + "; ".join(f"{m}: {rest.rstrip('.')}" for m, (_, _, rest) in parts) + "."
        )
    return " ".join(f"{m}: {head}{sep}{rest}" for m, (head, sep, rest) in parts)
