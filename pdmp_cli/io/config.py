"""Fit configurations: YAML files (``configs/*.yaml``) of fit options and hyperparameters.

Every key is optional (``null`` or absent: the default); command-line flags override what a file
sets. The keys, their bounds and their documentation come from the method schemas
(:func:`pdmp_cli.core.methods.all_params`); ``configs/default.yaml`` is :func:`default_yaml`'s
output (``python -m pdmp_cli.io.config > configs/default.yaml`` rewrites it; a test keeps the two
equal). YAML is read with ``yaml.safe_load`` only.
"""

from __future__ import annotations

import textwrap
from typing import Any

import yaml

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods import METHODS, all_params, methods_of
from pdmp_cli.core.schema import ParameterError, markdown_table
from pdmp_cli.io.tabular import CONFIG_MAX_BYTES, read_bytes

__all__ = ["default_yaml", "load_config", "options_markdown"]


def load_config(path: str) -> dict[str, Any]:
    """The settings of a YAML config, each checked against its schema (``None`` left out).

    Whether a key applies to the chosen method is checked when the method is known (flags may
    change it). Errors name the file and the key.
    """
    data = read_bytes(path, limit=CONFIG_MAX_BYTES, what="YAML config")
    try:
        raw = yaml.safe_load(data) if data.strip() else {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{path}: invalid YAML{where}") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise InputError(f"{path}: expected a mapping of hyperparameters, got {type(raw).__name__}")
    params = {p.name: p for p in all_params()}
    settings: dict[str, Any] = {}
    for key, value in raw.items():
        if key not in params:
            raise InputError(f"{path}: key {key}: not an option (options: {', '.join(params)})")
        if value is None:
            continue
        try:
            settings[key] = params[key].check(value)
        except ParameterError as exc:
            raise InputError(f"{path}: key {key}: {exc.reason}") from None
    return settings


def default_yaml() -> str:
    """``configs/default.yaml``: every option with its built-in default and its documentation."""
    out = [
        "# pdmp fit: every option with its built-in default. Generated from the method schemas",
        "# (pdmp_cli/core/methods.py) by `python -m pdmp_cli.io.config`; a test keeps them equal.",
        "# Copy it, change what you need, and pass it with --config; command-line flags override",
        "# it. Units: seconds and radians. Quaternions are [w, x, y, z]. null: the rule in the",
        "# comment.",
    ]
    for p in all_params():
        owners = methods_of(p.name)
        scope = f" ({', '.join(owners)} only)" if owners and len(owners) < len(METHODS) else ""
        text = f"{p.help}{scope} {p.expected()[0].upper()}{p.expected()[1:]}."
        # A method's own option stays null here, so that the file loads with either method.
        value = "null" if scope else p.yaml_value()
        if value == "null":
            text += f" null: {p.default_text()}."
        out.append("")
        out.extend(textwrap.wrap(text, width=98, initial_indent="# ", subsequent_indent="# "))
        out.append(f"{p.name}: {value}")
    return "\n".join(out) + "\n"


def options_markdown() -> str:
    """The README's table of ``pdmp fit``'s method options (between its ``fit-options``
    markers; a test keeps the two equal)."""

    def scope(name: str) -> str:
        owners = methods_of(name)
        return f" ({', '.join(owners)} only)" if owners and len(owners) < len(METHODS) else ""

    return markdown_table(all_params(), scope)


if __name__ == "__main__":
    import sys

    print(options_markdown() if sys.argv[1:] == ["--markdown"] else default_yaml(), end="")
