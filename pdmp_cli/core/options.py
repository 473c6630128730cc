"""The declared options besides a method's hyperparameters: a fit's, the adaptive oscillator's
and a rollout request's, each a :class:`~pdmp_cli.core.schema.Param` with its bounds (every
command and the API check a value against the same declaration), and :func:`all_params`, what a
config file may set.

Standard library only.
"""

from __future__ import annotations

from dataclasses import replace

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
)
"""What a fit takes besides the method's hyperparameters (also settable in a config file)."""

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
