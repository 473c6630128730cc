"""Following a live rhythm (issue 14): accuracy, frequency tracking, throughput, latency, pacing.

    python bench/follow.py [--real ../shared/real_data]

Prints the issue's table. Accuracy figures are RMS geodesic errors of the followed output to the
live input after a 5 s lock-in, divided by the best fixed-period replay (period and phase offset
searched); speeds are whole processes through real pipes, next to a baseline measured in the same
run (a Python process that echoes each line it reads, flushed).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pdmp_cli as pdmp  # noqa: E402
from pdmp_cli import synthetic  # noqa: E402
from pdmp_cli.core import quaternion as quat  # noqa: E402

PDMP = [sys.executable, "-m", "pdmp_cli"]
ECHO = [
    sys.executable,
    "-c",
    "import sys\nfor l in sys.stdin:\n    sys.stdout.write(l); sys.stdout.flush()",
]


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def best_fixed(replay, t: np.ndarray, q: np.ndarray, periods: np.ndarray) -> float:
    """The best RMS of ``replay(phase)`` against ``q`` over fixed periods and phase offsets."""
    best = np.inf
    for p in periods:
        for off in np.linspace(0.0, 2 * np.pi, 64, endpoint=False):
            best = min(best, rms(quat.geodesic_distance(replay(2 * np.pi * t / p + off), q)))
    return best


def synthetic_drift() -> tuple[float, float, float]:
    motion = synthetic.wiping(period_s=2.0)
    t0 = np.arange(400) / 200.0
    model = pdmp.RmpDmp().fit((t0, motion.q_wxyz(t0)), period=2.0)
    rate = 100.0
    t = np.arange(int(60 * rate)) / rate
    freq = 0.5 * (1.0 + 0.25 * np.sin(2 * np.pi * t / 20.0))
    q = motion.q_at_phase(2 * np.pi * np.cumsum(freq) / rate + 1.3)
    follower = pdmp.Follower(model)
    got = np.array([follower.step(a, b).q_wxyz for a, b in zip(t, q, strict=True)])
    after = t >= 5.0
    err = rms(quat.geodesic_distance(got[after], q[after]))
    fixed = best_fixed(motion.q_at_phase, t[after], q[after], np.linspace(1.6, 2.4, 41))
    return err, fixed, err / fixed


def chirp() -> float:
    motion = synthetic.wiping(period_s=1.0)
    t0 = np.arange(400) / 400.0
    model = pdmp.RmpDmp().fit((t0, motion.q_wxyz(t0)), period=1.0)
    t = np.arange(40 * 200) / 200.0
    freq = 0.8 + 0.4 * t / 40.0
    q = motion.q_at_phase(2 * np.pi * np.cumsum(freq) / 200.0 + 0.7)
    follower = pdmp.Follower(model)
    f = np.array([follower.step(a, b).frequency_hz for a, b in zip(t, q, strict=True)])
    late = t > 10.0
    return float(np.max(np.abs(f[late] - freq[late]) / freq[late]))


def real_drift(real: Path) -> tuple[float, float, float] | None:
    csv = real / "csv" / "derived_broad_07_undisturbed_fast_rotation_B_opt_quat.csv"
    if not csv.exists():
        return None
    demo = pdmp.read_trajectory(csv, drop_invalid=True, start=36.0, end=44.0)
    model = pdmp.fit(demo, method="rmp")  # the best fixed-period model of the window
    follower = pdmp.Follower(model)
    got = np.array([follower.step(a, b).q_wxyz for a, b in zip(demo.t_s, demo.q_wxyz, strict=True)])
    after = demo.t_s >= 2.0  # ~5 cycles of this 0.4 s rhythm
    err = rms(quat.geodesic_distance(got[after], demo.q_wxyz[after]))
    cycle = model.rollout(n_samples=1024, dt=model.period_ / 1024).q_wxyz

    def replay(phase: np.ndarray) -> np.ndarray:
        return cycle[(np.mod(phase, 2 * np.pi) / (2 * np.pi) * 1024).astype(int) % 1024]

    p = model.period_
    fixed = best_fixed(
        replay, demo.t_s[after], demo.q_wxyz[after], np.linspace(0.95 * p, 1.05 * p, 21)
    )
    return err, fixed, err / fixed


def learn() -> float:
    from pdmp_cli.core.learn import OnlineLearner

    motion = synthetic.wiping(period_s=2.0)
    t = np.arange(2000) / 100.0
    q = motion.q_wxyz(t)
    learner = OnlineLearner(1.8, "rmp")
    out = np.array([learner.step(a, b).q_wxyz for a, b in zip(t, q, strict=True)])
    last3 = t >= 14.0
    return rms(quat.geodesic_distance(out[last3], q[last3]))


def rows_file(tmp: Path, seconds: float = 200.0, rate: float = 500.0) -> tuple[Path, Path, int]:
    motion = synthetic.wiping(period_s=2.0)
    t0 = np.arange(400) / 200.0
    model = tmp / "m.json"
    pdmp.save_model(pdmp.RmpDmp().fit((t0, motion.q_wxyz(t0)), period=2.0), model)
    t = np.arange(int(seconds * rate)) / rate
    q = motion.q_at_phase(2 * np.pi * 0.55 * t)
    data = tmp / "rows.csv"
    np.savetxt(
        data,
        np.column_stack([t, q]),
        delimiter=",",
        header="t,qw,qx,qy,qz",
        comments="",
        fmt="%.9f",
    )
    return model, data, len(t)


def throughput(cmd: list[str], data: Path, n: int) -> float:
    with open(data, "rb") as fh:
        start = time.perf_counter()
        subprocess.run(
            cmd, stdin=fh, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True
        )
    return n / (time.perf_counter() - start)


def latency(cmd: list[str], data: Path, rows: int = 2000) -> tuple[float, float]:
    lines = data.read_text().splitlines()
    proc = subprocess.Popen(
        cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, bufsize=0
    )
    proc.stdin.write((lines[0] + "\n").encode())
    times = []
    for k, line in enumerate(lines[1 : rows + 1]):
        start = time.perf_counter()
        proc.stdin.write((line + "\n").encode())
        proc.stdout.readline()
        if k == 0 and cmd is not ECHO:
            proc.stdout.readline()  # the header comes with the first row
        times.append(time.perf_counter() - start)
    proc.stdin.close()
    proc.wait()
    times = sorted(times[50:])
    return 1e3 * statistics.median(times), 1e3 * times[int(0.99 * len(times))]


def pacing(model: Path) -> str:
    res = subprocess.run(
        [*PDMP, "generate", str(model), "--duration", "20", "--rate", "500", "--realtime"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        check=True,
    )
    return next(line for line in res.stderr.splitlines() if "paced" in line).removeprefix("pdmp: ")


def row(*cells: str) -> None:
    print("| " + " | ".join(cells) + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--real", type=Path, default=ROOT.parent / "shared" / "real_data")
    args = ap.parse_args()
    err, fixed, ratio = synthetic_drift()
    row("figure", "must", "goal", "measured")
    row("---", "---", "---", "---")
    drift = "follow ±25 % drift, RMS after 5 s ÷ best fixed replay"
    row(drift, "≤ 0.5", "≤ 0.1", f"{ratio:.3f} ({err:.3g} / {fixed:.3g} rad)")
    real = real_drift(args.real)
    broad = "follow on a real drifting recording (BROAD 36-44 s) ÷ best fixed model"
    if real is None:
        row(broad, "≤ 1.0", "≤ 0.5", f"not run: {args.real} absent")
    else:
        row(broad, "≤ 1.0", "≤ 0.5", f"{real[2]:.3f} ({real[0]:.3g} / {real[1]:.3g} rad)")
    chirp_error = 100 * chirp()
    row(
        "chirp 0.8 → 1.2 Hz, max relative frequency error after 10 s",
        "≤ 2 %",
        "≤ 0.5 %",
        f"{chirp_error:.2f} %",
    )
    with tempfile.TemporaryDirectory() as d:
        model, data, n = rows_file(Path(d))
        echo = throughput(ECHO, data, n)
        ours = throughput([*PDMP, "follow", str(model), "-"], data, n)
        row(
            f"`pdmp follow` rows per second through a pipe ({n} rows, whole process)",
            "≥ 20,000",
            "≥ 100,000",
            f"{ours:,.0f} (echo baseline {echo:,.0f}: {ours / echo:.3f}×)",
        )
        med, p99 = latency([*PDMP, "follow", str(model), "-"], data)
        emed, ep99 = latency(ECHO, data)
        row(
            "latency, one row in to its row out, median / p99",
            "≤ 2 / 10 ms",
            "≤ 0.3 / 2 ms",
            f"{med:.3f} / {p99:.3f} ms (echo {emed:.3f} / {ep99:.3f} ms)",
        )
        row(
            "`--learn` on a clean 10-cycle demo, RMS over the last 3 cycles",
            "≤ 0.02 rad",
            "≤ 0.005",
            f"{learn():.4f} rad (RMP, started 10 % off the period)",
        )
        print()
        print(f"generate --realtime at 500 Hz for 20 s: {pacing(model)}")


if __name__ == "__main__":
    main()
