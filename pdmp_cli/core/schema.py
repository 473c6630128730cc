"""Hyperparameter schemas: each option declared once, with its type, default, bounds and help.

A :class:`Param` is the single declaration of one hyperparameter. The estimators validate with it
(:func:`resolve`), the YAML config and the model file's ``hyperparameters`` are checked with it,
the options of ``pdmp fit`` (flag, help, choices) and ``configs/default.yaml`` are generated from
it. The bounds keep every run within memory and time, and are the same wherever a value enters,
so that whatever ``fit`` writes, ``generate`` loads.

Standard library only: the CLI reads the schemas to build ``--help`` without loading numpy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from pdmp_cli.core.errors import InputError

__all__ = ["Param", "ParameterError", "markdown_table", "numpydoc", "resolve"]

Kind = Literal["float", "int", "choice", "amplitude", "orientation", "bool"]


class ParameterError(InputError):
    """A hyperparameter value outside its schema.

    ``param`` is the schema name (``alpha_z``) and ``reason`` the sentence without it
    (``expected a number in (0, 1e+04], got 2e+04``); each boundary renders the name its own way
    (the CLI flag, the config key, the model file field).
    """

    def __init__(self, param: str, reason: str) -> None:
        super().__init__(f"{param}: {reason}")
        self.param = param
        self.reason = reason


def _fmt(x: float) -> str:
    return f"{x:.6g}"


@dataclass(frozen=True)
class Param:
    """One hyperparameter.

    Attributes
    ----------
    name : str
        Key in configs, model files and estimator keyword arguments.
    kind : {"float", "int", "choice", "amplitude", "orientation", "bool"}
        ``amplitude``: a positive number or three (one per axis), stored as three;
        ``orientation``: one of ``choices`` or a unit quaternion ``w, x, y, z``; ``bool``: true
        or false, whose ``flag`` turns the default over (``--force``, ``--orientation-only``).
    default : object
        Built-in default; ``None`` means "chosen by the rule ``auto``" (resolved by ``derive``
        where the rule needs only other hyperparameters, else at fit or rollout time).
    help : str
        One sentence, for ``--help``, the config file and the docstrings.
    flag : str
        The ``pdmp fit`` option.
    lo, hi : float or None
        Bounds of a number (of every component of an amplitude); ``lo_open``: ``lo`` excluded.
    choices : tuple of str
    auto : str
        What ``None`` means, in words.
    flag_help : str
        For a ``bool`` whose default is true: what giving its flag does (``help`` says what
        true means).
    derive : callable or None
        ``derive(resolved_so_far) -> value`` for a ``None`` default.
    """

    name: str
    kind: Kind
    default: Any
    help: str
    flag: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    auto: str = ""
    derive: Callable[[dict[str, Any]], Any] | None = field(default=None, compare=False)
    metavar: str | None = None
    flag_help: str = ""

    # -- validation ----------------------------------------------------------------------------
    def bounds_text(self) -> str:
        """``(0, 1e+04]``-style interval of a number."""
        left = "(" if self.lo_open else "["
        lo = "-inf" if self.lo is None else _fmt(self.lo)
        hi = "inf" if self.hi is None else _fmt(self.hi)
        return f"{left}{lo}, {hi}]"

    def expected(self) -> str:
        """What a valid value is, in words."""
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        if self.kind == "int":
            return f"an integer in {self.bounds_text()}"
        if self.kind == "amplitude":
            return f"a number or 3 numbers, each in {self.bounds_text()}"
        if self.kind == "orientation":
            return ", ".join(self.choices) + " or a unit quaternion w,x,y,z"
        if self.kind == "bool":
            return "true or false"
        return f"a number in {self.bounds_text()}"

    def _number(self, value: Any, *, integer: bool) -> float | int:
        # numpy scalars pass; bools (numpy's too), strings and integral floats for an int do not
        boolean = type(value).__name__ in ("bool", "bool_")
        if integer:
            ok = hasattr(value, "__index__") and not boolean
        else:
            ok = hasattr(value, "__float__") and not boolean and not isinstance(value, (str, bytes))
        if not ok:
            raise ParameterError(self.name, f"expected {self.expected()}, got {value!r:.60}")
        try:
            x: float | int = int(value) if integer else float(value)
            finite = math.isfinite(x)
        except OverflowError:  # an integer beyond a float's range
            raise ParameterError(
                self.name, f"expected {self.expected()}, got a number of {len(str(value))} digits"
            ) from None
        below = self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo)
        above = self.hi is not None and x > self.hi
        if not finite or below or above:
            raise ParameterError(self.name, f"expected {self.expected()}, got {value!r:.60}")
        return x

    def check(self, value: Any) -> Any:
        """The value normalised (ints, floats, a list of 3 floats, ...), or
        :class:`ParameterError`. ``None`` is returned as is when the default is a rule."""
        if value is None:
            if self.default is None:
                return None
            raise ParameterError(self.name, f"expected {self.expected()}, got None")
        if self.kind == "float":
            return self._number(value, integer=False)
        if self.kind == "int":
            return self._number(value, integer=True)
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise ParameterError(self.name, f"expected {self.expected()}, got {value!r}")
            return value
        if self.kind == "bool":
            if type(value).__name__ not in ("bool", "bool_"):  # numpy's bool passes, 0 and 1 not
                raise ParameterError(self.name, f"expected {self.expected()}, got {value!r}")
            return bool(value)
        if self.kind == "amplitude":
            if not hasattr(value, "__len__") or isinstance(value, (str, bytes)):
                return [float(self._number(value, integer=False))] * 3
            values = list(value)
            if len(values) != 3:
                raise ParameterError(
                    self.name, f"expected {self.expected()}, got {len(values)} values"
                )
            return [float(self._number(v, integer=False)) for v in values]
        # orientation: a named choice or a unit quaternion
        if isinstance(value, str):
            if value not in self.choices:
                raise ParameterError(self.name, f"expected {self.expected()}, got {value!r}")
            return value
        try:
            q = [float(v) for v in value]
        except (TypeError, ValueError):
            raise ParameterError(self.name, f"expected {self.expected()}, got {value!r}") from None
        n = math.sqrt(sum(v * v for v in q)) if len(q) == 4 else 0.0
        if len(q) != 4 or not math.isfinite(n) or abs(n - 1.0) > 1e-6:
            raise ParameterError(self.name, f"expected {self.expected()}, got {value!r}")
        return [v / n for v in q]

    def parse_text(self, text: str) -> Any:
        """A command-line value (``"0.5"``, ``"1,1,2"``, ``"mean"``, ``"1,0,0,0"``) checked."""
        text = text.strip()
        if self.kind == "bool":
            words = {"true": True, "false": False}
            if text.lower() not in words:
                raise ParameterError(self.name, f"expected {self.expected()}, got {text!r}")
            return words[text.lower()]
        if self.kind == "amplitude" or (self.kind == "orientation" and text not in self.choices):
            parts = [p for p in text.replace(" ", "").split(",") if p]
            try:
                values = [float(p) for p in parts]
            except ValueError:
                raise ParameterError(
                    self.name, f"expected {self.expected()}, got {text!r}"
                ) from None
            if self.kind == "amplitude" and len(values) == 1:
                return self.check(values[0])
            return self.check(values)
        return self.check(text)

    # -- documentation -------------------------------------------------------------------------
    def default_text(self) -> str:
        """The default as a user reads it (``48``, ``alpha_z / 4``, ``auto``)."""
        if self.default is None:
            return self.auto or "auto"
        if isinstance(self.default, bool):
            return str(self.default).lower()
        if isinstance(self.default, float) and self.default.is_integer():
            return str(int(self.default))
        return str(self.default)

    def help_text(self) -> str:
        """``--help`` text: the sentence, the accepted values and the default."""
        return f"{self.help} {self.expected()[0].upper()}{self.expected()[1:]}; default: " + (
            f"{self.default_text()}."
        )

    def yaml_value(self) -> str:
        """The default as YAML."""
        if self.default is None:
            return "null"
        if isinstance(self.default, bool):
            return str(self.default).lower()
        if isinstance(self.default, str):
            return self.default
        return repr(self.default)


def resolve(
    params: Iterable[Param],
    values: Mapping[str, Any],
    *,
    owner: str = "",
    drop_null_unknown: bool = False,
) -> dict[str, Any]:
    """Every hyperparameter checked and, where a rule allows, filled in.

    Parameters
    ----------
    params : the schema (order kept in the result)
    values : given values; missing or ``None`` take the default (or its rule)
    owner : named in the error for a key the schema does not have (e.g. ``method qp``)
    drop_null_unknown : accept (and drop) unknown keys whose value is ``None`` (a version-1
        model file writes the other method's option as null)

    Raises
    ------
    ParameterError
        For the first invalid or unknown value.
    """
    params = tuple(params)
    known = {p.name for p in params}
    for key, value in values.items():
        if key not in known and not (drop_null_unknown and value is None):
            where = f" for {owner}" if owner else ""
            raise ParameterError(key, f"not an option{where} (options: {', '.join(sorted(known))})")
    out: dict[str, Any] = {}
    for p in params:
        value = values.get(p.name)
        value = p.default if value is None else value
        try:
            checked = p.check(value)
            if checked is None and p.derive is not None:
                checked = p.check(p.derive(out))
        except ParameterError as exc:
            if p.kind != "choice" or not owner:
                raise
            head, _, tail = exc.reason.partition(", got ")
            raise ParameterError(p.name, f"{head} for {owner}, got {tail}") from None
        out[p.name] = checked
    return out


def numpydoc(params: Iterable[Param]) -> str:
    """A numpydoc ``Parameters`` section of a schema (for the estimators' docstrings)."""
    lines = ["", "    Parameters", "    ----------"]
    for p in params:
        lines.append(f"    {p.name} : {p.expected()}")
        lines.append(f"        {p.help} Default: {p.default_text()}.")
    return "\n".join(lines) + "\n"


def markdown_table(params: Iterable[Param], scope: Callable[[str], str] | None = None) -> str:
    """The README's option table of a schema: flag, config key, accepted values, default.

    ``scope(name)`` may add a note per option (e.g. the methods it applies to).
    """
    rows = ["| option | key | meaning | values | default |", "|---|---|---|---|---|"]
    for p in params:
        note = scope(p.name) if scope is not None else ""
        values = p.expected().replace("|", "\\|")
        meaning = p.help + (
            f" The flag: {p.flag_help[0].lower()}{p.flag_help[1:]}" if p.flag_help else ""
        )
        rows.append(
            f"| `{p.flag}` | `{p.name}` | {meaning}{note} | {values} | {p.default_text()} |"
        )
    return "\n".join(rows)
