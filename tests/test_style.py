"""The code base stays ruff clean (the configuration is in pyproject.toml)."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from tests.conftest import REPO


def test_ruff_check_passes() -> None:
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (pip install '.[test]' installs it)")
    res = subprocess.run([ruff, "check", "--no-cache", str(REPO)], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_the_code_cites_the_projects_own_equations_document() -> None:
    assert (REPO / "docs" / "equations.md").is_file()
    for path in [
        *(REPO / "pdmp_cli").rglob("*.py"),
        REPO / "README.md",
        *(REPO / "docs").glob("*.md"),
    ]:
        assert "MATH.md" not in path.read_text(), path


def test_contributing_names_files_that_exist() -> None:
    import re

    text = (REPO / "CONTRIBUTING.md").read_text()
    for name in set(re.findall(r"`(pdmp_cli/[\w/.<>]+|tests/[\w/.]+)`", text)):
        if "<" not in name:
            assert (REPO / name).exists(), name


def test_every_command_function_is_under_80_lines() -> None:
    """The commands hold parsing and printing; the work is in named steps and the API."""
    import ast

    for path in (REPO / "pdmp_cli" / "cli").glob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef) and node.name.endswith("_command"):
                length = node.end_lineno - node.lineno + 1
                assert length <= 80, f"{path.name}: {node.name} is {length} lines"


def test_no_module_is_over_600_lines() -> None:
    """Small modules with names that say what they hold: a module that grows past 600 lines
    holds two jobs."""
    for path in (REPO / "pdmp_cli").rglob("*.py"):
        lines = len(path.read_text().splitlines())
        assert lines <= 600, f"{path.relative_to(REPO)} has {lines} lines"
