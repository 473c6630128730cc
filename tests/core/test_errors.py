"""Errors and notes name options by reference: Python spelling in the core, flags in the CLI."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.core.errors import InputError, Message, OutputError, option, render
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.schema import ParameterError
from pdmp_cli.core.trajectory import trajectory_from_samples
from tests.conftest import REPO, write_csv

CORE = REPO / "pdmp_cli" / "core"
# The numerical core and the readers the Python API shares; io/config.py and io/formats.py write
# the command line's own documents (configs/default.yaml, the README's tables), flags and all.
SHARED = sorted(
    p
    for p in (*CORE.rglob("*.py"), *(REPO / "pdmp_cli" / "io").rglob("*.py"))
    if p.name not in ("config.py", "formats.py")
)


def flags(name: str, value: object) -> str:
    return f"--{name}" if value is ... or value is True else f"--{name} {value}"


def test_a_reference_reads_as_a_keyword_and_renders_as_a_flag() -> None:
    exc = InputError(
        f"pass {option('period', 0.39)} or {option('phase', 'oscillator')}, "
        f"{option('force', True)}, crop with {option('start')}/{option('end')}"
    )
    assert str(exc) == (
        "pass period=0.39 or phase='oscillator', force=True, crop with start=.../end=..."
    )
    assert (
        exc.render(flags)
        == "pass --period 0.39 or --phase oscillator, --force, crop with --start/--end"
    )


def test_other_braces_in_a_message_are_left_alone() -> None:
    exc = InputError("a/{weird}/name{opt}.csv: no time column")
    assert str(exc) == exc.render(flags) == "a/{weird}/name{opt}.csv: no time column"


def test_prefixed_keeps_the_class_the_attributes_and_the_references() -> None:
    exc = ParameterError("alpha_z", f"too large; see {option('n_basis')}")
    wrapped = exc.prefixed("demo.csv: ", " (row 3)")
    assert type(wrapped) is ParameterError and wrapped.param == "alpha_z"
    assert str(wrapped) == "demo.csv: alpha_z: too large; see n_basis=... (row 3)"
    assert wrapped.render(flags) == "demo.csv: alpha_z: too large; see --n_basis (row 3)"
    out = OutputError("x.csv: cannot write: No space left on device").prefixed("generate: ")
    assert isinstance(out, OSError) and out.exit_code == 74
    assert str(out) == "generate: x.csv: cannot write: No space left on device"


def test_a_message_is_a_string_that_keeps_its_template() -> None:
    note = Message(f"pass {option('period')} to override")
    assert note == "pass period=... to override" and isinstance(note, str)
    assert render(note, flags) == "pass --period to override"
    assert Message(note).template == note.template


def _messages(path: Path) -> list[tuple[int, str]]:
    """String constants of a module that are not docstrings."""
    tree = ast.parse(path.read_text())
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef)
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    return [
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant)
        and isinstance(node.value, str)
        and id(node) not in docstrings
    ]


@pytest.mark.parametrize("path", SHARED, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_core_message_spells_a_command_line_flag(path: Path) -> None:
    flag = re.compile(r"(?<![\w-])--[a-z]")
    found = [f"{path.name}:{line}: {text!r}" for line, text in _messages(path) if flag.search(text)]
    if path.name == "options.py" or path.parts[-2:] == ("methods", "__init__.py"):
        # the schemas declare the flags; that is their job
        found = [f for f in found if not re.search(r": '--[a-z-]+'$", f)]
    assert not found


def _crank() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(800) / 200.0
    return t, quat.exp(np.column_stack([0 * t, 0 * t, np.pi * t]))


def test_the_api_says_keywords_and_the_cli_says_flags(tmp_path: Path) -> None:
    t, q = _crank()
    with pytest.raises(InputError) as err:
        RmpDmp().fit(trajectory_from_samples(t, q), period=1.0)
    assert str(err.value).endswith("crop it, or force=True to fit anyway")
    demo = write_csv(tmp_path / "crank.csv", t, q)
    cli = subprocess.run(
        [
            sys.executable,
            "-m",
            "pdmp_cli",
            "fit",
            str(demo),
            "--period",
            "1",
            "-o",
            str(tmp_path / "m.json"),
        ],
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 3
    assert cli.stderr.startswith(f"pdmp: error: {demo}: the demonstration is a crank")
    assert cli.stderr.rstrip().endswith("crop it, or --force to fit anyway")
    assert "=True" not in cli.stderr and not (tmp_path / "m.json").exists()


def test_notes_of_a_fit_are_spelled_as_flags_on_the_command_line(tmp_path: Path) -> None:
    t = np.arange(1200) / 200.0  # 6 cycles of 1 s: the period is estimated, with a note
    q = quat.exp(np.column_stack([0.3 * np.sin(2 * np.pi * t), 0.2 * np.cos(2 * np.pi * t), 0 * t]))
    est = RmpDmp().fit(trajectory_from_samples(t, q))
    assert any(n.endswith("pass period=... to override") for n in est.fit_report_.notes)
    demo = write_csv(tmp_path / "six.csv", t, q)
    cli = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "fit", str(demo), "-o", str(tmp_path / "m.json")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "pass --period to override" in cli.stderr and "period=..." not in cli.stderr


def test_a_spread_warning_after_the_oscillator_does_not_suggest_the_oscillator() -> None:
    """Cycles that still spread at the oscillator's phase differ in shape: the warning says so
    instead of suggesting ``--phase oscillator`` to a fit that used it."""
    from pdmp_cli.cli.output import flag_spelling
    from pdmp_cli.core.dmp.diagnostics import fit_warnings

    (plain,) = fit_warnings(11, 0.35, 0.05, 1.9)
    (tracked,) = fit_warnings(11, 0.35, 0.05, 1.9, tracked=True)
    assert "--phase oscillator" in render(plain, flag_spelling)
    assert "--phase oscillator" not in render(tracked, flag_spelling)
    assert "at the oscillator's phase" in render(tracked, flag_spelling)
