"""pdmp's performance table: every figure next to a baseline measured in the same run.

    python bench/run.py [--repeat 5] [--quick]

Whole-process figures (what a user sees), as medians of repeated runs on this machine:
- ``pdmp --help`` wall time vs ``python -c "import typer"``;
- ``pdmp generate`` per-step cost, RMP-DMP and QP-DMP: (time for 1e6 steps - time for 1e3 steps) /
  (1e6 - 1e3), CSV writing included, against pydmps' rhythmic DMP per step (3 DMPs, the
  tangent-space task RMP-DMP solves, in-process and writing nothing);
- the same rollouts in-process (pdmp's library call, no CSV), against the same pydmps figure;
- fit of one 2000-sample cycle in-process vs pydmps' ``imitate_path`` on the same cycle;
- ``pdmp fit`` per-sample cost on 160k samples minus a 2k-sample demo, CSV parsing included;
- peak RSS of ``pdmp fit`` on 1e6 samples vs the RSS of a bare ``python -c "import numpy ..."``.
pydmps rows need ``pip install '.[bench]'`` (they are left out, saying so, without it).
``bench/ingest.py`` covers ingest against raw rosbags iteration.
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

import numpy as np

from pdmp_cli import synthetic

PY = sys.executable
PDMP = [PY, "-m", "pdmp_cli"]


# Children run as an installed package does: with compiled bytecode (pip writes .pyc files at
# install; a PYTHONDONTWRITEBYTECODE environment would make every start recompile pdmp's modules).
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall(cmd: list[str], repeat: int, *, warm: bool = True) -> float:
    if warm:
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(
            cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV
        )
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


_RSS_LAUNCHER = """
import os, subprocess, sys
proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
_, status, usage = os.wait4(proc.pid, 0)
print(usage.ru_maxrss if status == 0 else -1)
"""


def peak_rss_mb(cmd: list[str]) -> float:
    """Peak resident set size of ``cmd``, MB (wait4's rusage).

    Started from a small launcher process: a child forked straight from this benchmark would
    count the benchmark's own pages (copied at fork, before exec) in its peak.
    """
    out = subprocess.run([PY, "-c", _RSS_LAUNCHER, *cmd], capture_output=True, check=True)
    kb = int(out.stdout)
    if kb < 0:
        raise RuntimeError(f"{cmd} failed")
    return kb / 1024.0  # kB on Linux


def demo_csv(path: Path, cycles: float, per_cycle: int, noise: float = 0.002) -> Path:
    motion = synthetic.wiping(period_s=1.0)
    n = int(cycles * per_cycle)
    t = np.arange(n) / per_cycle
    rng = np.random.default_rng(0)
    from pdmp_cli.core.rotations import quaternion as quat
    from pdmp_cli.io.fastcsv import format_table

    q = quat.multiply(quat.exp(rng.normal(scale=noise, size=(n, 3))), motion.q_wxyz(t))
    path.write_bytes(format_table([t, *q.T], [9, 15, 15, 15, 15], "t,qw,qx,qy,qz"))
    return path


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def in_process_rows(r: int, steps: int) -> tuple[list[tuple[str, ...]], float | None]:
    """Library calls against pydmps on the same cycle: one 2000-sample cycle of the wiping motion
    (pydmps gets its tangent coordinates, the 3-D signal RMP-DMP itself learns)."""
    from pdmp_cli.core.methods.qp import QpDmp
    from pdmp_cli.core.methods.rmp import RmpDmp
    from pdmp_cli.core.rotations import quaternion as quat
    from pdmp_cli.core.trajectory import trajectory_from_samples

    motion = synthetic.wiping(period_s=1.0)
    t = np.arange(2000) / 2000
    traj = trajectory_from_samples(t, motion.q_wxyz(t))
    fit = {cls.method: median_time(lambda c=cls: c().fit(traj), r) for cls in (RmpDmp, QpDmp)}
    models = {cls.method: cls().fit(traj) for cls in (RmpDmp, QpDmp)}
    per_step = {
        m: median_time(lambda e=e: e.rollout(n_samples=steps, dt=1 / 2000), max(1, r // 2)) / steps
        for m, e in models.items()
    }
    try:
        from pydmps.dmp_rhythmic import DMPs_rhythmic
    except ImportError:
        return [("pydmps comparison", "not run", "pip install '.[bench]'", "", "")], None
    zeta = quat.log_mu(traj.q_wxyz, quat.karcher_mean(traj.q_wxyz)).T  # (3, 2000)

    def pydmps_fit() -> DMPs_rhythmic:
        dmp = DMPs_rhythmic(n_dmps=3, n_bfs=50, dt=2 * np.pi / 2000)
        dmp.imitate_path(y_des=zeta)
        return dmp

    pyd_fit = median_time(pydmps_fit, r)
    dmp = pydmps_fit()
    pyd_steps = 20_000

    def pydmps_rollout() -> None:
        dmp.reset_state()
        dmp.rollout(timesteps=pyd_steps)

    pyd_step = median_time(pydmps_rollout, r) / pyd_steps
    rows = []
    for m in ("rmp", "qp"):
        rows.append(
            (
                f"{m.upper()}-DMP rollout in-process, per step",
                f"{per_step[m] * 1e6:.2f} us",
                "pydmps rhythmic rollout, per step (3 DMPs)",
                f"{pyd_step * 1e6:.2f} us",
                f"{per_step[m] / pyd_step:.3f}x",
            )
        )
    for m in ("rmp", "qp"):
        rows.append(
            (
                f"{m.upper()}-DMP fit of 2000 samples in-process",
                f"{fit[m] * 1e3:.1f} ms",
                "pydmps imitate_path, 2000 samples",
                f"{pyd_fit * 1e3:.1f} ms",
                f"{fit[m] / pyd_fit:.3f}x",
            )
        )
    return rows, pyd_step


ROOT = Path(__file__).resolve().parents[1]


def latency_rows(tmp_path: Path, r: int) -> list[tuple[str, ...]]:
    """Start-up figures: small whole-process commands against
    ``python -c "import numpy, typer"``, and the in-process fit of the one-cycle sample demo."""
    from pdmp_cli.api import fit, read_trajectory

    model, gen = tmp_path / "lat.json", tmp_path / "lat.csv"
    wiping, shaking = ROOT / "sample_data" / "wiping.csv", ROOT / "sample_data" / "shaking.csv"
    commands = [
        ("pdmp fit sample_data/wiping.csv -o m.json", ["fit", str(wiping), "-o", str(model)]),
        ("pdmp generate m.json -o g.csv (one cycle)", ["generate", str(model), "-o", str(gen)]),
        ("pdmp check g.csv", ["check", str(gen)]),
        ("pdmp phase sample_data/shaking.csv", ["phase", str(shaking)]),
    ]
    # The baseline and the commands in turn, r rounds (after a warm-up round), so that the
    # machine's drift over the minute falls on both sides of each ratio.
    runs = [[PY, "-c", "import numpy, typer"]] + [[*PDMP, *args] for _, args in commands]
    for cmd in runs:
        wall(cmd, 1, warm=False)  # warm-up round, not counted
    times: list[list[float]] = [[] for _ in runs]
    for _ in range(r):
        for cmd, sink in zip(runs, times, strict=True):
            sink.append(wall(cmd, 1, warm=False))
    base, *each = (statistics.median(t) for t in times)
    rows = []
    for (label, _), t in zip(commands, each, strict=True):
        rows.append(
            (
                label,
                f"{t * 1e3:.0f} ms",
                'python -c "import numpy, typer"',
                f"{base * 1e3:.0f} ms",
                f"{t / base:.2f}x",
            )
        )
    from dataclasses import replace

    from pdmp_cli.core.rotations import quaternion as quat

    traj = read_trajectory(wiping)
    fit(traj)  # first call: lazy imports
    # Each call fits another recording (the demo turned by its own small rotation), so nothing
    # computed for one call (the path mean pdmp remembers within a fit) serves the next.
    turns = quat.exp(1e-3 * np.arange(1, 8)[:, None] * np.array([0.3, -0.5, 0.8]))
    demos = [replace(traj, q_wxyz=quat.multiply(t, traj.q_wxyz), sha256="") for t in turns]
    # Batches of one fit per turned copy, the methods and the baseline interleaved, so that a
    # slow minute of the machine falls on all of them; each figure is its best batch's median
    # (timeit's reasoning: slower batches measure the machine, not the fit).
    best: dict[str, float] = {"lstsq": np.inf, "rmp": np.inf, "qp": np.inf}
    every: dict[str, list[float]] = {"rmp": [], "qp": []}
    for _ in range(r + 2):
        best["lstsq"] = min(
            best["lstsq"],
            median_time(lambda: np.linalg.lstsq(np.ones((400, 50)), np.ones((400, 3))), 7),
        )
        for method in ("rmp", "qp"):
            batch = []
            for demo in demos:
                t0 = time.perf_counter()
                fit(demo, method=method)
                batch.append(time.perf_counter() - t0)
            every[method].extend(batch)
            best[method] = min(best[method], statistics.median(batch))
    for method in ("rmp", "qp"):
        rows.append(
            (
                f"{method.upper()}-DMP fit in-process, one-cycle wiping (400 samples; best of "
                f"{r + 2} batch medians, median of all {len(every[method])} fits in brackets)",
                f"{best[method] * 1e3:.2f} ms ({statistics.median(every[method]) * 1e3:.2f})",
                "numpy lstsq of a 400 x 50 design",
                f"{best['lstsq'] * 1e3:.2f} ms",
                f"{best[method] / best['lstsq']:.1f}x",
            )
        )
    return rows


def spd_row(tmp_path: Path, r: int, big_steps: int, rmp_step: float) -> tuple[str, ...]:
    """An SPD-DMP (3 x 3 stiffness) rollout per step, whole process, CSV with the
    upper triangle and the eigenvalues, against RMP-DMP's per step in the same run."""
    model = tmp_path / "spd.json"
    demo = ROOT / "sample_data" / "stiffness.csv"
    subprocess.run(
        [*PDMP, "fit", str(demo), "--method", "spd", "-o", str(model)],
        check=True,
        capture_output=True,
    )
    out = tmp_path / "spd.csv"

    def gen(steps: int, repeat: int) -> float:
        args = ["generate", str(model), "--duration", str(steps / 1000), "--rate", "1000"]
        return wall([*PDMP, *args, "-o", str(out)], repeat)

    per_step = (gen(big_steps, max(1, r // 2)) - gen(1000, r)) / (big_steps - 1000)
    return (
        "generate SPD-DMP 3 x 3, per step (whole process, CSV)",
        f"{per_step * 1e6:.2f} us",
        "generate RMP-DMP, per step (same run)",
        f"{rmp_step * 1e6:.2f} us",
        f"{per_step / rmp_step:.2f}x",
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke run")
    args = ap.parse_args()
    r = args.repeat
    big_steps = 100_000 if args.quick else 1_000_000
    fit_n = 16_000 if args.quick else 160_000
    rss_n = 100_000 if args.quick else 1_000_000
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        help_t = wall([*PDMP, "--help"], r)
        typer_t = wall([PY, "-c", "import typer"], r)
        rows.append(
            (
                "pdmp --help",
                f"{help_t * 1e3:.0f} ms",
                'python -c "import typer"',
                f"{typer_t * 1e3:.0f} ms",
                f"{help_t / typer_t:.2f}x",
            )
        )
        rows.extend(latency_rows(tmp_path, r))
        library_rows, pyd_step = in_process_rows(r, big_steps)
        small = demo_csv(tmp_path / "small.csv", 1, 1000, noise=0.0)
        pass_t = wall([PY, "-c", "pass"], r)
        step_of: dict[str, float] = {}
        for method in ("rmp", "qp"):
            model = tmp_path / f"{method}.json"
            subprocess.run(
                [*PDMP, "fit", str(small), "--method", method, "-o", str(model)],
                check=True,
                capture_output=True,
            )
            out = tmp_path / "out.csv"
            small_t = wall(
                [
                    *PDMP,
                    "generate",
                    str(model),
                    "--duration",
                    "1",
                    "--rate",
                    "1000",
                    "-o",
                    str(out),
                ],
                r,
            )
            big_t = wall(
                [
                    *PDMP,
                    "generate",
                    str(model),
                    "--duration",
                    str(big_steps / 1000),
                    "--rate",
                    "1000",
                    "-o",
                    str(out),
                ],
                max(1, r // 2),
            )
            per_step = (big_t - small_t) / (big_steps - 1000)
            step_of[method] = per_step
            rows.append(
                (
                    f"generate {method.upper()}-DMP, per step (whole process, CSV)",
                    f"{per_step * 1e6:.2f} us",
                    "pydmps rhythmic rollout, per step (in-process)",
                    "not run" if pyd_step is None else f"{pyd_step * 1e6:.2f} us",
                    "" if pyd_step is None else f"{per_step / pyd_step:.3f}x",
                )
            )
            rows.append(
                (
                    f"generate {method.upper()}-DMP, 1000 steps (whole process)",
                    f"{small_t * 1e3:.0f} ms",
                    "python start-up",
                    f"{pass_t * 1e3:.0f} ms",
                    f"{small_t / pass_t:.1f}x",
                )
            )
        rows.append(spd_row(tmp_path, r, big_steps, step_of["rmp"]))
        rows.extend(library_rows)
        demo_small = demo_csv(tmp_path / "fit_small.csv", 10, 200)
        demo_big = demo_csv(tmp_path / "fit_big.csv", fit_n / 200, 200)
        fs = wall(
            [*PDMP, "fit", str(demo_small), "--period", "1", "-o", str(tmp_path / "a.json")], r
        )
        fb = wall([*PDMP, "fit", str(demo_big), "--period", "1", "-o", str(tmp_path / "b.json")], r)
        per_sample = (fb - fs) / (fit_n - 2000)
        rows.append(
            (
                f"fit per sample ({fit_n} samples)",
                f"{per_sample * 1e6:.2f} us",
                "fit of 2000 samples",
                f"{fs * 1e3:.0f} ms",
                f"{fb / fs:.1f}x",
            )
        )
        demo_rss = demo_csv(tmp_path / "fit_rss.csv", rss_n / 200, 200)
        rss = peak_rss_mb(
            [*PDMP, "fit", str(demo_rss), "--period", "1", "-o", str(tmp_path / "c.json")]
        )
        base = peak_rss_mb([PY, "-c", "import numpy, scipy.linalg, pandas"])
        rows.append(
            (
                f"fit peak RSS ({rss_n} samples)",
                f"{rss:.0f} MB",
                "python + numpy/scipy/pandas imported",
                f"{base:.0f} MB",
                f"{rss / base:.1f}x",
            )
        )
    print(f"pdmp performance, medians of {r} runs ({'quick' if args.quick else 'full'} sizes)")
    print("| figure | value | baseline | value | ratio |")
    print("|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
