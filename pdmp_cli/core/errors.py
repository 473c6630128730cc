"""Error family of pdmp: every failure the tool reports on purpose is a ``PdmpError``."""

from __future__ import annotations


class PdmpError(Exception):
    """Base class of every error pdmp raises on purpose (printed as one line, exit code 3)."""

    exit_code = 3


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


class ConvergenceWarning(UserWarning):
    """An iterative computation stopped before reaching its tolerance."""
