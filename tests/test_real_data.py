"""The real recordings in ../shared/real_data (see its PROVENANCE.md); skipped where absent."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.core.errors import InputError
from pdmp_cli.core.methods.qp import QpDmp
from pdmp_cli.core.methods.rmp import RmpDmp
from pdmp_cli.core.rotations import quaternion as quat
from pdmp_cli.core.trajectory import trajectory_from_samples
from pdmp_cli.io.tabular import read_text_trajectory
from tests.conftest import rotate_by, write_csv

BROAD = "csv/derived_broad_07_undisturbed_fast_rotation_B_opt_quat.csv"
EUROC = "csv/euroc_V102_groundtruth.csv"


def test_broad_csv_empty_rows_are_refused_then_dropped(real_data: Path) -> None:
    path = str(real_data / BROAD)
    with pytest.raises(InputError, match=r"1594 row\(s\) with missing.*\(row 2, 3, 4, 5, 6 and"):
        read_text_trajectory(path)
    traj, raw = read_text_trajectory(path, drop_invalid=True)
    assert len(raw.t) == 52518 and len(traj) == 52518 - 1594
    assert traj.t_s[0] == 0.0  # time restarts at the first kept sample
    # Values are the file's, in w x y z order (its header is time_s,qw,qx,qy,qz,movement).
    first = np.flatnonzero(np.all(np.isfinite(raw.q_wxyz), axis=1))[0]
    np.testing.assert_allclose(
        traj.q_wxyz[0] * np.sign(traj.q_wxyz[0] @ raw.q_wxyz[first]),
        raw.q_wxyz[first] / np.linalg.norm(raw.q_wxyz[first]),
    )


def test_euroc_ground_truth_nanoseconds_and_sign_flips(real_data: Path) -> None:
    traj, raw = read_text_trajectory(str(real_data / EUROC))
    assert raw.t.dtype == np.int64 and len(traj) == 16702
    assert traj.duration_s == pytest.approx(83.5, abs=0.1)
    assert np.median(np.diff(traj.t_s)) == pytest.approx(0.005, rel=1e-4)  # 4999936 ns
    assert any("flipped the sign" in n for n in traj.notes)
    assert np.all(np.einsum("ij,ij->i", traj.q_wxyz[1:], traj.q_wxyz[:-1]) >= 0)


def one_real_cycle(real_data: Path, t0: float = 50.0):
    """One cycle of the hand-rotated IMU: from t0 to the best return within 0.3-0.6 s."""
    traj, _ = read_text_trajectory(str(real_data / BROAD), drop_invalid=True)
    t, q = traj.t_s, traj.q_wxyz
    i0 = int(np.searchsorted(t, t0))
    cand = np.flatnonzero((t > t0 + 0.3) & (t < t0 + 0.6))
    gaps = quat.geodesic_distance(q[cand], q[i0])
    i1 = int(cand[np.argmin(gaps)])
    return t[i0:i1] - t[i0], q[i0:i1], float(gaps.min())


@pytest.mark.parametrize("cls", [RmpDmp, QpDmp])
def test_one_real_cycle_is_reproduced_and_attracts(real_data: Path, cls) -> None:
    t, q, gap = one_real_cycle(real_data)
    assert gap < 0.02 and len(t) > 100
    swing = quat.geodesic_distance(q, quat.karcher_mean(q)).max()
    assert swing > 1.0  # a large movement: over 57 deg from its mean
    model = cls().fit(trajectory_from_samples(t, q))
    report = model.fit_report_
    assert report.max_error_rad < 0.02 and report.rms_error_rad < 0.003
    # From 0.3 rad off, the rollout settles on the learned cycle.
    n = len(t)
    dt = model.period_ / n
    ref = model.rollout(n_samples=4 * n, dt=dt)
    pert = model.rollout(n_samples=4 * n, dt=dt, start=rotate_by(q[0], 0.3))
    settled = quat.geodesic_distance(ref.q_wxyz[-n:], pert.q_wxyz[-n:]).max()
    assert settled < 1e-5
    assert np.abs(np.linalg.norm(pert.q_wxyz, axis=1) - 1).max() < 1e-12


def test_cli_fits_a_real_cycle(real_data: Path, tmp_path: Path) -> None:
    t, q, _ = one_real_cycle(real_data)
    demo = write_csv(tmp_path / "cycle.csv", t, q, "time_s,qx,qy,qz,qw")
    cmd = (
        f"{sys.executable} -m pdmp_cli fit {demo} --method qp | "
        f"{sys.executable} -m pdmp_cli generate - --cycles 10 | "
        f"{sys.executable} -m pdmp_cli check -"
    )
    res = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, timeout=300)
    assert res.returncode == 0, res.stderr.decode()
    assert res.stdout.decode().strip().endswith("PASS")


# -- recordings, compared sample by sample with rosbags' own deserialisation ---------------------
def rosbags_oracle(path: Path, topic: str):
    """Header stamps (ns), quaternions (w x y z) and positions as rosbags deserialises them."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    stamps, qs, ps = [], [], []
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            stamps.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            if hasattr(m, "orientation"):
                o, p = m.orientation, None
            elif hasattr(m.pose, "pose"):
                o, p = m.pose.pose.orientation, m.pose.pose.position
            else:
                o, p = m.pose.orientation, m.pose.position
            qs.append((o.w, o.x, o.y, o.z))
            ps.append(None if p is None else (p.x, p.y, p.z))
    pos = None if ps[0] is None else np.array(ps)
    return np.array(stamps, dtype=np.int64), np.array(qs), pos


