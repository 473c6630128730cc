"""What each library pdmp replaces by its own code would cost the commands that would load it.

    python bench/libraries.py [--repeat 9] [--typer-0.29 DIR]    (with the test extra installed)

pdmp keeps a small replacement of a library only where the library would add measured start-up
to a common command. For each one, the command is run as is and with the library's import (what
using it would load) made first, in turns, through the same launcher (``runpy``, as
``python -m pdmp_cli``); the table gives the medians, the difference and the ratio:

- ``core/stats.py`` (median, quantile) against ``np.median``, whose first call imports
  ``numpy.ma``: ``pdmp fit`` and ``pdmp phase``;
- ``core/dmp/expm.py`` against ``scipy.linalg.expm``: ``pdmp fit`` and ``pdmp generate``;
- ``core/rhythm/brent.py`` against ``scipy.optimize.minimize_scalar``: ``pdmp fit`` and
  ``pdmp phase``;
- the model file's validators (``io/model_json.py``) against pydantic models of the same
  schema (``tests/io/test_model_schema.py``, imported and built; pytest and hypothesis, which it
  also imports, loaded on both sides): ``pdmp generate``;
- typer 0.28 (the pin) against typer 0.29 (``--typer-0.29 DIR``: a folder holding it, e.g.
  ``pip install --target DIR 'typer==0.29.*'``; put first on ``PYTHONPATH``): ``pdmp --help``
  and ``pdmp generate``.

The baseline of every row is the same command in the same run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
LAUNCH = "import runpy, sys; {pre}sys.argv = ['pdmp', *sys.argv[1:]]; " + (
    "runpy.run_module('pdmp_cli', run_name='__main__', alter_sys=True)"
)

LIBRARIES = {
    "numpy.ma (np.median)": "import numpy as np; np.median(np.ones(3)); ",
    "scipy.linalg (expm)": "import scipy.linalg; ",
    "scipy.optimize (minimize_scalar)": "import scipy.optimize; ",
    "pydantic (the model schema)": "import tests.io.test_model_schema; ",
}


def _run(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    elapsed = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{cmd}: {done.stderr.decode()[-400:]}")
    return elapsed


def compare(
    args: list[str], pre: str, repeat: int, env: dict[str, str], env_b=None, base: str = ""
):
    """Medians of the command after ``base`` and after ``base`` and ``pre`` (or in ``env_b``),
    in turns."""
    a_cmd = [PY, "-c", LAUNCH.format(pre=base), *args]
    b_cmd = [PY, "-c", LAUNCH.format(pre=base + pre), *args]
    b_env = env if env_b is None else env_b
    _run(a_cmd, env), _run(b_cmd, b_env)  # warm-up, not counted
    a, b = [], []
    for _ in range(repeat):
        a.append(_run(a_cmd, env))
        b.append(_run(b_cmd, b_env))
    return statistics.median(a), statistics.median(b)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--typer-0.29", dest="typer29", help="folder holding typer 0.29")
    opts = ap.parse_args()
    env = dict(ENV, PYTHONPATH=str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "m.json"
        wiping = str(ROOT / "sample_data" / "wiping.csv")
        shaking = str(ROOT / "sample_data" / "shaking.csv")
        subprocess.run(
            [PY, "-m", "pdmp_cli", "fit", wiping, "-o", str(model)],
            check=True,
            capture_output=True,
            env=env,
        )
        fit = ["fit", wiping, "-o", str(Path(tmp) / "f.json")]
        phase = ["phase", shaking]
        generate = ["generate", str(model), "--cycles", "1", "-o", str(Path(tmp) / "g.csv")]
        cases = [
            ("numpy.ma (np.median)", "stats.py", [fit, phase]),
            ("scipy.linalg (expm)", "expm.py", [fit, generate]),
            ("scipy.optimize (minimize_scalar)", "brent.py", [fit, phase]),
            ("pydantic (the model schema)", "model validators", [generate]),
        ]
        rows = []
        for library, ours, commands in cases:
            # The schema's module is a test file: what it imports besides pydantic (pytest,
            # hypothesis) is loaded on both sides.
            base = "import pytest, hypothesis; " if library.startswith("pydantic") else ""
            for args in commands:
                a, b = compare(args, LIBRARIES[library], opts.repeat, env, base=base)
                rows.append((ours, library, f"pdmp {args[0]}", a, b))
        if opts.typer29:
            env29 = dict(env, PYTHONPATH=f"{opts.typer29}{os.pathsep}{ROOT}")
            for args in (["--help"], generate):
                a, b = compare(args, "", opts.repeat, env, env29)
                rows.append(("typer 0.28 (pin)", "typer 0.29", f"pdmp {args[0]}", a, b))
    print("| replacement | library | command | as is | with the library | added | ratio |")
    print("|---|---|---|---|---|---|---|")
    for ours, library, command, a, b in rows:
        print(
            f"| {ours} | {library} | `{command}` | {a * 1e3:.0f} ms | {b * 1e3:.0f} ms | "
            f"{(b - a) * 1e3:+.0f} ms | {b / a:.2f}x |"
        )


if __name__ == "__main__":
    main()
