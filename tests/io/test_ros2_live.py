"""Live ROS 2 input: ``pdmp follow --ros2-in`` and ``pdmp fit --ros2-in`` against a real DDS
publisher in another process (``ros2_peer.py``), on the loopback interface only, a domain per
test. A live topic is read by the recording code: its follow is the follow of the same
messages in a file, its fit the fit of the same bag."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cyclonedds", reason="the ros2 extra (cyclonedds) is not installed")

from tests.io.test_ros2 import _domain, _env

ROOT = Path(__file__).resolve().parents[2]
PEER = Path(__file__).with_name("ros2_peer.py")
MODEL = ROOT / "tests" / "data" / "wiping_rmp_v1.json"  # period 2 s


def _pdmp(*args: str) -> list[str]:
    return [sys.executable, "-m", "pdmp_cli", *args]


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> Path:
    """Six cycles of the model at 100 Hz as a ROS 2 MCAP file (PoseStamped on /pdmp/pose)."""
    path = tmp_path_factory.mktemp("ros2") / "src.mcap"
    subprocess.run(_pdmp("generate", str(MODEL), "--cycles", "6", "--rate", "100", "-o",
                         str(path)), check=True, capture_output=True)  # fmt: skip
    return path


def _publisher(source: Path, env: dict, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(PEER), "publish", str(source), "/pdmp/pose", *extra],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def _live(args: list[str], env: dict, publisher: subprocess.Popen, cwd: Path):
    """Run pdmp on a live topic until the publisher is done, then end it with Ctrl-C."""
    run = subprocess.Popen(args, env=env, cwd=cwd, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)  # fmt: skip
    _, err = publisher.communicate(timeout=120)
    assert publisher.returncode == 0, err
    time.sleep(0.5)
    run.send_signal(signal.SIGINT)
    stdout, stderr = run.communicate(timeout=60)
    return run.returncode, stdout, stderr


def test_a_live_topic_is_followed_as_the_same_messages_in_a_file(
    source: Path, tmp_path: Path
) -> None:
    env = _env(_domain(10))
    pub = _publisher(source, env, "--rate", "400", "--reliable")
    code, _, err = _live(
        _pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "--qos", "reliable",
              "--stall", "30", "-o", "live.csv"), env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert "1200 message(s) of /pdmp/pose (geometry_msgs/msg/PoseStamped)" in err
    assert "Ctrl-C: the input ends here" in err
    subprocess.run(_pdmp("follow", str(MODEL), str(source), "-o", "file.csv"), cwd=tmp_path,
                   check=True, capture_output=True)  # fmt: skip
    assert (tmp_path / "live.csv").read_bytes() == (tmp_path / "file.csv").read_bytes()


def test_a_stalled_publisher_brings_the_output_to_rest_unlocked(
    source: Path, tmp_path: Path
) -> None:
    """Four cycles, a 3.5 s silence, the rest: the rows held while silent repeat the last
    sample, are never locked, the played rate slews to rest without a jump in q."""
    env = _env(_domain(11))
    pub = _publisher(source, env, "--rate", "100", "--stall-after", "800", "--stall-s", "3.5")
    code, _, err = _live(_pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "-o",
                               "out.csv"), env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert "no message followed for" in err and "publisher stalled, gone" in err
    assert "messages followed again, after" in err
    d = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    t, freq, q, locked = d[:, 0], d[:, 2], d[:, 3:7], d[:, 10]
    held = int(err.split(" row(s) held while stalled")[0].rsplit(", ", 1)[1])
    assert held > 50 and len(d) == 1200 + held and "dropped" not in err
    # The silence: rows after the 800th message's time, before the 801st's.
    gap = (t > t[799] + 1e-9) & (t < t[799] + 3.4)
    assert gap.sum() >= 50
    assert not locked[gap].any()
    assert locked[:800].any()  # it was locked before: the stall is what unlocked it
    assert freq[gap][-1] < 0.05 * freq[799]
    # q continuous throughout: steps no larger than the model's speed allows.
    steps = 2 * np.arccos(np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=1)), 0, 1))
    speed = steps / np.diff(t)
    assert speed.max() < 4.5 * 1.2 * np.nanmax(np.linalg.norm(d[:800, 7:10], axis=1))


def test_bad_messages_are_named_counted_and_skipped(source: Path, tmp_path: Path) -> None:
    env = _env(_domain(12))
    pub = _publisher(source, env, "--rate", "400", "--reliable", "--zero-every", "100")
    code, _, err = _live(_pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "--qos",
                               "reliable", "--stall", "30", "-o", "out.csv"),
                         env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert "/pdmp/pose: message 100: a quaternion norm of 0" in err and "skipped" in err
    assert "12 bad row(s) dropped" in err
    assert len(np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)) == 1188


def test_follow_publishes_each_row_stamped_with_its_input(source: Path, tmp_path: Path) -> None:
    env = _env(_domain(13))
    listener = subprocess.Popen(
        [sys.executable, str(PEER), "subscribe", "/pdmp/target", "--count", "1200"],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert listener.stdout.readline().strip() == "ready"
    pub = _publisher(source, env, "--rate", "400", "--reliable")
    code, stdout, err = _live(
        _pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "--qos", "reliable", "--stall",
              "30", "--ros2-out", "/pdmp/target", "--lead", "0.1", "--frame-id", "base"),
        env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert stdout == ""  # the CSV goes to -o only, when --ros2-out publishes
    assert "published 1200 geometry_msgs/msg/PoseStamped on /pdmp/target" in err
    got = [json.loads(line) for line in listener.communicate(timeout=60)[0].splitlines()]
    assert len(got) == 1200 and {g["frame"] for g in got} == {"base"}
    from pdmp_cli.io.recordings import open_recording

    with open_recording(source, "src") as rec:
        stamps = rec.stream("/pdmp/pose").header_ns
    assert [g["stamp_ns"] for g in got] == (stamps + 100_000_000).tolist()
    assert all(abs(np.linalg.norm(g["q"]) - 1) < 1e-9 for g in got)


def test_a_model_fitted_live_is_the_model_of_the_same_bag(source: Path, tmp_path: Path) -> None:
    env = _env(_domain(14))
    pub = _publisher(source, env, "--rate", "1000", "--reliable")
    code, _, err = _live(
        _pdmp("fit", "--ros2-in", "/pdmp/pose", "--qos", "reliable", "--record", "heard.mcap",
              "-o", "live.json"), env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert "recorded 1200 message(s) of /pdmp/pose" in err
    subprocess.run(_pdmp("fit", str(source), "-o", "bag.json"), cwd=tmp_path, check=True,
                   capture_output=True)  # fmt: skip
    live = json.loads((tmp_path / "live.json").read_text())
    bag = json.loads((tmp_path / "bag.json").read_text())
    heard, read = live.pop("provenance"), bag.pop("provenance")
    assert live == bag  # the model, to the last digit
    assert heard["input"] == "heard.mcap" and heard["samples"] == read["samples"] == 1200
    inspect = subprocess.run(_pdmp("inspect", "heard.mcap", "--json"), cwd=tmp_path,
                             capture_output=True, text=True, check=True)  # fmt: skip
    assert json.loads(inspect.stdout)["topics"][0]["count"] == 1200


def test_sigterm_ends_the_input_and_leaves_the_output_whole(source: Path, tmp_path: Path) -> None:
    env = _env(_domain(15))
    pub = _publisher(source, env, "--rate", "100", "--reliable")  # matched by best effort
    run = subprocess.Popen(
        _pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "-o", "out.csv"),
        env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(4.0)  # some messages, not all
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=60)
    pub.kill()
    assert run.returncode == 0, err
    assert "SIGTERM: the input ends here" in err
    d = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    rows = int(err.split("followed ")[1].split(" row(s)")[0])
    assert 0 < len(d) == rows < 1200


def test_the_publisher_announces_its_type_hash() -> None:
    """Discovery shows pdmp's writer with ``typehash=RIHS01_...;`` in its user data, as the
    Cyclone RMW of ROS 2 Iron and later writes it."""
    from cyclonedds.core import Policy
    from rosbags.typesys import Stores, get_typestore

    env = _env(_domain(16))
    script = (
        "import time; from pdmp_cli.io import ros2\n"
        "p = ros2.PosePublisher('/hashed', frame_id='w'); print('up', flush=True); "
        "time.sleep(6)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert proc.stdout.readline().strip() == "up"
        code = (
            "import json\nfrom pdmp_cli.io.ros2_topic import _endpoints\n"
            "from cyclonedds.core import Policy\n"
            "for e in _endpoints(None, 5, lambda e: e.topic_name == 'rt/hashed'):\n"
            "    if e.topic_name == 'rt/hashed':\n"
            "        print(e.qos[Policy.Userdata].data.decode()); break\n"
        )
        res = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT,
                             capture_output=True, text=True, timeout=30)  # fmt: skip
    finally:
        proc.kill()
    del Policy
    hash_ = get_typestore(Stores.ROS2_HUMBLE).hash_rihs01("geometry_msgs/msg/PoseStamped")
    assert res.stdout.strip() == f"typehash={hash_};", res.stderr


@pytest.mark.parametrize(
    ("args", "hint"),
    [
        (["follow", str(MODEL), "--qos", "reliable"], "--qos"),
        (["follow", str(MODEL), "x.csv", "--ros2-in", "/a"], "--ros2-in"),
        (["follow", str(MODEL), "--ros2-in", "/a", "--realtime"], "--realtime"),
        (["follow", str(MODEL), "--ros2-in", "/a", "--start", "1"], "--start"),
        (["follow", str(MODEL), "--stall", "1"], "--stall"),
        (["follow", "--learn", "--ros2-in", "/a", "--stall", "1"], "--stall"),
        (["follow", str(MODEL), "--learn", "--ros2-in", "/a"], "MODEL"),
        (["follow", str(MODEL), "--ros2-in", "/a", "--ros2-out", "a"], "--ros2-out"),
        (["follow", str(MODEL), "--ros2-in", "/a", "--msg-type", "geometry_msgs/msg/PoseStamped",
          "--frame", "x"], "--msg-type"),
        (["follow", str(MODEL), "--depth", "1000"], "--depth"),
        (["follow", str(MODEL), "x.csv", "--domain", "3"], "--domain"),
        (["follow", str(MODEL), "x.csv", "--frame-id", "f"], "--frame-id"),
        (["follow", str(MODEL), "--ros2-in", "bad topic"], "--ros2-in"),
        (["fit", "--duration", "3"], "--duration"),
        (["fit", "--ros2-in", "/a", "--record", "x.bag"], "--record"),
        (["fit", "x.csv", "--ros2-in", "/a"], "--ros2-in"),
        (["fit"], "DEMO"),
        (["follow", str(MODEL), "--ros2-in", "/a", "--drop-invalid"], "--drop-invalid"),
        (["inspect", "x.mcap", "--domain", "3"], "--domain"),
        (["inspect", "--ros2", "--columns", "t,w,x,y,z"], "--columns"),
    ],
    ids=["qos-alone", "input-and-topic", "realtime", "start", "stall-alone", "stall-learn",
         "learn-model", "in-is-out", "frame-not-tf", "depth-alone", "domain-alone",
         "frame-id-alone", "bad-topic",
         "duration-alone", "record-not-mcap", "demo-and-topic", "nothing", "drop-invalid",
         "inspect-file-domain", "inspect-ros2-columns"],
)  # fmt: skip
def test_misuse_is_a_usage_error(tmp_path: Path, args: list[str], hint: str) -> None:
    res = subprocess.run(_pdmp(*args), cwd=tmp_path, capture_output=True, text=True,
                         env=_env(_domain(17)), timeout=60)  # fmt: skip
    assert res.returncode == 2, res.stderr
    assert hint in res.stderr and res.stderr.count("\n") == 1


def test_a_truncated_message_is_named_not_decoded() -> None:
    """The decoder a live topic uses says what is wrong with a message it cannot read."""
    from rosbags.typesys import Stores, get_typestore

    from pdmp_cli.io.messages import Pose, decode_poses

    store = get_typestore(Stores.ROS2_HUMBLE)
    msgtype = "geometry_msgs/msg/PoseStamped"
    cls = store.types
    msg = cls[msgtype](
        header=cls["std_msgs/msg/Header"](
            stamp=cls["builtin_interfaces/msg/Time"](sec=3, nanosec=5), frame_id="map"
        ),
        pose=cls["geometry_msgs/msg/Pose"](
            position=cls["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0),
            orientation=cls["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.6, w=0.8),
        ),
    )
    good = bytes(store.serialize_cdr(msg, msgtype))
    got = decode_poses(msgtype, [good, good[:30]], lambda d: store.deserialize_cdr(d, msgtype))
    assert got[0] == Pose(3_000_000_005, (0.8, 0.0, 0.0, 0.6), (1.0, 2.0, 3.0), "map")
    assert isinstance(got[1], str) and "cannot decode" in got[1]
    imu = "sensor_msgs/msg/Imu"
    fields = {f: getattr(msg, f) for f in ("header",)}
    zero3 = cls["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    no_orientation = cls[imu](
        **fields, orientation=msg.pose.orientation, orientation_covariance=np.r_[-1.0, [0.0] * 8],
        angular_velocity=zero3, angular_velocity_covariance=np.zeros(9),
        linear_acceleration=zero3, linear_acceleration_covariance=np.zeros(9),
    )  # fmt: skip
    data = bytes(store.serialize_cdr(no_orientation, imu))
    (got,) = decode_poses(imu, [data], lambda d: store.deserialize_cdr(d, imu))
    assert got == "an Imu without orientation (zero, or orientation_covariance[0] = -1)"


def test_inspect_lists_the_live_topics_and_a_stopped_run_says_what_was_published(
    tmp_path: Path,
) -> None:
    env = _env(_domain(18))
    gen = subprocess.Popen(
        _pdmp("generate", str(MODEL), "--cycles", "20", "--ros2-out", "/pdmp/target"),
        env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        res = subprocess.run(_pdmp("inspect", "--ros2", "--wait", "3", "--json"), env=env,
                             cwd=tmp_path, capture_output=True, text=True, timeout=60)  # fmt: skip
        assert res.returncode == 0, res.stderr
        assert json.loads(res.stdout)["topics"] == [
            {"topic": "/pdmp/target", "type": "geometry_msgs/msg/PoseStamped", "publishers": 1,
             "reliable": True, "orientation": True}
        ]  # fmt: skip
        table = subprocess.run(
            _pdmp("inspect", "--ros2", "--wait", "2"),
            env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        assert "/pdmp/target  geometry_msgs/msg/PoseStamped  1" in table.stdout
        time.sleep(1.0)
    finally:
        gen.send_signal(signal.SIGTERM)
        _, err = gen.communicate(timeout=30)
    assert gen.returncode == 128 + signal.SIGTERM
    assert "stopped by SIGTERM;" in err and "message(s) had been published" in err
    assert "no output written" not in err


def test_a_bad_message_before_a_silence_is_never_what_is_held(source: Path, tmp_path: Path) -> None:
    """The 800th message has a zero quaternion and a silence follows: it is named and
    skipped, and the rows held through the silence repeat the 799th."""
    env = _env(_domain(19))
    pub = _publisher(source, env, "--rate", "200", "--zero-every", "800", "--stall-after",
                     "800", "--stall-s", "1.0")  # fmt: skip
    code, _, err = _live(_pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "-o",
                               "out.csv"), env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert "message 800: a quaternion norm of 0" in err
    d = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    assert len(d) > 1199 and np.allclose(np.linalg.norm(d[:, 3:7], axis=1), 1.0)


def test_stamps_that_go_back_are_named_and_the_output_comes_to_rest(
    source: Path, tmp_path: Path
) -> None:
    """A publisher restarted with its clock 60 s back: its messages are not followed (named
    once), the output goes on as held rows, at rest and never locked."""
    env = _env(_domain(20))
    pub = _publisher(source, env, "--rate", "200", "--shift-after", "800", "--shift-s", "-60")
    code, _, err = _live(_pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "-o",
                               "out.csv"), env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert "message 801 is stamped 59.99 s before the rows already followed" in err
    d = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    after = d[:, 0] > d[799, 0]
    assert after.sum() > 20 and not d[after, 10].any()
    assert d[-1, 2] < 0.05 * d[799, 2]  # come to rest


def test_a_burst_beyond_the_depth_is_counted_as_lost(source: Path, tmp_path: Path) -> None:
    env = _env(_domain(21))
    pub = _publisher(source, env, "--rate", "1e9")  # all at once, best effort
    args = ["--ros2-in", "/pdmp/pose", "--depth", "50", "--stall", "30", "-o", "out.csv"]
    code, _, err = _live(_pdmp("follow", str(MODEL), *args), env, pub, tmp_path)
    assert code == 0, err
    read = int(err.split("read ")[1].split(" message(s)")[0])
    lost = int(err.split(" lost in transport")[0].rsplit(", ", 1)[1])
    assert read < 1200 and read + lost == 1200


def test_a_type_other_than_the_publishers_is_refused(source: Path, tmp_path: Path) -> None:
    env = _env(_domain(22))
    pub = _publisher(source, env, "--rate", "100")
    try:
        res = subprocess.run(
            _pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "--msg-type",
                  "sensor_msgs/msg/Imu", "-o", "out.csv"),
            env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60,
        )  # fmt: skip
    finally:
        pub.kill()
    assert res.returncode == 3, res.stderr
    assert "its publishers send geometry_msgs/msg/PoseStamped, not sensor_msgs/msg/Imu" in (
        res.stderr
    )
    assert not (tmp_path / "out.csv").exists()


def test_a_tf_frame_is_followed_as_the_same_frame_in_a_bag(source: Path, tmp_path: Path) -> None:
    """TF: the transforms ``base -> tool`` of a tf2_msgs/msg/TFMessage topic (another edge in
    every message too), live with --frame, as from the rosbag2 file they are published from."""
    from pdmp_cli.io.bagwriter import Series, write_recording
    from pdmp_cli.io.recordings import open_recording

    with open_recording(source, "src") as rec:
        stream = rec.stream("/pdmp/pose")
    n = len(stream.header_ns)
    edges = [
        Series("/tf", "tf2_msgs/msg/TFMessage", stream.header_ns, stream.q_wxyz,
               np.zeros((n, 3)), frame_id="base", child_frame_id="tool"),
        Series("/tf", "tf2_msgs/msg/TFMessage", stream.header_ns, np.tile([1.0, 0, 0, 0], (n, 1)),
               np.zeros((n, 3)), frame_id="world", child_frame_id="base"),
    ]  # fmt: skip
    bag = write_recording(tmp_path / "tf", "mcap", edges)
    env = _env(_domain(23))
    pub = subprocess.Popen(
        [sys.executable, str(PEER), "publish", str(bag), "/tf", "--rate", "400", "--reliable"],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    code, _, err = _live(
        _pdmp("follow", str(MODEL), "--ros2-in", "/tf", "--frame", "tool", "--qos", "reliable",
              "--stall", "30", "-o", "live.csv"), env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert "frame base->tool" in err
    subprocess.run(_pdmp("follow", str(MODEL), str(bag), "--topic", "/tf", "--frame", "tool",
                         "--parent", "base", "-o", "file.csv"),
                   cwd=tmp_path, check=True, capture_output=True)  # fmt: skip
    live = (tmp_path / "live.csv").read_bytes()
    assert live.count(b"\n") > 1000 and live == (tmp_path / "file.csv").read_bytes()


@pytest.mark.parametrize(
    ("extra", "sent"),
    [(["--rate", "100", "--batch", "10"], 1200), (["--rate", "10", "--count", "60"], 60)],
    ids=["ten-at-once-every-0.1s", "stamps-10ms-apart-sent-every-0.1s"],
)
def test_a_publisher_with_its_own_pace_is_followed_whole(
    source: Path, tmp_path: Path, extra: list[str], sent: int
) -> None:
    """Messages that arrive late but in order (in bursts; from a simulation slower than real
    time) are followed, every one, at the default stall rule: the pace is the publisher's
    arrivals and stamps, not a fixed rate."""
    env = _env(_domain(24 if sent == 1200 else 25))
    pub = _publisher(source, env, *extra)
    code, _, err = _live(_pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "-o",
                               "out.csv"), env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert f"read {sent} message(s)" in err
    assert "bad row" not in err and "not after" not in err and "stamped" not in err


def test_one_stamp_ahead_of_its_arrival_is_skipped_not_followed(
    source: Path, tmp_path: Path
) -> None:
    """Message 501 stamped 30 s ahead (within a minute, so not a gap by the stamps alone): its
    arrival says it is wrong; the next message confirms it; every other message is followed."""
    env = _env(_domain(26))
    pub = _publisher(source, env, "--rate", "400", "--reliable", "--glitch-at", "500",
                     "--glitch-s", "30")  # fmt: skip
    code, _, err = _live(_pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "--qos",
                               "reliable", "-o", "out.csv"), env, pub, tmp_path)  # fmt: skip
    assert code == 0, err
    assert "message 501: its stamp jumps ahead of its arrival and the next, message 502" in err
    assert "1 bad row(s) dropped" in err
    d = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    assert np.diff(d[:, 0]).max() < 0.5  # no row at the glitch's time, no gap


def test_a_reliable_burst_beyond_the_depth_is_waited_for_not_lost(
    source: Path, tmp_path: Path
) -> None:
    env = _env(_domain(27))
    pub = _publisher(source, env, "--rate", "1e9", "--reliable")
    args = ["--ros2-in", "/pdmp/pose", "--qos", "reliable", "--depth", "5", "--stall", "30"]
    code, _, err = _live(_pdmp("follow", str(MODEL), *args, "-o", "out.csv"), env, pub, tmp_path)
    assert code == 0, err
    assert "read 1200 message(s)" in err and "lost" not in err


def test_a_second_sigterm_stops_a_follow_whose_output_is_blocked(
    source: Path, tmp_path: Path
) -> None:
    env = _env(_domain(28))
    pub = _publisher(source, env, "--rate", "1e9", "--reliable")
    run = subprocess.Popen(  # stdout never read: the pipe fills and the write blocks
        _pdmp("follow", str(MODEL), "--ros2-in", "/pdmp/pose", "--qos", "reliable"),
        env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    pub.communicate(timeout=60)
    run.send_signal(signal.SIGTERM)
    time.sleep(1.0)
    assert run.poll() is None  # the first asks the input to end; the write still blocks
    run.send_signal(signal.SIGTERM)
    try:
        run.wait(timeout=20)
    finally:
        run.kill()
    assert run.returncode == 128 + signal.SIGTERM
    assert b"stopped by SIGTERM" in run.stderr.read()


def test_a_failed_live_fit_keeps_what_was_heard(source: Path, tmp_path: Path) -> None:
    env = _env(_domain(29))
    pub = _publisher(source, env, "--rate", "100", "--reliable")
    res = subprocess.run(
        _pdmp("fit", "--ros2-in", "/pdmp/pose", "--duration", "0.3", "-o", "m.json"),
        env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    pub.kill()
    assert res.returncode == 3, res.stderr
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("pdmp: error: ROS 2 topic /pdmp/pose: ")
    kept = line.split("what was heard is kept: pdmp fit ")[1].split(" --topic")[0]
    assert Path(kept).is_file() and not (tmp_path / "m.json").exists()
    Path(kept).unlink()