REAL_STREAMS = [
    ("ros1/lara_fes_walking_2017-12-02-17-24-21.bag", "/ema_tao/imu/angle", 4884),
    ("ros2/derived_lara_fes_walking_2017-12-02-17-24-21_mcap", "/ema_tao/imu/angle", 4884),
    ("ros2/derived_lara_fes_cycling_pedal_with_speed_sqlite3", "/ema/imu/pedal", 1936),
    ("ros1/lara_fes_cycling_pedal.bag", "/ema/imu/pedal", 2460),
    ("ros1/evo_ROS_example.bag", "groundtruth", 12765),
    ("ros1/evo_ROS_example.bag", "ORB-SLAM", 8362),
    ("ros1/robot_localization_test1_husky.bag", "/imu/data", 11865),
    ("ros1/robot_localization_test1_husky.bag", "/husky_velocity_controller/odom", 3952),
    ("ros2/evo_nav2_turtlebot.mcap", "/odom", 2639),
    ("ros2/evo_nav2_turtlebot.mcap", "/amcl_pose", 135),
]


@pytest.mark.parametrize(
    ("rel", "topic", "count"),
    REAL_STREAMS,
    ids=[f"{r.split('/')[-1]}:{t}" for r, t, _ in REAL_STREAMS],
)
def test_real_recordings_match_rosbags(real_data: Path, rel: str, topic: str, count: int) -> None:
    from pdmp_cli.io.recordings import open_recording

    path = real_data / rel
    stamps, q, p = rosbags_oracle(path, topic)
    with open_recording(path, rel) as rec:
        stream = rec.stream(topic)
    assert len(stream.header_ns) == count
    np.testing.assert_array_equal(stream.header_ns, stamps)
    np.testing.assert_array_equal(stream.q_wxyz, q)
    if p is not None:
        np.testing.assert_array_equal(stream.p_xyz, p)


def test_walking_bag_and_its_mcap_conversion_ingest_identically(real_data: Path) -> None:
    from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source

    outs = []
    for rel in (
        "ros1/lara_fes_walking_2017-12-02-17-24-21.bag",
        "ros2/derived_lara_fes_walking_2017-12-02-17-24-21_mcap",
    ):
        src = open_source(str(real_data / rel))
        outs.append(load_trajectory(src, ReadOptions()))  # the one Imu topic, implicit
    np.testing.assert_array_equal(outs[0].q_wxyz, outs[1].q_wxyz)
    np.testing.assert_array_equal(outs[0].t_s, outs[1].t_s)
    assert outs[0].duration_s == pytest.approx(66.38, abs=0.01)


@pytest.mark.parametrize("rel", ["ros1/evo_tf_example.bag", "ros2/evo_tf_example"])
def test_evo_tf_examples_compose_the_static_edge(real_data: Path, rel: str) -> None:
    from pdmp_cli.io.recordings import open_recording
    from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source

    src = open_source(str(real_data / rel))
    footprint = load_trajectory(src, ReadOptions(frame="base_footprint", parent="odom"))
    link = load_trajectory(src, ReadOptions(frame="base_link"))
    assert len(footprint) == len(link) == 517
    with open_recording(src.path, rel) as rec:
        (static,) = rec.tf_edges("/tf_static")
    assert (static.parent, static.child) == ("base_footprint", "base_link")
    np.testing.assert_allclose(
        link.q_wxyz, quat.multiply(footprint.q_wxyz, np.array(static.q_wxyz)), atol=1e-15
    )
    with pytest.raises(InputError, match="frames: base_footprint, base_link, odom"):
        load_trajectory(src, ReadOptions(frame="map"))


