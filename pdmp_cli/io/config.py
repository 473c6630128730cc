"""Fit configurations: YAML files (``configs/*.yaml``) of fit options and hyperparameters.

Every key is optional (``null`` or absent: the default); command-line flags override what a file
sets. The keys, their bounds and their documentation come from the method schemas
(:func:`pdmp_cli.core.options.all_params`); ``configs/default.yaml`` is :func:`default_yaml`'s
output (``python -m pdmp_cli.io.config > configs/default.yaml`` rewrites it; a test keeps the two
equal). YAML is read with a ``yaml.SafeLoader`` (no Python objects) that refuses a key given
twice and reads no base-60 numbers.
"""

from __future__ import annotations

import re
import textwrap
from typing import Any

import yaml

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods import METHODS, methods_of
from pdmp_cli.core.options import all_params
from pdmp_cli.core.schema import ParameterError, markdown_table
from pdmp_cli.io.tabular import CONFIG_MAX_BYTES, read_bytes

__all__ = ["default_yaml", "load_config", "options_markdown"]


class _DuplicateKey(Exception):
    """A mapping with one key twice (PyYAML would keep the last silently)."""


class _StrictLoader(yaml.SafeLoader):
    """``yaml.safe_load``'s loader with a key given twice refused and without YAML 1.1's base-60
    numbers (``period: 1:30`` is the string "1:30", which the option then refuses, not 90)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: set = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise _DuplicateKey(key, key_node.start_mark.line + 1)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


_StrictLoader.yaml_implicit_resolvers = {
    first: [
        (tag, regexp)
        for tag, regexp in resolvers
        if not (
            tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float") and ":" in regexp.pattern
        )
    ]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_YAML12_NUMBERS = (
    (
        "tag:yaml.org,2002:int",
        r"^(?:[-+]?0b[0-1_]+|[-+]?0[0-7_]+|[-+]?(?:0|[1-9][0-9_]*)|[-+]?0x[0-9a-fA-F_]+)$",
    ),
    (
        "tag:yaml.org,2002:float",
        r"^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+][0-9]+)?|\.[0-9_]+(?:[eE][-+][0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
    ),
)
"""PyYAML's int and float patterns without their base-60 alternatives."""

for _tag, _pattern in _YAML12_NUMBERS:
    _StrictLoader.add_implicit_resolver(_tag, re.compile(_pattern), list("-+0123456789."))


def load_config(path: str) -> dict[str, Any]:
    """The settings of a YAML config, each checked against its schema (``None`` left out).

    Whether a key applies to the chosen method is checked when the method is known (flags may
    change it). Errors name the file and the key.
    """
    data = read_bytes(path, limit=CONFIG_MAX_BYTES, what="YAML config")
    try:
        raw = yaml.load(data, Loader=_StrictLoader) if data.strip() else {}
    except _DuplicateKey as exc:
        key, line = exc.args
        raise InputError(f"{path}: key {key!r} given twice (line {line}); give each once") from None
    except RecursionError:
        raise InputError(f"{path}: YAML nested too deeply for a config of options") from None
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
        "# (pdmp_cli/core/methods/__init__.py) by `python -m pdmp_cli.io.config`; a test keeps",
        "# them equal.",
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
