"""Following a live rhythm: continuity, start-up, lock honesty, rates, throughput and latency.

    python bench/follow.py [--real ../shared/real_data] [--quick]

Prints the table of the README's follow section. Accuracy figures are in radians of geodesic
distance to the live input (or, for phase, in % of the cycle); the drift figures are divided by
the best fixed-period replay searched over periods and phase offsets; speeds are whole processes
through real pipes, next to a baseline measured in the same run (a Python process that echoes
each line it reads, flushed).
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
from pdmp_cli.core.rotations import quaternion as quat  # noqa: E402

PDMP = [sys.executable, "-m", "pdmp_cli"]
ECHO = [
    sys.executable,
    "-c",
    "import sys\nfor l in sys.stdin:\n    sys.stdout.write(l); sys.stdout.flush()",
]
PERIOD = 2.0
MOTION = synthetic.wiping(period_s=PERIOD)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def model_of(method: str = "rmp"):
    t0 = np.arange(400) / 200.0
    return pdmp.fit((t0, MOTION.q_wxyz(t0)), method=method, period=PERIOD)


def run(model, t: np.ndarray, q: np.ndarray, **kwargs):
    follower = pdmp.Follower(model, **kwargs)
    out = [follower.step(a, b) for a, b in zip(t.tolist(), q, strict=True)]
    return follower, out


def best_fixed(replay, t: np.ndarray, q: np.ndarray, periods: np.ndarray) -> float:
    """The best RMS of ``replay(phase)`` against ``q`` over fixed periods and phase offsets."""
    best = np.inf
    for p in periods:
        for off in np.linspace(0.0, 2 * np.pi, 64, endpoint=False):
            best = min(best, rms(quat.geodesic_distance(replay(2 * np.pi * t / p + off), q)))
    return best


def readme_example() -> tuple[float, float]:
    """Largest output step over the input's largest, and the largest speed over the model's."""
    model = pdmp.fit(pdmp.read_trajectory(ROOT / "sample_data" / "wiping.csv"), method="qp")
    demo = pdmp.read_trajectory(ROOT / "sample_data" / "wiping.bag", topic="/ee_pose")
    follower, out = run(model, demo.t_s, demo.q_wxyz)
    got = np.array([o.q_wxyz for o in out])
    step_out = quat.geodesic_distance(got[1:], got[:-1]).max()
    step_in = quat.geodesic_distance(demo.q_wxyz[1:], demo.q_wxyz[:-1]).max()
    speed = max(float(np.linalg.norm(o.omega)) for o in out)
    return step_out / step_in, speed / follower.max_speed


def self_follow() -> tuple[float, float]:
    """Max error from cycle 2 on and max frequency error after cycle 1, over 8 start phases and
    both methods, on the model's own cycle at its frequency (100 Hz)."""
    err = freq = 0.0
    t = np.arange(12 * 100) / 100.0
    for method in ("rmp", "qp"):
        model = model_of(method)
        cycle = model.rollout(n_samples=2048, dt=PERIOD / 2048).q_wxyz
        for start in np.linspace(0.0, 2 * np.pi, 8, endpoint=False):
            idx = ((2 * np.pi * t / PERIOD + start) / (2 * np.pi) * 2048).astype(int) % 2048
            q = cycle[idx]
            _, out = run(model, t, q)
            got = np.array([o.q_wxyz for o in out])
            later = t >= PERIOD
            err = max(err, float(quat.geodesic_distance(got[later], q[later]).max()))
            f = np.array([o.frequency_hz for o in out])[later]
            freq = max(freq, float(np.max(np.abs(f * PERIOD - 1.0))))
    return err, 100 * freq


def steady_phase() -> float:
    """Phase error RMS in % of the cycle, 10-40 s of an exact rhythm at another phase."""
    t = np.arange(4000) / 100.0
    true = 2 * np.pi * t / PERIOD + 2.0
    _, out = run(model_of(), t, MOTION.q_at_phase(true))
    phase = np.array([o.phase for o in out])
    late = t > 10.0
    return 100 * rms(np.angle(np.exp(1j * (phase - true)))[late]) / (2 * np.pi)


def cold(speed: float) -> float:
    """Cycles of a rhythm ``speed`` times the model's until the frequency is within 2 % for good."""
    t = np.arange(3000) / 100.0
    _, out = run(model_of(), t, MOTION.q_at_phase(2 * np.pi * speed * t / PERIOD + 1.0))
    f = np.array([o.frequency_hz for o in out]) * PERIOD / speed
    off = np.flatnonzero(np.abs(f - 1.0) > 0.02)
    return float(t[off[-1] + 1] * speed / PERIOD) if len(off) else 0.0


def stop() -> tuple[float, float]:
    """Cycles after the rhythm stops until the output is at rest, and until ``locked`` = 0."""
    t = np.arange(3000) / 100.0
    q = MOTION.q_at_phase(2 * np.pi * np.minimum(t, 15.0) / PERIOD + 1.0)
    _, out = run(model_of(), t, q)
    after = t > 15.0
    speed = np.array([np.linalg.norm(o.omega) for o in out])[after]
    locked = np.array([o.locked for o in out])[after]
    rest = t[after][np.flatnonzero(speed > 1e-9)[-1] + 1] if (speed > 1e-9).any() else 15.0
    unlocked = t[after][np.argmax(~locked)]
    return (rest - 15.0) / PERIOD, (unlocked - 15.0) / PERIOD