def test_nav2_mcap_tf_chain_and_refusal(real_data: Path) -> None:
    from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source

    src = open_source(str(real_data / "ros2/evo_nav2_turtlebot.mcap"))
    base = load_trajectory(src, ReadOptions(frame="base_link", parent="odom"))
    assert len(base) > 1000
    with pytest.raises(InputError, match=r"2 edges between 'map' and 'base_footprint' move"):
        load_trajectory(src, ReadOptions(frame="base_footprint"))
    with pytest.raises(InputError, match="several orientation topics"):
        load_trajectory(src, ReadOptions())


def test_tum_ground_truth(real_data: Path) -> None:
    traj, _ = read_text_trajectory(str(real_data / "csv/tum_freiburg1_xyz-groundtruth.txt"))
    assert len(traj) == 3000 and traj.p_xyz is not None
    assert traj.duration_s == pytest.approx(30.09, abs=0.01)
    # scalar-last in the file, w first here: first row of the file is
    # 1305031098.6659 1.3563 0.6305 1.6380 0.6132 0.5962 -0.3311 -0.3986
    np.testing.assert_allclose(np.abs(traj.q_wxyz[0]), [0.3986, 0.6132, 0.5962, 0.3311], atol=1e-4)


WALKING = "ros1/lara_fes_walking_2017-12-02-17-24-21.bag"


def test_fes_walking_period_and_oscillator_fit(real_data: Path) -> None:
    from pdmp_cli.core.rhythm.phase import estimate_period, oscillator_phase
    from pdmp_cli.core.trajectory import resample_uniform
    from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source

    # The last 3 s hold a non-rhythmic excursion (the IMU turning away): crop to the gait.
    traj = load_trajectory(open_source(str(real_data / WALKING)), ReadOptions(end_s=63.0))
    grid = resample_uniform(traj)
    est = estimate_period(grid.t_s, grid.q_wxyz)
    assert est.period_s == pytest.approx(5.91, rel=0.01)  # PROVENANCE: ACF period 5.91 s
    assert est.confidence > 0.8
    track = oscillator_phase(grid.t_s, grid.q_wxyz, period_s=est.period_s)
    settled = track.frequency_hz[len(track.t_s) // 2 :]
    assert np.all(np.abs(settled * est.period_s - 1) < 0.08)
    locked = RmpDmp().fit(grid, sample_phase=track.phase)
    fixed = min(
        (
            RmpDmp().fit(grid, period=p, segment="all").fit_report_.rms_error_rad
            for p in est.period_s * np.linspace(0.98, 1.02, 5)
        ),
    )
    # Measured: 0.282 rad both ways. This gait is regular enough that a fixed period does as
    # well; the oscillator must not do worse (the synthetic drifting demo shows where it wins).
    assert locked.fit_report_.rms_error_rad <= 1.03 * fixed


@pytest.mark.parametrize(
    "rel",
    [
        "ros1/lara_fes_cycling_pedal.bag",
        "ros1/lara_fes_cycling_pedal_with_speed.bag",
        "ros2/derived_lara_fes_cycling_pedal_with_speed_sqlite3",
    ],
)
def test_cycling_cranks_are_explained_not_fitted(real_data: Path, rel: str) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "fit", str(real_data / rel)],
        capture_output=True,
        timeout=300,
    )
    assert res.returncode == 3 and res.stdout == b""
    err = res.stderr.decode()
    assert "full revolutions" in err and "Traceback" not in err
    assert all(line.startswith("pdmp: ") for line in err.splitlines())


def _pdmp(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdmp_cli", *args], capture_output=True, text=True, cwd=cwd
    )


