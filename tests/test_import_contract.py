"""The layers' import contract, read from the source (every import statement, inside functions
and ``TYPE_CHECKING`` blocks too): the core imports only the core (and the compiled kernels);
the I/O layer imports only itself and the core: neither the commands nor the API."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tests.conftest import REPO

PACKAGE = REPO / "pdmp_cli"

ALLOWED = {
    "core": {"core", "_kernels", "__version__"},
    "io": {"core", "io", "_kernels", "__version__"},
}
"""What of pdmp a layer may import (second component of the module's dotted name); anything
else of ``pdmp_cli`` (the commands, the API, the package's re-exports, ``synthetic``) is above
it."""


def is_upward(layer: str, module: str) -> bool:
    parts = module.split(".")
    return parts[0] == "pdmp_cli" and (len(parts) < 2 or parts[1] not in ALLOWED[layer])


def imported_modules(path: Path, root: Path = REPO) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in ``path`` (under ``root``); ``from pdmp_cli import
    x`` counts as ``pdmp_cli.x`` and relative imports are resolved against the file's
    package."""
    package = ".".join(path.relative_to(root).with_suffix("").parts[:-1])
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            found += [(node.lineno, f"{base}.{alias.name}") for alias in node.names]
    return found


def breaches(layer: str) -> list[str]:
    out = []
    for path in sorted((PACKAGE / layer).rglob("*.py")):
        for line, module in imported_modules(path):
            if is_upward(layer, module):
                out.append(f"{path.relative_to(REPO)}:{line} imports {module}")
    return out


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_a_layer_imports_nothing_above_it(layer: str) -> None:
    assert breaches(layer) == []


def test_the_contract_sees_an_upward_import(tmp_path: Path) -> None:
    """The checker itself: function-level, relative and package-level upward imports."""
    probe = tmp_path / "pdmp_cli" / "core" / "probe.py"
    probe.parent.mkdir(parents=True)
    probe.write_text(
        "def f():\n    from ..io import tabular\n    import pdmp_cli.cli.app\n"
        "    from pdmp_cli import api\n"
    )
    found = [m for _, m in imported_modules(probe, tmp_path)]
    assert found == ["pdmp_cli.io.tabular", "pdmp_cli.cli.app", "pdmp_cli.api"]
    assert all(is_upward("core", m) for m in found)
    assert not is_upward("core", "pdmp_cli.core.rotations.quaternion") and is_upward(
        "io", "pdmp_cli.fit"
    )
