"""Error family of pdmp: every failure the tool reports on purpose is a ``PdmpError``.

A message that tells the user which option would fix it does not spell the option: it holds a
reference, :func:`option` (``pass {opt:period=0.39} to override``), that each front end renders its
own way -- the command line as ``--period 0.39``, the Python API as ``period=0.39`` (the default,
what ``str(error)`` shows). Notes that travel with a result (a fit's ``notes``) are
:class:`Message` strings that keep their references the same way.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Callable
from typing import Any

__all__ = [
    "ConvergenceWarning",
    "InputError",
    "Message",
    "ModelFormatError",
    "NotFittedError",
    "OutputError",
    "PdmpError",
    "Spelling",
    "expect_one_of",
    "option",
    "python_spelling",
    "render",
]

_REFERENCE = re.compile(r"\{opt:([a-z_]+)(?:=([^{}]*))?\}")

Spelling = Callable[[str, Any], str]
"""How a front end names an option: ``spell(name, value)``, ``value`` the Python object the
message suggests, ``True`` for a switch, or ``...`` when the message names no value."""


def option(name: str, value: Any = ...) -> str:
    """A reference to the option ``name`` (its Python keyword: ``period``, ``start``,
    ``n_basis``), optionally with the value to give it, to put inside a message."""
    return f"{{opt:{name}}}" if value is ... else f"{{opt:{name}={value!r}}}"


def python_spelling(name: str, value: Any) -> str:
    """``period=0.39``, ``force=True``, ``start=...``: keyword arguments of the Python API."""
    return f"{name}=..." if value is ... else f"{name}={value!r}"


def render(text: str, spell: Spelling = python_spelling) -> str:
    """``text`` with every :func:`option` reference spelled by ``spell``."""
    template = getattr(text, "template", text)

    def one(match: re.Match[str]) -> str:
        value = ... if match[2] is None else ast.literal_eval(match[2])
        return spell(match[1], value)

    return _REFERENCE.sub(one, template)


class Message(str):
    """A note for the user: reads as its Python spelling, keeps its option references in
    ``template`` for another front end to :func:`render`."""

    template: str

    def __new__(cls, template: str) -> Message:
        template = getattr(template, "template", template)
        self = super().__new__(cls, render(template))
        self.template = template
        return self


class PdmpError(Exception):
    """Base class of every error pdmp raises on purpose (printed as one line, exit code 3).

    ``str(error)`` is the message with its option references in Python spelling;
    :meth:`render` spells them another way; :meth:`prefixed` adds context (the file name)
    without losing them.
    """

    exit_code = 3

    def __init__(self, message: str = "", *args: Any) -> None:
        self.template = getattr(message, "template", message)
        super().__init__(render(self.template), *args)

    def render(self, spell: Spelling = python_spelling) -> str:
        """The message, options spelled by ``spell``."""
        return render(self.template, spell)

    def replaced(self, old: str, new: str) -> PdmpError:
        """The same error with every ``old`` in its message made ``new``."""
        out = self.prefixed("")
        out.template = out.template.replace(old, new)
        out.args = (render(out.template), *self.args[1:])
        return out

    def prefixed(self, prefix: str, suffix: str = "") -> PdmpError:
        """The same error (class and attributes) with ``prefix`` before its message (and
        ``suffix`` after it)."""
        new = self.__class__.__new__(self.__class__)
        new.__dict__.update(self.__dict__)
        new.template = prefix + self.template + suffix
        new.args = (render(new.template), *self.args[1:])
        return new


class InputError(PdmpError, ValueError):
    """A demonstration, trajectory or option value is not what pdmp can use."""


class ModelFormatError(PdmpError, ValueError):
    """A model file is not a valid pdmp model (wrong format, version or shapes)."""


class OutputError(PdmpError, OSError):
    """An output could not be written (disk full, file too large, read-only, a closed stdout):
    the operating system's problem, reported in one line with exit code 74 (EX_IOERR)."""

    exit_code = 74


class NotFittedError(PdmpError, RuntimeError):
    """An estimator was used before ``fit`` was called."""


def expect_one_of(value: Any, choices: tuple[str, ...], name: str) -> str:
    """``value`` if it is one of ``choices``, else an :class:`InputError` naming ``name``'s
    keyword (``segment=...: expected one of 'auto', 'all', got 'some'``)."""
    if not isinstance(value, str) or value not in choices:
        listed = ", ".join(repr(c) for c in choices)
        raise InputError(f"{option(name)}: expected one of {listed}, got {value!r:.60}")
    return value


class ConvergenceWarning(UserWarning):
    """An iterative computation stopped before reaching its tolerance."""
