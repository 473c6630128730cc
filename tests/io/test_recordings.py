"""Real bags and MCAP files written with rosbags' and mcap's writers, read back by pdmp."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.io import rawdecode
from pdmp_cli.io.bagwriter import Series, write_recording
from pdmp_cli.io.recordings import open_recording
from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source
from tests.mcap_json import write_json_mcap

N = 60
STAMPS = 1_700_000_000_000_000_000 + np.arange(N, dtype=np.int64) * 10_000_000 + 123
Q = quat.exp(
    np.column_stack(
        [0.4 * np.sin(np.arange(N) / 7), 0.2 * np.cos(np.arange(N) / 5), 0.1 * np.arange(N) / N]
    )
    + np.array([0.3, -0.2, 1.0])
)
P = np.column_stack([np.arange(N) * 0.1, np.sin(np.arange(N)), np.full(N, 2.5)])
POSE_TYPES = [
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/TransformStamped",
    "nav_msgs/msg/Odometry",
]
ORIENTATION_ONLY = ["geometry_msgs/msg/QuaternionStamped", "sensor_msgs/msg/Imu"]
CONTAINERS = ["ros1", "sqlite3", "mcap"]


def path_for(tmp_path: Path, container: str) -> Path:
    return tmp_path / ("rec.bag" if container == "ros1" else f"rec_{container}")


def read(path: Path, **kw) -> object:
    src = open_source(str(path))
    try:
        return load_trajectory(src, ReadOptions(**kw))
    finally:
        src.cleanup()


@pytest.mark.parametrize("container", CONTAINERS)
@pytest.mark.parametrize("msgtype", POSE_TYPES + ORIENTATION_ONLY)
def test_every_message_type_round_trips(tmp_path: Path, container: str, msgtype: str) -> None:
    # Frame ids of changing length exercise the per-message offsets of the vectorised decoder
    # ("/map" and "map" are one frame: ROS1's leading slash).
    frames = ["/" * (i % 4) + "map" for i in range(N)]
    path = write_recording(
        path_for(tmp_path, container),
        container,
        [
            Series("/pose", msgtype, STAMPS, Q, P, frame_id=frames),
            Series("/other", "geometry_msgs/msg/PoseStamped", STAMPS[:3], Q[:3], P[:3]),
        ],
    )
    traj = read(path, topic="/pose")
    np.testing.assert_allclose(traj.q_wxyz, Q, atol=1e-15)
    np.testing.assert_allclose(traj.t_s, (STAMPS - STAMPS[0]) * 1e-9, atol=1e-15)
    if msgtype in POSE_TYPES:
        np.testing.assert_array_equal(traj.p_xyz, P)
    else:
        assert traj.p_xyz is None


@pytest.mark.parametrize("container", CONTAINERS)
@pytest.mark.parametrize("msgtype", POSE_TYPES + ORIENTATION_ONLY)
def test_fast_decoder_matches_rosbags_deserialisation(
    tmp_path: Path, container: str, msgtype: str
) -> None:
    frames = [("/world" if i % 3 else "w") for i in range(N)]
    path = write_recording(
        path_for(tmp_path, container),
        container,
        [Series("/s", msgtype, STAMPS, Q, P, frame_id=frames)],
    )
    with open_recording(path, "rec") as rec:
        raws = [d for _, d in rec.raw("/s")]
        fast = rawdecode.decode(raws, msgtype, cdr=rec.topics["/s"].encoding == "cdr")
        assert fast is not None
        slow, _ = rec._stream_slow("/s", msgtype, raws, np.zeros(N, dtype=np.int64))
    np.testing.assert_array_equal(fast.stamp_ns, slow.header_ns)
    np.testing.assert_array_equal(fast.q_wxyz, slow.q_wxyz)
    assert fast.frame_names == slow.frame_names == ("w", "/world")
    np.testing.assert_array_equal(fast.frame_index, slow.frame_index)
    np.testing.assert_array_equal(fast.frame_index, [int(i % 3 != 0) for i in range(N)])
    if msgtype in POSE_TYPES:
        np.testing.assert_array_equal(fast.p_xyz, slow.p_xyz)


def test_fast_decoder_refuses_truncated_messages() -> None:
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    t = ts.types
    msg = t["geometry_msgs/msg/QuaternionStamped"](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=1, nanosec=2), frame_id="map"
        ),
        quaternion=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    data = bytes(ts.serialize_cdr(msg, "geometry_msgs/msg/QuaternionStamped"))
    assert rawdecode.decode([data], "geometry_msgs/msg/QuaternionStamped", cdr=True) is not None
    assert rawdecode.decode([data[:-8]], "geometry_msgs/msg/QuaternionStamped", cdr=True) is None
    big_endian = data[:1] + b"\x00" + data[2:]
    assert rawdecode.decode([big_endian], "geometry_msgs/msg/QuaternionStamped", cdr=True) is None


def _tf(stamps, q, p, parent: str, child: str, topic: str = "/tf", **kw) -> Series:
    """Transforms ``parent -> child`` on a TF topic, one per stamp."""
    return Series(
        topic, "tf2_msgs/msg/TFMessage", stamps, q, p, frame_id=parent, child_frame_id=child, **kw
    )


@pytest.mark.parametrize("container", CONTAINERS)
def test_tf_chain_with_a_static_edge(tmp_path: Path, container: str) -> None:
    static_q = quat.exp(np.array([[0.0, 0.0, 0.3]]))
    path = write_recording(
        path_for(tmp_path, container),
        container,
        [
            _tf(STAMPS, Q, P, "odom", "base_footprint"),
            _tf(
                STAMPS[:1],
                static_q,
                np.array([[0.0, 0.0, 0.1]]),
                "base_footprint",
                "base_link",
                topic="/tf_static",
            ),
        ],
    )
    direct = read(path, frame="base_footprint")
    np.testing.assert_allclose(direct.q_wxyz, Q, atol=1e-15)
    chained = read(path, frame="base_link", parent="odom")
    np.testing.assert_allclose(chained.q_wxyz, quat.multiply(Q, static_q), atol=1e-15)
    # position: p + R(q) * [0, 0, 0.1]
    up = np.array([[0.0, 0.0, 0.0, 0.1]])
    rotated = quat.multiply(quat.multiply(Q, up), quat.conjugate(Q))[:, 1:]
    np.testing.assert_allclose(chained.p_xyz, P + rotated, atol=1e-14)
    with pytest.raises(
        InputError,
        match=r"frame 'nope' is not in the TF tree; frames: "
        r"base_footprint, base_link, odom",
    ):
        read(path, frame="nope")
    with pytest.raises(InputError, match="choose a child frame with frame="):
        read(path, topic="/tf")


def test_json_mcap_pose_and_frame_transform(tmp_path: Path) -> None:
    path = write_json_mcap(
        tmp_path / "fox.mcap",
        [
            Series("/pose", "foxglove.PoseInFrame", STAMPS, Q, P),
            Series(
                "/tf",
                "tf2_msgs/msg/TFMessage",
                STAMPS,
                Q[::-1],
                P,
                frame_id="world",
                child_frame_id="tool",
            ),
        ],
    )
    traj = read(path, topic="/pose")
    np.testing.assert_allclose(traj.q_wxyz, Q, atol=1e-15)
    np.testing.assert_allclose(traj.p_xyz, P)
    tool = read(path, frame="tool")
    np.testing.assert_allclose(np.abs(np.sum(tool.q_wxyz * Q[::-1], axis=1)), 1.0, atol=1e-14)


def test_bare_storage_files_and_stdin(tmp_path: Path, monkeypatch) -> None:
    import io
    import sys

    mcap_dir = write_recording(
        tmp_path / "m", "mcap", [Series("/pose", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P)]
    )
    db_dir = write_recording(
        tmp_path / "d", "sqlite3", [Series("/pose", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P)]
    )
    bare_mcap = next(mcap_dir.glob("*.mcap"))
    bare_db3 = next(db_dir.glob("*.db3"))
    for path in (bare_mcap, bare_db3):
        np.testing.assert_allclose(read(path).q_wxyz, Q, atol=1e-15)  # the one topic, implicit
    bag = write_recording(
        tmp_path / "r.bag", "ros1", [Series("/pose", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P)]
    )
    for path in (bare_mcap, bag):
        monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(path.read_bytes())))
        src = open_source("-")
        assert src.kind in ("mcap", "bag")
        traj = load_trajectory(src, ReadOptions())
        src.cleanup()
        assert not src.path.exists()
        np.testing.assert_allclose(traj.q_wxyz, Q, atol=1e-15)


def test_time_modes_and_crop(tmp_path: Path) -> None:
    path = write_recording(
        tmp_path / "r.bag",
        "ros1",
        [Series("/pose", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P, log_offset_ns=5_000_000)],
    )
    header = read(path)
    log = read(path, time="log")
    np.testing.assert_allclose(header.t_s, log.t_s, atol=1e-15)  # same spacing, other origin
    cropped = read(path, start_s=0.1, end_s=0.3)
    assert len(cropped) == 21 and cropped.t_s[0] == 0.0
    np.testing.assert_allclose(cropped.q_wxyz, Q[10:31], atol=1e-15)
    with pytest.raises(InputError, match="keeps 0 samples"):
        read(path, start_s=50.0)


def test_recording_errors_are_clear(tmp_path: Path) -> None:
    path = write_recording(
        tmp_path / "r.bag",
        "ros1",
        [
            Series("/a", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P),
            Series("/b", "sensor_msgs/msg/Imu", STAMPS, Q),
            Series("/dead", "sensor_msgs/msg/Imu", STAMPS, np.zeros((N, 4))),
        ],
    )
    with pytest.raises(
        InputError,
        match=r"several orientation topics.*/a \(geometry_msgs/msg/"
        r"PoseStamped\), /b \(sensor_msgs/msg/Imu\)",
    ):
        read(path)
    with pytest.raises(InputError, match=r"no topic '/c'; topics: /a, /b, /dead"):
        read(path, topic="/c")
    with pytest.raises(InputError, match="carries no orientation"):
        read(path, topic="/dead")
    np.testing.assert_allclose(read(path, topic="a").q_wxyz, Q, atol=1e-15)  # slash optional
    truncated = tmp_path / "cut.bag"
    truncated.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])
    with pytest.raises(InputError, match=r"cut\.bag: cannot read"):
        read(truncated, topic="/a")


def test_corrupt_mcap_and_non_orientation_topic(tmp_path: Path) -> None:
    folder = write_recording(
        tmp_path / "m", "mcap", [Series("/pose", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P)]
    )
    good = next(folder.glob("*.mcap")).read_bytes()
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(good[: len(good) - 200])
    with pytest.raises(InputError, match=r"bad.mcap: (cannot read|the MCAP file has no summary)"):
        read(bad)
    fake = tmp_path / "fake.bag"
    fake.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 50)
    with pytest.raises(InputError, match=r"fake\.bag: cannot read"):
        read(fake)


def test_mcap_with_a_json_channel_next_to_a_ros2_one(tmp_path: Path) -> None:
    import json as _json

    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    t = ts.types
    msgdef = "\n".join(
        [
            "std_msgs/Header header",
            "geometry_msgs/Quaternion quaternion",
            "=" * 80,
            "MSG: std_msgs/Header",
            "builtin_interfaces/Time stamp",
            "string frame_id",
            "=" * 80,
            "MSG: builtin_interfaces/Time",
            "int32 sec",
            "uint32 nanosec",
            "=" * 80,
            "MSG: geometry_msgs/Quaternion",
            "float64 x",
            "float64 y",
            "float64 z",
            "float64 w",
        ]
    )
    path = tmp_path / "mixed.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="pdmp tests")
        s_cdr = w.register_schema(
            name="geometry_msgs/msg/QuaternionStamped", encoding="ros2msg", data=msgdef.encode()
        )
        s_json = w.register_schema(name="foxglove.PoseInFrame", encoding="jsonschema", data=b"{}")
        c_cdr = w.register_channel(topic="/q", message_encoding="cdr", schema_id=s_cdr)
        c_json = w.register_channel(topic="/pose", message_encoding="json", schema_id=s_json)
        for i in range(N):
            ns = int(STAMPS[i])
            stamp = t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            qw, qx, qy, qz = (float(v) for v in Q[i])
            msg = t["geometry_msgs/msg/QuaternionStamped"](
                header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="map"),
                quaternion=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            )
            data = bytes(ts.serialize_cdr(msg, "geometry_msgs/msg/QuaternionStamped"))
            w.add_message(channel_id=c_cdr, log_time=ns, publish_time=ns, data=data)
            pose = {
                "timestamp": {"sec": ns // 10**9, "nsec": ns % 10**9},
                "frame_id": "map",
                "pose": {
                    "position": {"x": 0, "y": 0, "z": 0},
                    "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
                },
            }
            w.add_message(
                channel_id=c_json, log_time=ns, publish_time=ns, data=_json.dumps(pose).encode()
            )
        w.finish()
    with pytest.raises(InputError, match="several orientation topics"):
        read(path)
    np.testing.assert_allclose(read(path, topic="/q").q_wxyz, Q, atol=1e-15)
    np.testing.assert_allclose(read(path, topic="/pose").q_wxyz, Q, atol=1e-15)


def test_two_publishers_on_one_topic_are_refused(tmp_path: Path) -> None:
    """A ROS1 bag records each connection's publishing node; two nodes on
    one topic were interleaved into one stream."""
    half = N // 2
    path = write_recording(
        tmp_path / "two.bag",
        "ros1",
        [
            Series(
                "/pose",
                "geometry_msgs/msg/PoseStamped",
                STAMPS[:half],
                Q[:half],
                P[:half],
                callerid="/arm_a",
            ),
            Series(
                "/pose",
                "geometry_msgs/msg/PoseStamped",
                STAMPS[half:],
                Q[half:],
                P[half:],
                callerid="/arm_b",
            ),
        ],
    )
    with pytest.raises(
        InputError,
        match=r"topic /pose has 2 publishers \(/arm_a \(30 messages\), /arm_b \(30 messages\)\)"
        r".*rosbag filter",
    ):
        read(path, topic="/pose")


@pytest.mark.parametrize("container", ["ros1", "mcap_bare"])
def test_two_message_types_on_one_topic_are_refused(tmp_path: Path, container: str) -> None:
    """A PoseStamped and an Imu on one topic were decoded as one type
    ('norm farther than 0.01'); the message names the two types."""
    half = N // 2
    series = [
        Series("/x", "geometry_msgs/msg/PoseStamped", STAMPS[:half], Q[:half], P[:half]),
        Series("/x", "sensor_msgs/msg/Imu", STAMPS[half:], Q[half:]),
    ]
    if container == "ros1":
        path = write_recording(tmp_path / "mixed.bag", "ros1", series)
    else:  # a bare MCAP file with two channels (two schemas) on one topic
        folder = write_recording(
            tmp_path / "rec_mcap",
            "mcap",
            [Series("/x", s.msgtype, s.stamp_ns, s.q_wxyz, s.p_xyz) for s in series[:1]],
        )
        path = _mcap_with_second_channel(tmp_path, next(folder.glob("*.mcap")), series[1])
    with pytest.raises(
        InputError,
        match=r"topic /x carries 2 message types \(geometry_msgs/msg/PoseStamped, "
        r"sensor_msgs/msg/Imu\)",
    ):
        read(path, topic="/x")


def _mcap_with_second_channel(tmp_path: Path, source: Path, extra: Series) -> Path:
    """``source`` (a ROS 2 MCAP file) rewritten with one more channel on the same topic."""
    from mcap.reader import make_reader
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    out = tmp_path / "mixed.mcap"
    with open(source, "rb") as fin, open(out, "wb") as fout:
        reader = make_reader(fin)
        writer = Writer(fout)
        writer.start()
        summary = reader.get_summary()
        schema_ids, channel_ids = {}, {}
        for sid, sc in summary.schemas.items():
            schema_ids[sid] = writer.register_schema(sc.name, sc.encoding, sc.data)
        for cid, ch in summary.channels.items():
            channel_ids[cid] = writer.register_channel(
                ch.topic, ch.message_encoding, schema_ids[ch.schema_id], ch.metadata
            )
        for _, ch, msg in reader.iter_messages():
            writer.add_message(channel_ids[ch.id], msg.log_time, msg.data, msg.publish_time)
        imu_def = (
            "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
            "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
            "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
            "float64[9] linear_acceleration_covariance"
        )
        sid = writer.register_schema("sensor_msgs/msg/Imu", "ros2msg", imu_def.encode())
        cid = writer.register_channel("/x", "cdr", sid)
        t = ts.types
        for i in range(len(extra.stamp_ns)):
            w, x, y, z = extra.q_wxyz[i]
            stamp = int(extra.stamp_ns[i])
            msg = t["sensor_msgs/msg/Imu"](
                header=t["std_msgs/msg/Header"](
                    stamp=t["builtin_interfaces/msg/Time"](
                        sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000
                    ),
                    frame_id="imu",
                ),
                orientation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
                orientation_covariance=np.zeros(9),
                angular_velocity=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                linear_acceleration_covariance=np.zeros(9),
            )
            data = bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
            writer.add_message(cid, stamp + 1_000_000, data, stamp)
        writer.finish()
    return out


@pytest.mark.parametrize("container", CONTAINERS)
def test_a_frame_id_change_is_refused_and_parent_keeps_one(tmp_path: Path, container: str) -> None:
    """A header.frame_id that changes mid-recording was interleaved into
    one motion; --parent FRAME keeps the messages expressed in that frame."""
    frames = ["map"] * 40 + ["odom"] * 20
    path = write_recording(
        path_for(tmp_path, container),
        container,
        [Series("/pose", "geometry_msgs/msg/PoseStamped", STAMPS, Q, P, frame_id=frames)],
    )
    with pytest.raises(
        InputError,
        match=r"header.frame_id changes mid-recording \('map': 40 messages, 'odom': 20 "
        r"messages\); one demonstration is in one frame: keep one with parent='map'",
    ):
        read(path, topic="/pose")
    odom = read(path, topic="/pose", parent="odom")
    np.testing.assert_allclose(odom.q_wxyz, Q[40:], atol=1e-15)
    np.testing.assert_array_equal(odom.p_xyz, P[40:])
    assert read(path, topic="/pose", parent="/map").duration_s == pytest.approx(0.39)
    with pytest.raises(InputError, match=r"no message has header.frame_id 'world'"):
        read(path, topic="/pose", parent="world")


@pytest.mark.parametrize("container", CONTAINERS)
def test_a_tf_child_under_two_parents_is_refused(tmp_path: Path, container: str) -> None:
    """'base' published under 'odom' and under 'map' (two localisers) was
    read as one stream of edges; --parent chooses one."""
    other = quat.multiply(quat.exp(np.array([0.0, 0.0, 0.4])), Q)
    path = write_recording(
        path_for(tmp_path, container),
        container,
        [
            _tf(STAMPS, Q, P, "odom", "base"),
            _tf(STAMPS + 5_000_000, other, P, "map", "base", callerid="/amcl"),
        ],
    )
    with pytest.raises(
        InputError,
        match=r"frame 'base' is published under 2 parents \('odom' \(60 transforms\), 'map' "
        r"\(60 transforms\)\).*choose one with parent='odom'",
    ):
        read(path, frame="base")
    np.testing.assert_allclose(read(path, frame="base", parent="map").q_wxyz, other, atol=1e-15)
    np.testing.assert_allclose(read(path, frame="base", parent="odom").q_wxyz, Q, atol=1e-15)


@pytest.mark.parametrize("distro", ["humble", "iron", "jazzy", "kilted", "rolling", None])
@pytest.mark.parametrize("kind", ["folder", "mcap"])
def test_exports_declare_the_version_their_ros_distro_reads(
    tmp_path: Path, distro: str | None, kind: str
) -> None:
    """ROS 2 exports were always rosbag2 version 9, whose QoS (a YAML sequence) Humble
    cannot read. Humble and Iron get version 8 (QoS as a string, what Humble decodes), Jazzy and
    later 9; the default is Humble's. rosbags' reader opens every variant."""
    import yaml
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    from pdmp_cli.io.export import write_export
    from pdmp_cli.io.formats import ROS2_DISTROS

    target = f"{tmp_path}/out/" if kind == "folder" else str(tmp_path / "out.mcap")
    t = (STAMPS - STAMPS[0]) * 1e-9
    written = write_export(
        target,
        t,
        Q,
        P,
        topic="/p",
        frame_id="map",
        stamp_start_ns=int(STAMPS[0]),
        ros_distro=distro,
    )
    want = ROS2_DISTROS[distro or "humble"]
    if kind == "folder":
        meta = yaml.safe_load((written / "metadata.yaml").read_text())[
            "rosbag2_bagfile_information"
        ]
    else:
        with open(written, "rb") as fh:
            (record,) = [m for m in make_reader(fh).iter_metadata() if m.name == "rosbag2"]
        meta = yaml.safe_load(record.metadata["serialized_metadata"])
    assert meta["version"] == want
    qos = meta["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"]
    assert isinstance(qos, str if want == 8 else list)
    if kind == "folder":
        with AnyReader([written]) as reader:
            msgs = [reader.deserialize(d, c.msgtype) for c, _, d in reader.messages()]
        got = np.array(
            [
                [
                    m.pose.orientation.w,
                    m.pose.orientation.x,
                    m.pose.orientation.y,
                    m.pose.orientation.z,
                ]
                for m in msgs
            ]
        )
        np.testing.assert_allclose(got, Q, atol=1e-15)
    np.testing.assert_allclose(read(written, topic="/p").q_wxyz, Q, atol=1e-15)


def test_the_cli_takes_ros_distro(tmp_path: Path) -> None:
    import subprocess
    import sys

    import yaml

    model = Path(__file__).resolve().parents[1] / "data" / "wiping_rmp_v1.json"

    def generate(out: Path, distro: str) -> subprocess.CompletedProcess:
        args = ["generate", str(model), "-o", f"{out}/", "--ros-distro", distro]
        return subprocess.run(
            [sys.executable, "-m", "pdmp_cli", *args], capture_output=True, text=True
        )

    for distro, version in (("jazzy", 9), ("humble", 8)):
        res = generate(tmp_path / distro, distro)
        assert res.returncode == 0, res.stderr
        meta = yaml.safe_load((tmp_path / distro / "metadata.yaml").read_text())
        assert meta["rosbag2_bagfile_information"]["version"] == version
    res = generate(tmp_path / "x", "foxy")
    assert res.returncode == 2 and "'foxy' is not one of 'humble'" in res.stderr
