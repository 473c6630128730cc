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
    # Top-level packages and the submodules named in the lists above (numpy.ma).
    named = ("numpy.ma", "pdmp_cli.io.spd_table")
    return {m.split(".")[0] for m in out.split()} | {m for m in out.split() if m in named}


def test_core_imports_no_io_or_cli_libraries() -> None:
    mods = loaded_after(
        "import pdmp_cli.core.methods.rmp, pdmp_cli.core.methods.qp, "
        "pdmp_cli.core.rotations.checks, pdmp_cli.core.trajectory"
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


HEAVY_FOR_SMALL_WORK = (
    "scipy",
    "pandas",
    "matplotlib",
    "yaml",
    "rosbags",
    "mcap",
    "pydantic",  # typer 0.29 loads it for option parsing; the model file has its own validator
    "numpy.ma",  # loaded by np.median / np.quantile; pdmp's core.stats computes them instead
    "pdmp_cli.io.spd_table",  # the SPD reader (~20 ms): only for a header naming k11, ...
)


@pytest.mark.parametrize(
    "argv",
    [
        ["fit", "{wiping}", "-o", "{tmp}/m.json"],
        ["generate", "{model}", "-o", "{tmp}/g.csv"],
        ["check", "{model_csv}"],
        ["phase", "{shaking}"],
    ],
)
def test_small_work_does_not_import_what_it_does_not_need(argv: list[str], tmp_path) -> None:
    """A fit of the 400-sample sample demo, a one-cycle rollout, a check and a period
    estimate load neither pandas (a small CSV is parsed in Python) nor scipy (pdmp's own expm
    and Brent minimisation), nor the readers and writers of recordings, nor yaml, nor pydantic,
    nor numpy's masked arrays."""
    from tests.conftest import REPO

    model = REPO / "tests" / "data" / "wiping_rmp_v1.json"
    values = {
        "wiping": str(REPO / "sample_data" / "wiping.csv"),
        "shaking": str(REPO / "sample_data" / "shaking.csv"),
        "model": str(model),
        "model_csv": str(REPO / "tests" / "data" / "wiping_rmp_v1.rollout.csv"),
        "tmp": str(tmp_path),
    }
    args = ", ".join(repr(a.format(**values)) for a in argv)
    code = (
        "import sys\nfrom pdmp_cli.cli.app import app\n"
        f"sys.argv = ['pdmp', {args}]\n"
        "try:\n    app()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code"
    )
    mods = loaded_after(code)
    assert "numpy" in mods  # the check can fail: the work does load numpy
    assert not mods & set(HEAVY_FOR_SMALL_WORK), mods & set(HEAVY_FOR_SMALL_WORK)


NO_SCIPY = (
    "import sys\n"
    "class _NoScipy:\n"
    "    def find_spec(self, name, path=None, target=None):\n"
    "        if name == 'scipy' or name.startswith('scipy.'):\n"
    "            raise ImportError('scipy is not a runtime dependency of pdmp')\n"
    "sys.meta_path.insert(0, _NoScipy())\n"
    "from pdmp_cli.cli.app import app\n"
    "sys.argv = ['pdmp', *sys.argv[1:]]\n"
    "try:\n    app()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
)


def test_every_command_runs_without_scipy(tmp_path) -> None:
    """scipy is the tests' oracle, not a runtime dependency: the pipeline of the README, the
    SPD method, follow and plot run with it unimportable (the blocker is checked to block)."""
    import subprocess
    import sys

    from tests.conftest import REPO

    def pdmp(*args: str, stdin: bytes | None = None) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-c", NO_SCIPY, *args],
            capture_output=True,
            input=stdin,
            cwd=tmp_path,
        )

    probe = subprocess.run(
        [
            sys.executable,
            "-c",
            NO_SCIPY.replace("from pdmp_cli", "import scipy.linalg\nfrom pdmp_cli"),
        ],
        capture_output=True,
    )
    assert b"scipy is not a runtime dependency" in probe.stderr
    sample = REPO / "sample_data"
    steps = [
        ("ingest", str(sample / "wiping.bag"), "--topic", "/ee_pose", "-o", "demo.csv"),
        ("fit", "demo.csv", "--method", "qp", "--period", "2", "-o", "qp.json"),
        ("fit", str(sample / "shaking.csv"), "--phase", "oscillator", "-o", "osc.json"),
        ("generate", "qp.json", "--cycles", "3", "-o", "g.csv"),
        ("check", "g.csv"),
        ("phase", str(sample / "shaking.csv"), "--oscillator"),
        ("plot", "qp.json", "--demo", "demo.csv", "-o", "fig.png"),
        ("fit", str(sample / "stiffness.csv"), "--method", "spd", "-o", "spd.json"),
        ("generate", "spd.json", "--cycles", "2", "-o", "k.csv"),
        ("generate", "qp.json", "-o", "out.mcap"),
    ]
    for args in steps:
        res = pdmp(*args)
        assert res.returncode == 0, (args, res.stderr.decode()[-600:])
    follow = pdmp("follow", "qp.json", stdin=(tmp_path / "demo.csv").read_bytes())
    assert follow.returncode == 0, follow.stderr.decode()[-600:]
    assert follow.stdout.count(b"\n") > 100
    assert (tmp_path / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
