"""The numerics' tests pass on the NumPy reference paths too: ``tests/core`` run again in a
child with ``PDMP_KERNELS=python`` (the paths a machine without a C compiler takes), less the
tests that compare the compiled kernels with those paths (marked ``kernels``)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from tests.conftest import REPO


def test_the_core_tests_pass_without_the_compiled_kernels() -> None:
    env = {**os.environ, "PDMP_KERNELS": "python"}
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not kernels",
         "tests/core"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
    )  # fmt: skip
    tail = res.stdout[-3000:]
    assert res.returncode == 0, tail
    passed = re.search(r"(\d+) passed", tail)
    assert passed and int(passed.group(1)) > 300, tail  # the run did run the numerics
    assert "kernels was not built" not in res.stdout
