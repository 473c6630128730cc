"""The public API keeps the types it promises (``py.typed``): mypy checks ``pdmp_cli/__init__.py``,
``pdmp_cli/api.py`` and a typed user script (``tests/typing/api_usage.py``) with the
configuration in pyproject.toml."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import REPO

CHECKED = ("pdmp_cli/__init__.py", "pdmp_cli/api.py", "tests/typing/api_usage.py")


def mypy(*paths: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--no-incremental", *paths],
        cwd=REPO,
        capture_output=True,
        text=True,
    )


def test_the_public_api_type_checks() -> None:
    res = mypy(*CHECKED)
    assert res.returncode == 0, res.stdout + res.stderr


def test_the_type_check_catches_a_wrong_type(tmp_path) -> None:
    bad = tmp_path / "bad_usage.py"
    bad.write_text(
        "from typing_extensions import assert_type\nimport pdmp_cli as pdmp\n"
        "assert_type(pdmp.load_model('m.json'), pdmp.RmpDmp)\n"
        "pdmp.fit(demo=3.5)\n"
    )
    res = mypy(str(bad))
    assert res.returncode == 1, res.stdout + res.stderr
    assert res.stdout.count(": error:") == 2, res.stdout
