"""Live ROS 2 through Cyclone DDS: the message types derived from rosbags' typestore carry
rosbags' CDR bytes, and ``pdmp generate --ros2-out`` publishes a rollout that a real DDS
subscriber in another process receives whole. Every participant runs on the loopback
interface only (``loopback_config``: ``lo``, no multicast, 127.0.0.1 the one peer), in a domain
of its own per test."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.io import ros2
from pdmp_cli.io.rostext import KNOWN_TYPES

ROOT = Path(__file__).resolve().parents[2]
SIX = KNOWN_TYPES  # the stamped orientation types pdmp reads


def _env(domain: int) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "CYCLONEDDS"))}
    env.update(CYCLONEDDS_URI=ros2.loopback_config(), ROS_LOCALHOST_ONLY="1")
    env["ROS_DOMAIN_ID"] = str(domain)
    return env


def _domain(k: int) -> int:
    return 1 + (os.getpid() * 7 + k) % 200  # runs in parallel never share a domain


def _filled(store, msgtype: str, rng: np.random.Generator):
    """A rosbags message of ``msgtype`` with every field set (numbers random, strings named)."""
    from rosbags.typesys.store import Nodetype

    _, fields = store.fielddefs[msgtype]
    values = {}
    for name, (kind, arg) in fields:
        if kind == Nodetype.NAME:
            values[name] = _filled(store, arg, rng)
        elif kind == Nodetype.BASE:
            base = arg[0]
            values[name] = (
                f"{name}_frame"
                if base == "string"
                else float(rng.normal())
                if base.startswith("float")
                else int(rng.integers(0, 100))
            )
        else:
            (inner_kind, inner), size = arg
            assert inner_kind == Nodetype.BASE and inner[0] == "float64"
            values[name] = rng.normal(size=size or 3)
    return store.types[msgtype](**values)


def _as_idl(message, msgtype: str, store):
    """The DDS value of a rosbags message, field by field."""
    from rosbags.typesys.store import Nodetype

    _, fields = store.fielddefs[msgtype]
    out = {}
    for name, (kind, arg) in fields:
        value = getattr(message, name)
        if kind == Nodetype.NAME:
            out[name] = _as_idl(value, arg, store)
        elif kind == Nodetype.BASE:
            out[name] = value
        else:
            out[name] = [float(v) for v in value]
    return ros2.idl_type(msgtype)(**out)


@pytest.mark.parametrize("msgtype", SIX)
def test_each_type_carries_rosbags_cdr_bytes(msgtype: str) -> None:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    message = _filled(store, msgtype, np.random.default_rng(len(msgtype)))
    ours = bytes(_as_idl(message, msgtype, store).serialize())
    assert ours == bytes(store.serialize_cdr(message, msgtype))
    name = msgtype.split("/")
    assert ros2.idl_type(msgtype).__idl_typename__ == f"{name[0]}::{name[1]}::dds_::{name[2]}_"


SUBSCRIBER = """
import json, sys, time
from pdmp_cli.io import ros2
ros2.require()
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from rosbags.typesys import Stores, get_typestore
store = get_typestore(Stores.ROS2_HUMBLE)
dp = DomainParticipant(int(sys.argv[1]))
topic = Topic(dp, "rt/pdmp/target", ros2.idl_type("geometry_msgs/msg/PoseStamped"))
qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10000))
reader = DataReader(dp, topic, qos=qos)
print("ready", flush=True)
got, end = [], time.time() + 20
while time.time() < end and len(got) < int(sys.argv[2]):
    for sample in reader.take(N=1000):
        m = store.deserialize_cdr(bytes(sample.serialize()), "geometry_msgs/msg/PoseStamped")
        o, s = m.pose.orientation, m.header.stamp
        got.append([s.sec * 10**9 + s.nanosec, o.w, o.x, o.y, o.z, m.pose.position.x,
                    m.header.frame_id])
    time.sleep(0.005)
