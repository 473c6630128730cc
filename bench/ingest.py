"""Ingest speed: pdmp ingest vs merely iterating the raw messages with rosbags (same run).

    python bench/ingest.py [--messages 200000] [--repeat 5]

Writes 200k PoseStamped as a ROS1 bag and as a ROS2 MCAP bag (rosbags' writers) in a temporary
folder, then times, as medians of repeated runs:
- baseline: ``for _ in AnyReader.messages(connections)`` (raw bytes, no decoding);
- pdmp in-process: open, decode, validate and write the canonical CSV (``load`` + CSV bytes);
- pdmp whole process: ``pdmp ingest FILE -o out.csv`` (start-up included).
Prints a table with each figure, its baseline and the ratio.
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

from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.io.bagwriter import Series, write_recording


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    n = args.messages
    t = np.arange(n, dtype=np.int64) * 5_000_000 + 1_700_000_000_000_000_000
    phase = np.arange(n) / 400.0 * 2 * np.pi
    q = quat.exp(np.column_stack([0.3 * np.sin(phase), 0.2 * np.cos(phase), 0.1 + 0 * phase]))
    p = np.column_stack([np.sin(phase), np.cos(phase), 0 * phase])
    series = [Series("/ee_pose", "geometry_msgs/msg/PoseStamped", t, q, p)]
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source
    from pdmp_cli.io.tabular import trajectory_csv_bytes

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for container, name in (("ros1", "poses.bag"), ("mcap", "poses_mcap")):
            path = write_recording(Path(tmp) / name, container, series)

            def raw_iteration(path: Path = path) -> None:
                store = get_typestore(Stores.ROS2_HUMBLE)
                with AnyReader([path], default_typestore=store) as reader:
                    conns = [c for c in reader.connections if c.topic == "/ee_pose"]
                    for _ in reader.messages(connections=conns):
                        pass

            def pdmp_inprocess(path: Path = path) -> None:
                src = open_source(str(path))
                trajectory_csv_bytes(load_trajectory(src, ReadOptions()))

            out = Path(tmp) / "out.csv"

            def pdmp_process(path: Path = path, out: Path = out) -> None:
                subprocess.run(
                    [sys.executable, "-m", "pdmp_cli", "ingest", str(path), "-o", str(out)],
                    check=True,
                    capture_output=True,
                )

            def python_start() -> None:
                subprocess.run([sys.executable, "-c", "import rosbags.highlevel"], check=True)

            base = median_time(raw_iteration, args.repeat)
            inproc = median_time(pdmp_inprocess, args.repeat)
            proc = median_time(pdmp_process, args.repeat)
            start = median_time(python_start, args.repeat)
            rows.append(
                (f"{container}: pdmp ingest, in-process", inproc, "raw rosbags iteration", base)
            )
            rows.append(
                (
                    f"{container}: pdmp ingest, whole process",
                    proc,
                    "raw iteration + python start",
                    base + start,
                )
            )
    print(f"{n} PoseStamped messages, medians of {args.repeat} runs")
    print("| figure | seconds | baseline | seconds | ratio |")
    print("|---|---|---|---|---|")
    for what, secs, bname, bsecs in rows:
        print(f"| {what} | {secs:.3f} | {bname} | {bsecs:.3f} | {secs / bsecs:.2f}x |")


if __name__ == "__main__":
    main()