def test_a_many_cycle_window_of_low_confidence_is_fitted_at_its_period(
    real_data: Path, tmp_path: Path
) -> None:
    """A BROAD window of ~18 cycles at autocorrelation ~0.75 was fitted as one 8 s
    cycle (or refused). The one rule of phase and fit takes the multi-cycle period and says the
    confidence is low."""
    import json

    res = _pdmp(
        "ingest",
        str(real_data / BROAD),
        "--drop-invalid",
        "--start",
        "36",
        "--end",
        "44",
        "-o",
        "b.csv",
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    phase = _pdmp("phase", "b.csv", cwd=tmp_path)
    assert phase.returncode == 0, phase.stderr
    period = float(phase.stdout.split("period ")[1].split(" s")[0])
    # The issue measured 0.392 s (from the tangent coordinates); from the rotation matrices
    # 0.4096 s, where the cycles spread less: 0.788 rad RMS against 0.794 at 0.392.
    assert period == pytest.approx(0.41, abs=0.01)
    fit = _pdmp("fit", "b.csv", "-o", "m.json", cwd=tmp_path)
    assert fit.returncode == 0, fit.stderr
    model = json.loads((tmp_path / "m.json").read_text())
    assert model["diagnostics"]["period_source"] == "estimated"
    # The same rule: fit keeps the steady part pdmp phase names (the 0.22 s still head goes)
    # and fits it at the period phase reports for that part.
    report = json.loads(_pdmp("phase", "b.csv", "--json", cwd=tmp_path).stdout)
    window = report["fit_window"]
    assert window["start_s"] == pytest.approx(0.22, abs=0.05)  # b.csv's time starts at 0
    assert window["end_s"] == pytest.approx(8.0, abs=0.05)
    assert model["state"]["period"] == pytest.approx(window["period_s"], rel=1e-9)
    assert window["period_s"] == pytest.approx(period, rel=0.01)
    assert "kept the steady rhythmic part, 0.2" in fit.stderr
    assert "autocorrelation only" in fit.stderr and "--phase oscillator" in fit.stderr
    assert "one closed cycle" not in fit.stderr


def test_phase_refuses_full_revolutions_as_fit_does(real_data: Path, tmp_path: Path) -> None:
    bag = str(real_data / "ros1/lara_fes_cycling_pedal_with_speed.bag")
    for command in ("phase", "fit"):
        res = _pdmp(command, bag, "--topic", "/ema/imu/pedal", cwd=tmp_path)
        assert res.returncode == 3, res.stderr
        assert "crank turning full revolutions" in res.stderr
        assert res.stderr.count("pdmp: error:") == 1


def _limit_cycle(model, n: int = 720) -> np.ndarray:
    return model.rollout(n_samples=8 * n, dt=model.period_ / n).q_wxyz[-n:]


def _cycle_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance between two limit cycles (same sample count), best phase shift."""
    return min(float(quat.geodesic_distance(a, np.roll(b, s, axis=0)).max()) for s in range(len(a)))


def test_walking_tail_is_left_out_by_default(real_data: Path) -> None:
    """The walking bag's last ~2.5 s are not gait. Fitted whole, its worst
    training error was 1.92 rad (an omega-z spike each cycle); the rule keeps the gait."""
    from pdmp_cli.api import fit
    from pdmp_cli.io.sources import ReadOptions, load_trajectory, open_source

    traj = load_trajectory(open_source(str(real_data / WALKING)), ReadOptions())
    auto = fit(traj)
    whole = fit(traj, segment="all")
    clean_traj = load_trajectory(open_source(str(real_data / WALKING)), ReadOptions(end_s=63.9))
    clean = fit(clean_traj, segment="all")
    note = next(n for n in auto.fit_report_.notes if n.startswith("kept the steady"))
    end = float(note.split(" s of the recording")[0].split("-")[-1])
    assert 63.0 <= end <= 65.0, note  # the issue's own crop ended at 63.9
    # Measured: 0.62 rad (auto, 3.06-64.63 s), 0.61 (the clean crop), 1.93 (everything).
    assert auto.fit_report_.max_error_rad <= 1.2 * clean.fit_report_.max_error_rad
    assert whole.fit_report_.max_error_rad >= 2.0 * clean.fit_report_.max_error_rad
    # Measured: the limit cycle 0.066 rad from the clean crop's, against 0.16 fitted whole.
    reference = _limit_cycle(clean)
    near = _cycle_distance(_limit_cycle(auto), reference)
    assert near <= 0.5 * _cycle_distance(_limit_cycle(whole), reference)


def test_repoimu_two_header_rows_are_read(real_data: Path, tmp_path: Path) -> None:
    """RepoIMU's 'Time (s);Vicon Orientation;;;;IMU Acceleration…' over
    ';W;X;Y;Z;X;…' was refused; the Vicon W,X,Y,Z (scalar first, PROVENANCE) is read, and its
    weak rhythm (autocorrelation 0.36 there) is refused, not fitted."""
    from pdmp_cli.io.tabular import read_samples

    path = real_data / "csv/repoimu_tstick_trial.csv"
    raw = read_samples(str(path))
    assert raw.header_rows == 2 and raw.columns[1:] == tuple(
        f"Vicon Orientation.{c}" for c in "WXYZ"
    )
    assert len(raw.t) == 8993 and raw.t[0] == pytest.approx(0.08)
    assert raw.q_wxyz[0] == pytest.approx([1.0, 0.0, 1.6232e-35, 0.0])
    res = _pdmp("inspect", str(path), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "columns read (from 2 header rows): Time (s), Vicon Orientation.W" in res.stdout
    fit = _pdmp("fit", str(path), "-o", "m.json", cwd=tmp_path)
    assert fit.returncode == 3 and "no clear period" in fit.stderr


def test_inspect_reports_what_would_be_dropped_and_the_median_rate(
    real_data: Path, tmp_path: Path
) -> None:
    import json

    res = _pdmp("inspect", str(real_data / BROAD), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "1594 row(s) with missing, NaN or infinite values" in res.stdout
    assert "median step 0.0035 s (285.7 Hz: the rate models use)" in res.stdout
    report = json.loads(_pdmp("inspect", str(real_data / BROAD), "--json", cwd=tmp_path).stdout)
    assert report["incomplete_rows"] == 1594
    assert report["median_step_s"] == pytest.approx(0.0035, rel=1e-3)
    assert report["columns"] == ["time_s", "qw", "qx", "qy", "qz"]


FOLLOWED = [
    # (recording, read options): recordings pdmp fit accepts with its defaults.
    (WALKING, {}),
    ("ros2/derived_lara_fes_walking_2017-12-02-17-24-21_mcap", {"topic": "/ema_tao/imu/angle"}),
    ("ros2/evo_nav2_turtlebot.mcap", {"topic": "/odom"}),
    (BROAD, {"drop_invalid": True, "start": 36.0, "end": 44.0}),
]


@pytest.mark.parametrize(
    ("rel", "options"), FOLLOWED, ids=[f"{r.split('/')[-1]}" for r, _ in FOLLOWED]
)
def test_real_recordings_are_followed_continuously(real_data: Path, rel: str, options) -> None:
    """Each recording followed by the model fitted on it: the output never jumps (speed within
    1.5x the model's largest at the highest frequency followed, q and omega agreeing on every
    row, unit norm) and its lock state is the truth of the match."""
    import pdmp_cli as pdmp
    from pdmp_cli.core.online.tuning import FREQUENCY_RANGE

    demo = pdmp.read_trajectory(real_data / rel, **options)
    model = pdmp.fit(demo, method="qp")
    follower = pdmp.Follower(model)
    out = [follower.step(t, q) for t, q in zip(demo.t_s.tolist(), demo.q_wxyz, strict=True)]
    q_out = np.array([o.q_wxyz for o in out])
    w_out = np.array([o.omega for o in out])
    assert np.all(np.isfinite(q_out)) and np.all(np.isfinite(w_out))
    np.testing.assert_allclose(np.linalg.norm(q_out, axis=1), 1.0, atol=1e-12)
    speed = np.linalg.norm(w_out, axis=1)
    assert speed.max() <= 1.5 * FREQUENCY_RANGE[1] * follower.max_speed
    if "walking" in rel:
        # Followed by its own model, the gait's rhythm is the model's: no sprint at the start
        # (it reached 3.5x while only faster candidates fitted its first seconds; 1.4x now).
        assert speed.max() <= 2.0 * follower.max_speed
    dt = np.diff(demo.t_s)
    turn = 2.0 * quat.log(quat.multiply(q_out[1:], quat.conjugate(q_out[:-1]))) / dt[:, None]
    mean = 0.5 * (w_out[1:] + w_out[:-1])
    change = np.linalg.norm(w_out[1:] - w_out[:-1], axis=1)
    allowed = 0.05 * np.maximum(np.maximum(speed[1:], speed[:-1]), 0.01 * follower.max_speed)
    near = dt <= model.period_ / 100.0
    assert np.all(np.linalg.norm(turn - mean, axis=1)[near] <= allowed[near] + 0.5 * change[near])
    steps_out = quat.geodesic_distance(q_out[1:], q_out[:-1])
    steps_in = quat.geodesic_distance(demo.q_wxyz[1:], demo.q_wxyz[:-1])
    assert steps_out.max() <= 2.0 * steps_in.max()  # the must for the README example
    locked = np.array([o.locked for o in out])
    if locked.any():  # where locked, the output plays the model in phase with the input
        err = quat.geodesic_distance(q_out, demo.q_wxyz)
        assert np.median(err[locked]) <= np.median(err[~locked]) + 1e-9 or locked.all()