def false_locks() -> str:
    rng = np.random.default_rng(7)
    t = np.arange(3000) / 100.0
    base = np.tile(MOTION.q_wxyz(np.array([0.3])), (len(t), 1))
    cases = {
        "constant": base,
        "noise": quat.normalize(rng.normal(size=(len(t), 4))),
        "reversed": MOTION.q_at_phase(-2 * np.pi * t / PERIOD),
    }
    counts = {k: sum(o.locked for o in run(model_of(), t, q)[1]) for k, q in cases.items()}
    slow = np.arange(0.0, 60.0, 0.4)  # a 2x rhythm at 2.5 rows a cycle
    _, out = run(model_of(), slow, MOTION.q_at_phase(4 * np.pi * slow / PERIOD))
    counts["undersampled"] = sum(o.locked for o in out)
    return ", ".join(f"{k} {v}" for k, v in counts.items()) + " locked rows"


def learn_at(rate: float, gap: float = 0.0, period: float | None = 1.8) -> tuple[float, float]:
    """``--learn`` on a clean 10-cycle rhythm at ``rate`` Hz (``gap`` s without input after 8 s;
    ``period`` None: found first): RMS over the last 3 cycles, and the output's top speed over
    the input's."""
    from pdmp_cli.core.online.learn import OnlineLearner
    from pdmp_cli.core.online.period_first import PeriodFirstLearner

    t = np.arange(int(10 * PERIOD * rate)) / rate
    t = np.where(t > 8.0, t + gap, t)
    q = MOTION.q_wxyz(t)
    if period is None:
        late = PeriodFirstLearner("rmp")
        states = [s for a, b in zip(t, q, strict=True) for s in late.step(a, b)]
    else:
        learner = OnlineLearner(period, "rmp")
        states = [learner.step(a, b) for a, b in zip(t, q, strict=True)]
    out = np.array([s.q_wxyz for s in states])
    top = max(float(np.linalg.norm(s.omega)) for s in states)
    fine = np.arange(int(2 * PERIOD * 1000)) / 1000.0
    own = float(np.linalg.norm(quat.angular_velocity(fine, MOTION.q_wxyz(fine)), axis=1).max())
    last3 = t >= t[-1] - 3 * PERIOD
    with np.errstate(all="ignore"):
        return rms(quat.geodesic_distance(out[last3], q[last3])), top / own


def synthetic_drift() -> tuple[float, float, float]:
    t = np.arange(6000) / 100.0
    freq = 0.5 * (1.0 + 0.25 * np.sin(2 * np.pi * t / 20.0))
    q = MOTION.q_at_phase(2 * np.pi * np.cumsum(freq) / 100.0 + 1.3)
    _, out = run(model_of(), t, q)
    got = np.array([o.q_wxyz for o in out])
    after = t >= 5.0
    err = rms(quat.geodesic_distance(got[after], q[after]))
    fixed = best_fixed(MOTION.q_at_phase, t[after], q[after], np.linspace(1.6, 2.4, 41))
    return err, fixed, err / fixed


def real_drift(real: Path) -> tuple[float, float, float] | None:
    csv = real / "csv" / "derived_broad_07_undisturbed_fast_rotation_B_opt_quat.csv"
    if not csv.exists():
        return None
    demo = pdmp.read_trajectory(csv, drop_invalid=True, start=36.0, end=44.0)
    model = pdmp.fit(demo, method="rmp")  # the best fixed-period model of the window
    _, out = run(model, demo.t_s, demo.q_wxyz)
    got = np.array([o.q_wxyz for o in out])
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


def rows_file(tmp: Path, seconds: float = 200.0, rate: float = 500.0) -> tuple[Path, Path, int]:
    model = tmp / "m.json"
    pdmp.save_model(model_of(), model)
    t = np.arange(int(seconds * rate)) / rate
    q = MOTION.q_at_phase(2 * np.pi * 0.55 * t)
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


def same_bytes(tmp: Path, model: Path) -> str:
    """Whether ``cat FILE | pdmp follow MODEL -`` writes what ``pdmp follow MODEL FILE`` does,
    for the layouts of the tests: header units, a two-row header, epoch nanoseconds."""
    t = np.arange(600) / 100.0
    q = MOTION.q_wxyz(t)
    layouts = {
        "t_ms": ("t_ms,qw,qx,qy,qz", [f"{v:.3f}" for v in 1e3 * t], ","),
        "two-row": ("Time (s);Orientation;;;;Extra\n;W;X;Y;Z;e", [f"{v:.6f}" for v in t], ";"),
        "epoch ns": (
            "t,qw,qx,qy,qz",
            [str(1_700_000_000_000_000_000 + round(v * 1e9)) for v in t],
            ",",
        ),
    }
    verdict = []
    for name, (header, stamps, sep) in layouts.items():
        extra = [";0"] if name == "two-row" else [""]
        body = "\n".join(
            sep.join([s, *(f"{v:.12f}" for v in row)]) + extra[0]
            for s, row in zip(stamps, q, strict=True)
        )
        path = tmp / f"{name.replace(' ', '_')}.csv"
        path.write_text(header + "\n" + body + "\n")
        a = subprocess.run([*PDMP, "follow", str(model), str(path)], capture_output=True)
        with open(path, "rb") as fh:
            b = subprocess.run([*PDMP, "follow", str(model), "-"], stdin=fh, capture_output=True)
        same = a.returncode == 0 and a.stdout == b.stdout
        verdict.append(f"{name} {'same' if same else 'DIFFER'}")
    return ", ".join(verdict)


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