print(json.dumps(got), flush=True)
"""


def test_generate_publishes_the_rollout_a_subscriber_receives(tmp_path: Path) -> None:
    domain = _domain(1)
    env = _env(domain)
    model = tmp_path / "m.json"
    subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "fit", str(ROOT / "sample_data" / "wiping.bag"),
         "--topic", "/ee_pose", "-o", str(model)],
        check=True, capture_output=True, env=env,
    )  # fmt: skip
    args = ["--duration", "0.5", "--rate", "200", "--stamp-start", "1700000000"]
    reference = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "generate", str(model), *args],
        check=True, capture_output=True, env=env,
    ).stdout.decode().splitlines()  # fmt: skip
    rows = np.array([[float(v) for v in line.split(",")] for line in reference[1:]])
    sub = subprocess.Popen(
        [sys.executable, "-c", SUBSCRIBER, str(domain), str(len(rows))],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=ROOT,
    )  # fmt: skip
    try:
        assert sub.stdout is not None and sub.stdout.readline().strip() == b"ready"
        started = time.monotonic()
        res = subprocess.run(
            [sys.executable, "-m", "pdmp_cli", "generate", str(model), *args,
             "--ros2-out", "/pdmp/target", "--frame-id", "tool"],
            capture_output=True, env=env, timeout=60,
        )  # fmt: skip
        elapsed = time.monotonic() - started
        out, err = sub.communicate(timeout=30)
    finally:
        sub.kill()
    assert res.returncode == 0, res.stderr
    assert res.stdout == b""  # published, not written
    assert b"published 100 geometry_msgs/msg/PoseStamped on /pdmp/target" in res.stderr
    assert b"to 1 subscriber(s)" in res.stderr
    assert elapsed > 0.45  # paced at 200 Hz, not sent at once
    got = json.loads(out.decode().splitlines()[-1])
    assert len(got) == len(rows) == 100, err.decode()
    stamps = np.array([g[0] for g in got], dtype=np.int64)
    np.testing.assert_array_equal(stamps, 1_700_000_000 * 10**9 + np.arange(100) * 5_000_000)
    q = np.array([g[1:5] for g in got])
    np.testing.assert_allclose(q, rows[:, 1:5], atol=1e-9)  # the CSV's 9 digits against doubles
    assert {g[6] for g in got} == {"tool"}
    np.testing.assert_allclose([g[5] for g in got], rows[:, 8], atol=1e-9)  # x of the pose


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["generate", "{model}", "--ros2-out", "/x"], "--ros2-out"),
        (["follow", "{model}", "--ros2-in", "/x"], "--ros2-in"),
        (["follow", "{model}", "demo.csv", "--ros2-out", "/x"], "--ros2-out"),
        (["fit", "--ros2-in", "/x"], "--ros2-in"),
        (["inspect", "--ros2"], "--ros2"),
    ],
    ids=["generate", "follow-in", "follow-out", "fit", "inspect"],
)
def test_without_the_extra_the_option_names_it(tmp_path: Path, args: list[str], flag: str) -> None:
    block = (
        "import sys\n"
        "class _No:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'cyclonedds' or name.startswith('cyclonedds.'):\n"
        "            raise ImportError(name)\n"
        "sys.meta_path.insert(0, _No())\n"
        "from pdmp_cli.cli.app import main\n"
        "sys.argv = ['pdmp', *sys.argv[1:]]\n"
        "main()\n"
    )
    model = ROOT / "tests" / "data" / "wiping_rmp_v1.json"
    (tmp_path / "demo.csv").write_text(
        "t,qw,qx,qy,qz\n" + "".join(f"{k * 0.01},1,0,0,0\n" for k in range(50))
    )
    args = [a.format(model=model) for a in args]
    res = subprocess.run(
        [sys.executable, "-c", block, *args],
        capture_output=True, env=_env(_domain(2)), cwd=tmp_path, timeout=60,
    )  # fmt: skip
    assert res.returncode == 2
    assert res.stderr.decode().splitlines() == [
        f"pdmp: error: Invalid value for {flag}: live ROS 2 needs Eclipse Cyclone DDS: "
        f"pip install 'pdmp[ros2]' (or pip install cyclonedds) (see 'pdmp {args[0]} --help')"
    ]


@pytest.mark.parametrize(
    ("args", "hint"),
    [
        (["--ros2-out", "/bad topic"], "--ros2-out"),
        (["--ros2-out", "/x", "-o", "g.csv"], "--ros2-out"),
        (["--ros2-out", "/x", "--realtime"], "--realtime"),
        (["--ros2-out", "/x", "--domain", "300"], "--domain"),
        (["--domain", "3"], "--domain"),
    ],
)
def test_misuse_is_a_usage_error(tmp_path: Path, args: list[str], hint: str) -> None:
    model = ROOT / "tests" / "data" / "wiping_rmp_v1.json"
    res = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "generate", str(model), *args],
        capture_output=True, env=_env(_domain(3)), cwd=tmp_path,
    )  # fmt: skip
    assert res.returncode == 2, res.stderr
    assert b"Invalid value for" in res.stderr and hint.encode() in res.stderr
    assert res.stderr.count(b"\n") == 1 and not (tmp_path / "g.csv").exists()


def test_an_spd_model_is_not_published(tmp_path: Path) -> None:
    model = tmp_path / "k.json"
    subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "fit", str(ROOT / "sample_data" / "stiffness.csv"),
         "--method", "spd", "-o", str(model)],
        check=True, capture_output=True,
    )  # fmt: skip
    res = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "generate", str(model), "--ros2-out", "/x"],
        capture_output=True, env=_env(_domain(4)),
    )  # fmt: skip
    assert res.returncode == 2 and b"--ros2-out: does not apply to an SPD model" in res.stderr


def test_the_loopback_configuration_keeps_packets_on_this_machine() -> None:
    config = ros2.loopback_config()
    assert '<NetworkInterface name="lo"/>' in config
    assert "<AllowMulticast>false</AllowMulticast>" in config
    assert '<Peer Address="127.0.0.1"/>' in config
