"""Live ROS 2 through pdmp: latency of ``pdmp follow --ros2-in --ros2-out`` and the input rate it
takes without losing a message, on the loopback interface.

    python bench/ros2.py [--seconds 10] [--rates 1000,5000]    (with the ros2 extra installed)

Latency: this script publishes PoseStamped at 200 Hz, each stamped with the wall clock when it
is written; ``pdmp follow MODEL --ros2-in /bench/in --ros2-out /bench/out`` follows them and
publishes a PoseStamped per row, stamped with its input's stamp; this script takes them and
measures arrival minus stamp (one machine, one clock). The baseline, in the same run, is a relay
that takes each message and publishes it again at once (Python, the same DDS binding): what
any Python node adds. Rate: reliable QoS at each rate for ``--seconds``; the messages pdmp
read against those sent.

Every participant uses the loopback-only configuration (``pdmp_cli.io.ros2.loopback_config``).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

RELAY = """
import sys, time
from pdmp_cli.io import ros2
from pdmp_cli.io.ros2_topic import LiveTopic
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic
t = "geometry_msgs/msg/PoseStamped"
live = LiveTopic("/bench/in", t, reliable=True)
cls = ros2.idl_type(t)
w = DataWriter(ros2.participant(None), Topic(ros2.participant(None), "rt/bench/out", cls),
               qos=ros2.endpoint_qos(t, reliable=True, depth=10))
print("up", flush=True)
while True:
    for _, data in live.take(0.1):
        w.write(cls.deserialize(data))
"""


def _env(domain: int) -> dict[str, str]:
    from pdmp_cli.io import ros2

    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "CYCLONEDDS"))}
    env.update(CYCLONEDDS_URI=ros2.loopback_config(), ROS_LOCALHOST_ONLY="1")
    env["ROS_DOMAIN_ID"] = str(domain)
    return env


def _model(folder: Path) -> Path:
    model = folder / "m.json"
    subprocess.run([sys.executable, "-m", "pdmp_cli", "fit", str(ROOT / "sample_data" /
                    "wiping.csv"), "-o", str(model)], check=True, capture_output=True)  # fmt: skip
    return model


def _signal(period: float, t: float) -> np.ndarray:
    a = 0.4 * np.sin(2 * np.pi * t / period)
    return np.array([np.cos(a / 2), np.sin(a / 2), 0.0, 0.0])


def latency(node: list[str], domain: int, seconds: float, period: float) -> np.ndarray:
    """Arrival minus stamp (ms) of each output message while ``node`` relays 200 Hz input."""
    from pdmp_cli.io import ros2

    env = _env(domain)
    os.environ.update({k: v for k, v in env.items() if k.startswith(("ROS_", "CYCLONEDDS"))})
    proc = subprocess.Popen(node, env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    from pdmp_cli.io.ros2_topic import LiveTopic

    out = LiveTopic("/bench/out", "geometry_msgs/msg/PoseStamped", domain=domain, reliable=True)
    pub = ros2.PosePublisher("/bench/in", frame_id="b", domain=domain)
    end = time.monotonic() + 20
    while pub.matched() == 0 and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(0.5)
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    lat: list[float] = []
    start = time.monotonic()
    n = int(seconds * 200)
    for i in range(n):
        wait = start + i / 200 - time.monotonic()
        while wait > 0:
            for _, data in out.take(min(wait, 0.002)):
                now = time.time_ns()
                msg = store.deserialize_cdr(data, "geometry_msgs/msg/PoseStamped")
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                lat.append((now - stamp) * 1e-6)
            wait = start + i / 200 - time.monotonic()
        pub.publish(time.time_ns(), _signal(period, i / 200))
    time.sleep(0.5)
    out.take(0.1)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=30)
    return np.asarray(lat[200:])  # the first second: discovery and start-up


def rate(model: Path, domain: int, hz: float, seconds: float, period: float) -> tuple[int, int]:
    """(sent, read) of reliable messages at ``hz`` for ``seconds``."""
    from pdmp_cli.io import ros2

    env = _env(domain)
    os.environ.update({k: v for k, v in env.items() if k.startswith(("ROS_", "CYCLONEDDS"))})
    node = [sys.executable, "-m", "pdmp_cli", "follow", str(model), "--ros2-in", "/bench/in",
            "--qos", "reliable", "--stall", "60", "-o", os.devnull]  # fmt: skip
    proc = subprocess.Popen(node, env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    pub = ros2.PosePublisher("/bench/in", frame_id="b", domain=domain)
    end = time.monotonic() + 20
    while pub.matched() == 0 and time.monotonic() < end:
        time.sleep(0.01)
    time.sleep(0.5)
    n = int(hz * seconds)
    start = time.monotonic()
    t0 = time.time_ns()
    for i in range(n):
        wait = start + i / hz - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        pub.publish(t0 + round(i * 1e9 / hz), _signal(period, i / hz))
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    read = int(err.split("read ")[-1].split(" message(s)")[0])
    return n, read


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rates", default="1000,5000")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        model = _model(Path(tmp))
        from pdmp_cli import load_model

        period = load_model(model).period_
        pdmp = [sys.executable, "-m", "pdmp_cli", "follow", str(model), "--ros2-in", "/bench/in",
                "--qos", "reliable", "--stall", "60", "--ros2-out", "/bench/out"]  # fmt: skip
        relay = [sys.executable, "-c", RELAY]
        rows = []
        for name, node, domain in (("relay (baseline)", relay, 201), ("pdmp follow", pdmp, 202)):
            ms = latency(node, domain, args.seconds, period)
            rows.append((name, len(ms), float(np.median(ms)), float(np.percentile(ms, 99))))
        base = rows[0]
        print("| node | messages | latency median (ms) | p99 (ms) | median / baseline |")
        print("|---|---|---|---|---|")
        for name, n, med, p99 in rows:
            print(f"| {name} | {n} | {med:.3f} | {p99:.3f} | {med / base[2]:.2f} |")
        print()
        print("| rate (Hz) | sent | read by pdmp follow | lost |")
        print("|---|---|---|---|")
        for k, hz in enumerate(float(r) for r in args.rates.split(",")):
            sent, read = rate(model, 203 + k, hz, args.seconds, period)
            print(f"| {hz:g} | {sent} | {read} | {sent - read} |")


if __name__ == "__main__":
    main()