def row(*cells: str) -> None:
    print("| " + " | ".join(cells) + " |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--real", type=Path, default=ROOT.parent / "shared" / "real_data")
    args = ap.parse_args()
    row("figure", "must", "goal", "measured")
    row("---", "---", "---", "---")
    ratio, speed = readme_example()
    row(
        "README example: largest output step ÷ the input's largest step",
        "≤ 2",
        "≤ 1.2",
        f"{ratio:.3f} (largest speed {speed:.3f}× the model's)",
    )
    err, freq = self_follow()
    row(
        "self-follow from 8 start phases, both methods: max error from cycle 2 on",
        "≤ 0.05 rad",
        "≤ 0.01",
        f"{err:.4f} rad",
    )
    row(
        "frequency error on an exact-frequency input after cycle 1 (max)",
        "≤ 1 %",
        "≤ 0.2 %",
        f"{freq:.3f} %",
    )
    row(
        "phase error, steady state, RMS (% of the cycle)",
        "≤ 1 %",
        "≤ 0.3 %",
        f"{steady_phase():.4f} %",
    )
    row(
        "cold start at 0.5× / 2×: cycles until the frequency is within 2 %",
        "≤ 3",
        "≤ 2",
        f"{cold(0.5):.2f} / {cold(2.0):.2f}",
    )
    rest, unlocked = stop()
    row(
        "the rhythm stops: cycles until at rest; until `locked` = 0",
        "≤ 1; ≤ 1",
        "≤ 0.5",
        f"{rest:.2f}; {unlocked:.2f}",
    )
    row(
        "`locked` on constant / noise / reversed / undersampled input",
        "never",
        "never",
        false_locks(),
    )
    runs = {r: learn_at(r) for r in (20.0, 100.0, 1000.0, 5000.0)}
    row(
        "`--learn` on a clean cycle, RMS over the last 3 of 10 cycles (rad)",
        "≤ 0.02 each",
        "≤ 0.005",
        ", ".join(f"{r:g} Hz {v[0]:.3g}" for r, v in runs.items()),
    )
    gaps = [learn_at(r, gap=5.0) for r in (20.0, 100.0, 1000.0)]
    row(
        "`--learn`: output's top speed ÷ the input's, 20 Hz–5 kHz; the same after a 5 s gap",
        "≤ 1.5",
        "",
        f"{max(v[1] for v in runs.values()):.3f}; {max(v[1] for v in gaps):.3f}",
    )
    found = learn_at(100.0, period=None)
    row(
        "`--learn` without `--period` (found in the first cycles), 100 Hz: RMS as above",
        "≤ 0.02",
        "≤ 0.005",
        f"{found[0]:.3g} (top speed {found[1]:.3f}× the input's)",
    )
    err, fixed, ratio = synthetic_drift()
    row(
        "drift ±25 %: RMS after 5 s ÷ best fixed replay",
        "≤ 0.5",
        "≤ 0.1",
        f"{ratio:.3f} ({err:.3g} / {fixed:.3g} rad)",
    )
    real = real_drift(args.real)
    broad = "real drift (BROAD trial 07, 36–44 s) ÷ the best fixed model of the window"
    if real is None:
        row(broad, "≤ 1.0", "≤ 0.5", f"not run: {args.real} absent")
    else:
        row(broad, "≤ 1.0", "≤ 0.5", f"{real[2]:.3f} ({real[0]:.3g} / {real[1]:.3g} rad)")
    with tempfile.TemporaryDirectory() as d:
        model, data, n = rows_file(Path(d))
        row("stdin vs file: same bytes", "same", "", same_bytes(Path(d), model))
        echo = throughput(ECHO, data, n)
        ours = throughput([*PDMP, "follow", str(model), "-"], data, n)
        med, p99 = latency([*PDMP, "follow", str(model), "-"], data)
        emed, ep99 = latency(ECHO, data)
        row(
            f"rows/s through a pipe ({n:,} rows at 500 Hz, whole process); latency median / p99",
            "≥ 20k; ≤ 2 ms",
            "100k; 0.5 ms",
            f"{ours:,.0f} (echo {echo:,.0f}); {med:.3f} / {p99:.3f} ms (echo {emed:.3f} / "
            f"{ep99:.3f})",
        )


if __name__ == "__main__":
    main()
