"""``ros2 topic echo --csv`` rows: real messages built with rosbags' typestore,
flattened here by rosidl_runtime_py's ``message_to_csv`` rule, read back by pdmp."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.errors import InputError
from pdmp_cli.io import rostext
from pdmp_cli.io.tabular import read_samples

PDMP = [sys.executable, "-m", "pdmp_cli"]
N = 400
STAMP0 = 1_700_000_000_123_456_789
STAMPS = STAMP0 + np.arange(N, dtype=np.int64) * 5_000_000 + (np.arange(N) % 7)  # odd ns too
MOTION = synthetic.shaking(period_s=0.5)
Q = MOTION.q_wxyz((STAMPS - STAMPS[0]) * 1e-9)
P = np.column_stack([np.sin(np.arange(N) / 9), np.cos(np.arange(N) / 9), np.full(N, 0.25)])


def message_to_csv(msg) -> str:
    """rosidl_runtime_py.convert.message_to_csv: fields in definition order, nested messages
    depth-first, arrays element by element, numbers as str(), strings unquoted."""

    def to_string(value) -> str:
        if isinstance(value, (list, tuple, np.ndarray)):
            return ",".join(to_string(v) for v in value)
        if isinstance(value, (bool, bytes, float, int, str, np.number)):
            return str(value)
        return message_to_csv(value)

    names = [f for f in msg.__dataclass_fields__ if not f.startswith("__")]
    return ",".join(to_string(getattr(msg, f)) for f in names)


def _store():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def build(msgtype: str, i: int, frame: str = "map"):
    """Message ``i`` of ``msgtype`` with stamp ``STAMPS[i]``, orientation ``Q[i]``, position
    ``P[i]`` and non-zero covariances (so a misplaced column shows)."""
    t = _store().types
    ns = int(STAMPS[i])
    header = t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame
    )
    w, x, y, z = (float(v) for v in Q[i])
    quat = t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)
    point = t["geometry_msgs/msg/Point"](x=P[i, 0], y=P[i, 1], z=P[i, 2])
    vec = t["geometry_msgs/msg/Vector3"]
    pose = t["geometry_msgs/msg/Pose"](position=point, orientation=quat)
    cov9 = np.arange(9, dtype=float) + 0.5
    cov36 = np.arange(36, dtype=float) + 0.25
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return t[msgtype](header=header, pose=pose)
    if msgtype == "geometry_msgs/msg/PoseWithCovarianceStamped":
        pwc = t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov36)
        return t[msgtype](header=header, pose=pwc)
    if msgtype == "geometry_msgs/msg/QuaternionStamped":
        return t[msgtype](header=header, quaternion=quat)
    if msgtype == "geometry_msgs/msg/TransformStamped":
        tr = t["geometry_msgs/msg/Transform"](
            translation=vec(x=P[i, 0], y=P[i, 1], z=P[i, 2]), rotation=quat
        )
        return t[msgtype](header=header, child_frame_id="tool", transform=tr)
    if msgtype == "sensor_msgs/msg/Imu":
        return t[msgtype](
            header=header,
            orientation=quat,
            orientation_covariance=cov9,
            angular_velocity=vec(x=0.1, y=-0.2, z=0.3),
            angular_velocity_covariance=cov9,
            linear_acceleration=vec(x=0.0, y=0.0, z=9.81),
            linear_acceleration_covariance=cov9,
        )
    if msgtype == "nav_msgs/msg/Odometry":
        pwc = t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov36)
        twc = t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](
                linear=vec(x=1.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.5)
            ),
            covariance=cov36,
        )
        return t[msgtype](header=header, child_frame_id="base", pose=pwc, twist=twc)
    raise ValueError(msgtype)


def rows(msgtype: str, frame: str = "map") -> list[str]:
    return [message_to_csv(build(msgtype, i, frame)) for i in range(N)]


HAS_POSITION = {
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/TransformStamped",
    "nav_msgs/msg/Odometry",
}


@pytest.mark.parametrize("msgtype", rostext.KNOWN_TYPES)
def test_each_type_round_trips_exactly(tmp_path: Path, msgtype: str) -> None:
    path = tmp_path / "echo.csv"
    path.write_text("\n".join(rows(msgtype)) + "\n")
    ros1 = msgtype.replace("/msg/", "/")
    for given in (msgtype, ros1):
        raw = read_samples(str(path), msg_type=given)
        np.testing.assert_array_equal(raw.t, STAMPS)  # int64 ns, exact
        np.testing.assert_allclose(raw.q_wxyz, Q, rtol=0, atol=1e-12)
        if msgtype in HAS_POSITION:
            np.testing.assert_allclose(raw.p_xyz, P, rtol=0, atol=1e-12)
        else:
            assert raw.p_xyz is None
        assert raw.notes == ()
    # To the canonical CSV: times in seconds from the first stamp to the nanosecond.
    res = subprocess.run(
        [*PDMP, "ingest", str(path), "--msg-type", msgtype, "-o", str(tmp_path / "c.csv")],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    table = np.loadtxt(tmp_path / "c.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(np.round(table[:, 0] * 1e9).astype(np.int64), STAMPS - STAMPS[0])
    sign = np.sign(np.sum(table[:, 1:5] * Q, axis=1))[:, None]
    np.testing.assert_allclose(table[:, 1:5] * sign, Q, rtol=0, atol=1e-12)
    # Without --msg-type the one layout that fits is found, and a note says so.
    raw = read_samples(str(path))
    np.testing.assert_array_equal(raw.t, STAMPS)
    (note,) = raw.notes
    assert f"CSV output of ros2 topic echo, {msgtype}" in note and "msg_type" in note


def test_layouts_come_from_the_type_definitions() -> None:
    pose = rostext.echo_layout("geometry_msgs/msg/PoseStamped")
    assert pose.fields == (
        "header.stamp.sec",
        "header.stamp.nanosec",
        "header.frame_id",
        "pose.position.x",
        "pose.position.y",
        "pose.position.z",
        "pose.orientation.x",
        "pose.orientation.y",
        "pose.orientation.z",
        "pose.orientation.w",
    )
    imu = rostext.echo_layout("sensor_msgs/Imu")
    assert len(imu.fields) == 40 and imu.fields[7] == "orientation_covariance[0]"
    assert len(rostext.echo_layout("nav_msgs/msg/Odometry").fields) == 89


def test_tf_and_unknown_types_are_refused() -> None:
    with pytest.raises(InputError, match=r"variable-length field \(transforms\).*ros2 bag record"):
        rostext.echo_layout("tf2_msgs/msg/TFMessage")
    with pytest.raises(InputError, match="not a message type of ROS 2's definitions"):
        rostext.echo_layout("my_msgs/msg/Nope")
    with pytest.raises(InputError, match="carries no orientation"):
        rostext.echo_layout("sensor_msgs/msg/NavSatFix")


def test_a_frame_id_with_a_comma_is_refused_by_line(tmp_path: Path) -> None:
    lines = rows("geometry_msgs/msg/PoseStamped")
    lines[5] = message_to_csv(build("geometry_msgs/msg/PoseStamped", 5, frame="map,odom"))
    path = tmp_path / "echo.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        InputError, match="line 6 has 11 fields; a geometry_msgs/msg/PoseStamped row has 10"
    ):
        read_samples(str(path), msg_type="geometry_msgs/msg/PoseStamped")


def _feed(args: list[str], lines: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """Run pdmp with ``lines`` written into a real pipe one row at a time."""
    proc = subprocess.Popen(
        [*PDMP, *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=cwd,
    )
    assert proc.stdin is not None
    for k, line in enumerate(lines):
        proc.stdin.write((line + "\n").encode())
        proc.stdin.flush()
        if k % 100 == 0:
            time.sleep(0.01)  # let the reader see a partial stream
    out, err = proc.communicate(timeout=300)  # closes stdin: the end of the stream
    return subprocess.CompletedProcess(args, proc.returncode, out, err)


@pytest.mark.parametrize("msgtype", ["geometry_msgs/msg/PoseStamped", "sensor_msgs/msg/Imu"])
def test_a_live_pipe_fits_online_and_ingests(tmp_path: Path, msgtype: str) -> None:
    """The fit --help example: ros2 topic echo --csv /ee_pose | pdmp fit - --online ..."""
    lines = rows(msgtype)
    res = _feed(
        ["fit", "-", "--online", "--msg-type", msgtype, "--period", "0.5", "-o", "m.json"],
        lines,
        tmp_path,
    )
    assert res.returncode == 0, res.stderr.decode()
    model = json.loads((tmp_path / "m.json").read_text())
    assert model["state"]["period"] == 0.5
    assert model["diagnostics"]["train_max_error_rad"] < 1e-3
    res = _feed(["ingest", "-", "--msg-type", msgtype, "-o", "c.csv"], lines, tmp_path)
    assert res.returncode == 0, res.stderr.decode()
    table = np.loadtxt(tmp_path / "c.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, 0], (STAMPS - STAMPS[0]) * 1e-9, rtol=0, atol=1e-9)
    sign = np.sign(np.sum(table[:, 1:5] * Q, axis=1))[:, None]
    np.testing.assert_allclose(table[:, 1:5] * sign, Q, rtol=0, atol=1e-12)
    # Detected without --msg-type, with the note.
    res = _feed(["fit", "-", "--online", "--period", "0.5", "-o", "n.json"], lines, tmp_path)
    assert res.returncode == 0, res.stderr.decode()
    assert b"read the rows as CSV output of ros2 topic echo, " + msgtype.encode() in res.stderr


def test_msg_type_on_a_recording_is_refused(tmp_path: Path) -> None:
    from pdmp_cli.io.bagwriter import Series, write_recording

    write_recording(
        tmp_path / "r.bag", "ros1", [Series("/p", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P)]
    )
    res = subprocess.run(
        [*PDMP, "ingest", "r.bag", "--msg-type", "sensor_msgs/msg/Imu"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert res.returncode == 3 and "says how to read headerless text rows" in res.stderr


def _readme_example(name: str) -> str:

    from tests.conftest import documents

    text = documents()
    block = text.split(f"<!-- ros-example:{name} -->\n```\n", 1)[1]
    return block.split("\n```", 1)[0].strip()


def test_the_readme_ros_examples_run_as_written(tmp_path: Path) -> None:
    """The README's two ROS pipelines, minus the ROS binaries: `ros2 topic echo --csv /ee_pose`
    becomes the rows it prints (PoseStamped at 200 Hz, a 1.2 s rhythm), `ros2 bag play` the
    bag's reader."""
    import shlex

    from rosbags.highlevel import AnyReader

    live = _readme_example("live")
    producer, consumer = (part.strip() for part in live.split("|", 1))
    assert producer == "ros2 topic echo --csv /ee_pose"
    motion = synthetic.wiping(period_s=1.2)
    t = np.arange(round(24 / 0.005)) * 0.005  # 24 s: two checkpoints and the end
    q = motion.q_wxyz(t)
    store = _store().types
    lines = []
    for i, ti in enumerate(t):
        ns = STAMP0 + round(ti * 1e9)
        w, x, y, z = (float(v) for v in q[i])
        msg = store["geometry_msgs/msg/PoseStamped"](
            header=store["std_msgs/msg/Header"](
                stamp=store["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                frame_id="base",
            ),
            pose=store["geometry_msgs/msg/Pose"](
                position=store["geometry_msgs/msg/Point"](x=0.5, y=0.0, z=0.2),
                orientation=store["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
            ),
        )
        lines.append(message_to_csv(msg))
    args = shlex.split(consumer)
    assert args[0] == "pdmp"
    res = _feed(args[1:], lines, tmp_path)
    assert res.returncode == 0, res.stderr.decode()
    model = json.loads((tmp_path / "model.json").read_text())
    assert model["state"]["period"] == 1.2
    assert model["diagnostics"]["train_max_error_rad"] < 1e-3
    play = _readme_example("play")
    command, ros = (part.strip() for part in play.split("&&", 1))
    assert ros == "ros2 bag play replay/"
    args = shlex.split(command)
    res = subprocess.run([*PDMP, *args[1:]], capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    with AnyReader([tmp_path / "replay"]) as reader:
        (conn,) = reader.connections
        assert (conn.topic, conn.msgtype) == ("/ee_target", "geometry_msgs/msg/PoseStamped")
        count = sum(1 for _ in reader.messages())
    assert count == round(20 * 1.2 * 200)


@pytest.mark.parametrize(
    ("sec", "nanosec", "message"),
    [
        (20_000_000_000, 0, "header.stamp.sec 20000000000: expected a 32-bit second count"),
        (1_700_000_000, 1_500_000_000, "header.stamp.nanosec 1500000000: expected 0 to"),
        (1_700_000_000, -5, "header.stamp.nanosec -5: expected 0 to"),
    ],
)
def test_a_stamp_a_bag_cannot_hold_is_refused_by_line(tmp_path: Path, sec, nanosec, message):
    lines = rows("geometry_msgs/msg/PoseStamped")
    cells = lines[5].split(",")
    cells[0], cells[1] = str(sec), str(nanosec)
    lines[5] = ",".join(cells)
    path = tmp_path / "echo.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=f"line 6: {message}"):
        read_samples(str(path), msg_type="geometry_msgs/msg/PoseStamped")
    res = subprocess.run(
        [*PDMP, "follow", "--learn", "--period", "1", "-"],
        input=path.read_bytes(),
        capture_output=True,
        timeout=120,
    )
    assert res.returncode == 3 and message.encode() in res.stderr


@pytest.mark.parametrize("what", ["no orientation", "frame change"])
def test_what_a_bag_refuses_an_echo_row_does_too(tmp_path: Path, what: str) -> None:
    """An Imu row with orientation_covariance[0] = -1 carries no orientation (REP 145); a
    header.frame_id that changes puts samples in two frames. Both refused by line, from a file
    and from a stream."""
    lines = rows("sensor_msgs/msg/Imu", frame="imu_link")
    if what == "no orientation":
        imu = build("sensor_msgs/msg/Imu", 7, frame="imu_link")
        imu.orientation_covariance[0] = -1.0
        lines[7] = message_to_csv(imu)
        message = "line 8: orientation_covariance[0] is -1"
    else:
        lines[7] = message_to_csv(build("sensor_msgs/msg/Imu", 7, frame="base_link"))
        message = "line 8: header.frame_id 'base_link' after 'imu_link'"
    path = tmp_path / "echo.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
        read_samples(str(path), msg_type="sensor_msgs/msg/Imu")
    for args in (["ingest", "-", "-o", str(tmp_path / "x.csv")], ["follow", "--learn", "-"]):
        res = subprocess.run(
            [*PDMP, *args], input=path.read_bytes(), capture_output=True, timeout=120
        )
        assert res.returncode == 3 and message.encode() in res.stderr, res.stderr
    assert not (tmp_path / "x.csv").exists()
    lines[7] = message_to_csv(build("sensor_msgs/msg/Imu", 7, frame="/imu_link"))
    path.write_text("\n".join(lines) + "\n")  # ROS1's leading slash is the same frame
    assert len(read_samples(str(path), msg_type="sensor_msgs/msg/Imu").t) == len(lines)
