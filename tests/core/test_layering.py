"""Imports run one way: cli -> io -> core; the core and `pdmp --help` stay light."""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY_FOR_CORE = ("pandas", "matplotlib", "yaml", "typer", "pydantic")
HEAVY_FOR_HELP = ("numpy", "scipy", "pandas", "matplotlib")


def loaded_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport sys; print(' '.join(sys.modules))"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return {m.split(".")[0] for m in out.split()}


def test_core_imports_no_io_or_cli_libraries() -> None:
    mods = loaded_after(
        "import pdmp_cli.core.rmp, pdmp_cli.core.qp, pdmp_cli.core.checks, pdmp_cli.core.trajectory"
    )
    assert not mods & set(HEAVY_FOR_CORE)
    assert "numpy" in mods  # the check can fail: the core does load numpy


@pytest.mark.parametrize("command", ["", "fit", "generate", "check", "plot"])
def test_help_does_not_import_numerical_libraries(command: str) -> None:
    args = ", ".join(repr(a) for a in ([command] if command else []) + ["--help"])
    code = (
        "import sys\nfrom pdmp_cli.cli.app import app\n"
        f"sys.argv = ['pdmp', {args}]\n"
        "try:\n    app()\nexcept SystemExit:\n    pass"
    )
    mods = loaded_after(code)
    assert "typer" in mods
    assert not mods & set(HEAVY_FOR_HELP)
