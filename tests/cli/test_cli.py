"""The installed ``pdmp`` command, run as users run it (real processes, real files, pipes)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.rotations import quaternion as quat
from tests.conftest import REPO, rotate_by, write_csv

PDMP = [sys.executable, "-m", "pdmp_cli"]


def run(
    *args: str, stdin: bytes | None = None, cwd: Path | None = None
) -> subprocess.CompletedProcess:
    return subprocess.run([*PDMP, *args], input=stdin, capture_output=True, cwd=cwd, timeout=300)


def read_out(data: bytes) -> np.ndarray:
    lines = data.decode().splitlines()
    assert lines[0] == "t,qw,qx,qy,qz,wx,wy,wz"
    return np.loadtxt(lines[1:], delimiter=",", ndmin=2)


@pytest.fixture
def model(tmp_path: Path, wiping_csv: Path) -> Path:
    out = tmp_path / "model.json"
    res = run("fit", str(wiping_csv), "-o", str(out))
    assert res.returncode == 0, res.stderr.decode()
    return out


def test_version_and_module_entry_point() -> None:
    res = run("--version")
    assert res.returncode == 0 and res.stdout.decode().startswith("pdmp 0.")
    res = subprocess.run(["pdmp", "--version"], capture_output=True)
    assert res.returncode == 0 and res.stdout == run("--version").stdout


def test_fit_writes_a_model_and_reports_on_stderr(tmp_path: Path, wiping_csv: Path) -> None:
    res = run("fit", str(wiping_csv), "--method", "qp")
    assert res.returncode == 0
    model = json.loads(res.stdout)  # stdout is the model and nothing else
    assert model["method"] == "qp"
    assert model["provenance"]["input"] == str(wiping_csv)
    assert model["provenance"]["samples"] == 400
    assert model["state"]["period"] == pytest.approx(2.0)
    assert "fitted qp model" in res.stderr.decode()
    assert model["diagnostics"]["train_max_error_rad"] < 1e-4


def test_fit_is_deterministic(tmp_path: Path, wiping_csv: Path) -> None:
    assert run("fit", str(wiping_csv)).stdout == run("fit", str(wiping_csv)).stdout


def test_pipeline_from_stdin_to_check(wiping_csv: Path) -> None:
    cmd = " | ".join(
        [
            f"cat {wiping_csv}",
            f"{sys.executable} -m pdmp_cli fit -",
            f"{sys.executable} -m pdmp_cli generate -",
            f"{sys.executable} -m pdmp_cli check -",
        ]
    )
    res = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, timeout=300)
    assert res.returncode == 0, res.stderr.decode()
    assert res.stdout.decode().strip().endswith("PASS")


def test_generate_defaults_one_cycle_at_the_demo_rate(model: Path, wiping_motion) -> None:
    res = run("generate", str(model))
    assert res.returncode == 0
    out = read_out(res.stdout)
    assert out.shape == (400, 8)
    np.testing.assert_allclose(out[:, 0], np.arange(400) / 200.0, atol=1e-12)
    state0 = json.loads(model.read_text())["state"]["q0"]
    np.testing.assert_allclose(out[0, 1:5], state0, atol=1e-15)
    err = quat.geodesic_distance(out[:, 1:5], wiping_motion.q_wxyz(out[:, 0]))
    assert err.max() < 1e-4
    assert "generated 400 steps" in res.stderr.decode()


def test_generate_from_a_start_converges(model: Path, wiping_motion, tmp_path: Path) -> None:
    start = rotate_by(wiping_motion.q_wxyz(np.zeros(1))[0], 0.3)
    out_path = tmp_path / "out.csv"
    res = run(
        "generate",
        str(model),
        "--cycles",
        "5",
        "--rate",
        "500",
        "--start",
        ",".join(repr(float(v)) for v in start),
        "-o",
        str(out_path),
    )
    assert res.returncode == 0, res.stderr.decode()
    out = read_out(out_path.read_bytes())
    assert len(out) == 5000
    np.testing.assert_allclose(out[0, 1:5], start, atol=1e-15)
    err = quat.geodesic_distance(out[:, 1:5], wiping_motion.q_wxyz(out[:, 0]))
    assert err[0] == pytest.approx(0.3, abs=1e-6) and err[-1000:].max() < 1e-4


def test_generate_duration(model: Path) -> None:
    out = read_out(run("generate", str(model), "--duration", "1.5").stdout)
    assert len(out) == 300


_PEAK_RSS = """
import os, subprocess, sys
proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
text = proc.stdout.read()  # the command's stdout and stderr, passed on as stderr
_, status, usage = os.wait4(proc.pid, 0)
sys.stderr.buffer.write(text)
print(usage.ru_maxrss // 1024, os.waitstatus_to_exitcode(status))  # peak MB, exit code
"""


def test_long_generation_streams_in_bounded_memory(model: Path, tmp_path: Path) -> None:
    """Peak memory does not grow with the length: 8x the steps, about the same peak (the
    rollout and its CSV are made and written piece by piece)."""

    def peak_mb(steps: int) -> int:
        # From a small launcher: a child forked from pytest itself would count pytest's pages.
        args = ["generate", str(model), "--duration", str(steps / 1000), "--rate", "1000"]
        res = subprocess.run(
            [sys.executable, "-c", _PEAK_RSS, *PDMP, *args, "-o", str(tmp_path / "long.csv")],
            capture_output=True,
            timeout=600,
        )
        peak, code = map(int, res.stdout.split())
        assert code == 0, res.stderr.decode()
        return peak

    short, long = peak_mb(300_000), peak_mb(2_400_000)
    lines = sum(1 for _ in open(tmp_path / "long.csv", "rb"))
    assert lines == 2_400_001
    # Holding 2.4e6 rows would take > 500 MB more (CSV ~280 MB plus the arrays).
    assert long < short + 60, (short, long)


def test_check_streams_a_long_file_and_names_the_bad_line(model: Path, tmp_path: Path) -> None:
    """1.2e6 rows (140 MB): one sign flip at line 1,000,001 is found in its piece, and check's
    peak memory stays far below what reading the whole file would take."""
    out = tmp_path / "long.csv"
    res = run("generate", str(model), "--duration", "1200", "--rate", "1000", "-o", str(out))
    assert res.returncode == 0, res.stderr.decode()
    data = out.read_bytes()
    start = 0
    for _ in range(1_000_000):  # line 1,000,001 (1-based; the header is line 1)
        start = data.index(b"\n", start) + 1
    end = data.index(b"\n", start)
    cells = data[start:end].decode().split(",")
    cells[1:5] = [repr(-float(c)) for c in cells[1:5]]
    out.write_bytes(data[:start] + ",".join(cells).encode() + data[end:])
    del data

    def check_peak(path: Path) -> tuple[int, str]:
        res = subprocess.run(
            [sys.executable, "-c", _PEAK_RSS, *PDMP, "check", str(path)],
            capture_output=True,
            timeout=600,
        )
        peak, code = map(int, res.stdout.split())
        return peak, code, res.stderr.decode()

    small = tmp_path / "small.csv"  # 2.3 MB: read in pieces by pandas, as the long one is
    run("generate", str(model), "--duration", "20", "--rate", "1000", "-o", str(small))
    base, code, _ = check_peak(small)
    assert code == 0
    peak, code, report = check_peak(out)
    assert code == 1, report  # the flip was found
    # Whole, the 140 MB of text alone would be resident; in pieces, far less.
    assert peak < base + 100, (base, peak)
    assert "1200000 samples" in report
    # The flipped row breaks the pairs on both sides (dots of -1 to rounding): either line.
    assert re.search(r"FAIL sign continuity: .* \(worst at line 100000[12]: -1\)", report), report
    assert "ok   unit norm" in report and "ok   monotonic time" in report


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--cycles", "2", "--duration", "3"], "not both"),
        (["--cycles", "0"], "--cycles: expected a number in (0, 1e+09]"),
        (["--rate", "-5"], "--rate: expected a number in (0, 1e+06]"),
        (["--rate", "1e308"], "--rate: expected a number in (0, 1e+06]"),
        (["--cycles", "inf"], "--cycles: expected a number"),
        (["--stamp-start", "nan"], "--stamp-start: expected a number"),
        (["--start", "1,0,0"], "4 finite"),
        (["--start", "2,0,0,0"], "unit quaternion"),
    ],
)
def test_generate_option_errors_are_usage_errors(model: Path, args, match) -> None:
    res = run("generate", str(model), *args)
    assert res.returncode == 2
    assert match in res.stderr.decode() and b"Traceback" not in res.stderr
    assert res.stdout == b""


def test_check_passes_and_fails_with_a_report(tmp_path: Path, model: Path) -> None:
    good = run("generate", str(model)).stdout
    res = run("check", "-", stdin=good)
    assert res.returncode == 0 and "PASS" in res.stdout.decode()
    rows = good.decode().splitlines()
    cells = rows[10].split(",")
    cells[1] = str(float(cells[1]) * 1.001)
    rows[10] = ",".join(cells)
    res = run("check", "-", stdin=("\n".join(rows) + "\n").encode())
    assert res.returncode == 1
    report = res.stdout.decode()
    assert "FAIL unit norm" in report and "line 11" in report
    # A sign flip and a time step backwards are caught too.
    t, q = np.arange(20) * 0.1, np.tile(quat.IDENTITY, (20, 1))
    q[5] *= -1
    t[12] = t[11]
    bad = write_csv(tmp_path / "bad.csv", t, q)
    report = run("check", str(bad)).stdout.decode()
    assert "FAIL sign continuity" in report and "line 7" in report
    assert "FAIL monotonic time" in report and "line 14" in report
    assert run("check", "--tol", "1e-12", "-", stdin=good).returncode == 0


def test_plot_model_against_demo_and_a_trajectory(
    tmp_path: Path, model: Path, wiping_csv: Path
) -> None:
    fig = tmp_path / "fig.png"
    res = run("plot", str(model), "--demo", str(wiping_csv), "-o", str(fig))
    assert res.returncode == 0, res.stderr.decode()
    assert fig.read_bytes().startswith(b"\x89PNG")
    traj = tmp_path / "traj.csv"
    traj.write_bytes(run("generate", str(model), "--cycles", "2").stdout)
    svg = tmp_path / "traj.svg"
    assert run("plot", str(traj), "-o", str(svg)).returncode == 0
    assert b"<svg" in svg.read_bytes()[:1000]
    res = run("plot", str(model), "-o", str(tmp_path / "fig.gif"))
    assert res.returncode == 2 and b".png, .svg or .pdf" in res.stderr


def test_config_and_flags_override(tmp_path: Path) -> None:
    motion = synthetic.shaking(period_s=0.8)
    t = np.arange(4 * 200) * 0.8 / 200
    demo = write_csv(tmp_path / "shake.csv", t, motion.q_wxyz(t))
    cfg = REPO / "configs" / "shaking.yaml"
    model = json.loads(run("fit", str(demo), "--config", str(cfg)).stdout)
    assert model["method"] == "qp" and model["hyperparameters"]["n_basis"] == 80
    assert model["state"]["period"] == pytest.approx(0.8)
    model = json.loads(
        run("fit", str(demo), "--config", str(cfg), "--basis", "60", "--alpha-z", "30").stdout
    )
    assert model["hyperparameters"]["n_basis"] == 60
    assert model["hyperparameters"]["alpha_z"] == 30.0 and model["hyperparameters"]["beta_z"] == 7.5


def test_sample_data_is_what_the_script_makes(tmp_path: Path) -> None:
    import shutil

    script = tmp_path / "sample_data" / "make_samples.py"
    script.parent.mkdir()
    shutil.copy(REPO / "sample_data" / "make_samples.py", script)
    subprocess.run([sys.executable, str(script)], check=True, cwd=REPO)
    for name in (
        "wiping.csv",
        "shaking.csv",
        "wiping.bag",
        "wiping_mcap/metadata.yaml",
        "wiping_mcap/wiping_mcap.mcap",
    ):
        assert (script.parent / name).read_bytes() == (REPO / "sample_data" / name).read_bytes()


def test_progress_is_drawn_on_a_terminal_only(capsys) -> None:
    from pdmp_cli.cli.output import Progress

    quiet = Progress("generating")
    quiet(5, 10)
    assert capsys.readouterr().err == ""  # pytest's stderr is not a terminal
    shown = Progress("generating", force=True)
    for done in (0, 5, 5, 10):
        shown(done, 10)
    shown.close()
    err = capsys.readouterr().err
    assert err.count("%") == 3 and "generating  50%" in err and err.endswith("\r\x1b[K")


def test_shell_completion_completes_commands_options_and_choices() -> None:
    import os

    def complete(words: str, cword: int) -> list[str]:
        env = {**os.environ, "_PDMP_COMPLETE": "complete_bash", "COMP_WORDS": words}
        env["COMP_CWORD"] = str(cword)
        res = subprocess.run(
            [sys.executable, "-m", "pdmp_cli"], env=env, capture_output=True, text=True
        )
        assert res.returncode == 0, res.stderr
        return res.stdout.split()

    assert complete("pdmp ge", 1) == ["generate"]
    assert complete("pdmp fit --meth", 2) == ["--method"]
    assert complete("pdmp fit demo.csv --method ", 4) == ["rmp", "qp", "spd"]
    assert b"--install-completion" in run("--help").stdout


@pytest.mark.parametrize(
    ("demo", "args", "spread", "error", "warning"),
    [
        ("wiping.csv", [], (0, 1e-6), (0, 1e-4), None),
        ("shaking.csv", [], (2e-3, 6e-3), (0, 6e-3), None),
        ("wiping.csv", ["--period", "90"], (0, 0.05), (1.0, 3.2), "the period is likely wrong"),
    ],
)
def test_fit_reports_cycles_spread_and_mean_cycle_error(
    tmp_path: Path, demo: str, args: list[str], spread, error, warning: str | None
) -> None:
    """The user can judge a fit: the cycles' own spread (the floor of any fixed-period
    model) and the model against the mean cycle, with a warning when it is far off."""
    out = tmp_path / "m.json"
    res = run("fit", str(REPO / "sample_data" / demo), *args, "-o", str(out))
    assert res.returncode == 0, res.stderr
    d = json.loads(out.read_text())["diagnostics"]
    assert spread[0] <= d["cycle_spread_rms_rad"] <= spread[1]
    assert error[0] <= d["mean_cycle_error_max_rad"] <= error[1]
    assert d["cycles"] == (8 if demo == "shaking.csv" else 1)
    err = res.stderr.decode()
    assert "cycle spread" in err and "mean-cycle error" in err
    if warning is None:
        assert "warning" not in err
    else:
        assert "pdmp: warning: " in err and warning in err
