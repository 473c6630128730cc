"""``pdmp fit --method spd``, ``generate`` and ``check`` of SPD profiles, as a user
runs them: real CSV files, real processes, exit codes and one-line refusals."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli import synthetic
from pdmp_cli.core.methods import spd
from tests.conftest import REPO

PDMP = [sys.executable, "-m", "pdmp_cli"]
SAMPLE = REPO / "sample_data" / "stiffness.csv"


def run(*args: str, stdin: bytes | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*PDMP, *args], input=stdin, capture_output=True)


def write_profile(path: Path, k: np.ndarray, t: np.ndarray, full: bool = False) -> Path:
    n = k.shape[-1]
    if full:
        pairs = [(i, j) for i in range(n) for j in range(n)]
    else:
        pairs = [(i, j) for i in range(n) for j in range(i, n)]
    header = "t," + ",".join(f"k{i + 1}{j + 1}" for i, j in pairs)
    rows = [
        ",".join([repr(float(ti)), *(repr(float(m[i, j])) for i, j in pairs)])
        for ti, m in zip(t, k, strict=True)
    ]
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def test_sample_profile_fits_generates_and_checks(tmp_path: Path) -> None:
    model = tmp_path / "stiffness.json"
    fit = run("fit", str(SAMPLE), "--method", "spd", "-o", str(model))
    assert fit.returncode == 0, fit.stderr
    assert b"period 2 s" in fit.stderr and b"3 x 3 matrices" in fit.stderr
    gen = run("generate", str(model), "--cycles", "10")
    assert gen.returncode == 0, gen.stderr
    header = gen.stdout.split(b"\n", 1)[0].decode()
    assert header == "t,k11,k12,k13,k22,k23,k33,l1,l2,l3"
    table = np.loadtxt(gen.stdout.decode().splitlines()[1:], delimiter=",")
    assert table.shape == (2000, 10)
    truth = synthetic.stiffness(2.0).k(table[:, 0])
    rows, cols = np.triu_indices(3)
    k = np.zeros((len(table), 3, 3))
    k[:, rows, cols] = k[:, cols, rows] = table[:, 1:7]
    assert float(np.max(spd.distance(k, truth))) < 1e-4
    check = run("check", "-", stdin=gen.stdout)
    assert check.returncode == 0, check.stdout
    assert b"PASS" in check.stdout and b"eigenvalues: l1..ln match" in check.stdout


def test_full_matrices_are_read_and_a_start_converges(tmp_path: Path) -> None:
    profile = synthetic.stiffness(2.0)
    t = np.arange(400) / 100.0
    demo = write_profile(tmp_path / "full.csv", profile.k(t), t, full=True)
    model = tmp_path / "m.json"
    assert (
        run("fit", str(demo), "--method", "spd", "--basis", "100", "-o", str(model)).returncode == 0
    )
    out = run("generate", str(model), "--cycles", "5", "--start", "360,0,0,1500,0,1650")
    assert out.returncode == 0, out.stderr
    table = np.loadtxt(out.stdout.decode().splitlines()[1:], delimiter=",")
    assert table[0, 1] == pytest.approx(360.0) and table[0, 4] == pytest.approx(1500.0)
    rows, cols = np.triu_indices(3)
    k = np.zeros((200, 3, 3))
    k[:, rows, cols] = k[:, cols, rows] = table[-200:, 1:7]
    assert float(np.max(spd.distance(k, profile.k(table[-200:, 0])))) < 1e-5


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("indefinite", b"line 5: the matrix is not positive definite (smallest eigenvalue"),
        ("asymmetric", b"line 5: the matrix is not symmetric"),
        ("ill", b"line 5: the matrix is ill-conditioned"),
        ("missing", b"column k23 missing: expected k11,k12,k13,k22,k23,k33"),
        ("text", b"line 5: column k11: expected a finite number"),
    ],
)
def test_bad_profiles_are_refused_in_one_line(tmp_path: Path, edit: str, message: bytes) -> None:
    profile = synthetic.stiffness(2.0)
    t = np.arange(400) / 100.0
    k = profile.k(t)
    if edit == "indefinite":
        k[3] = np.diag([100.0, -1.0, 100.0])
    if edit == "ill":
        k[3] = np.diag([1e-7, 1.0, 100.0])
    demo = write_profile(tmp_path / "bad.csv", k, t, full=edit == "asymmetric")
    text = demo.read_text().splitlines()
    cells = text[4].split(",")
    if edit == "asymmetric":
        cells[2] = repr(float(cells[2]) + 50.0)
    if edit == "text":
        cells[1] = "abc"
    text[4] = ",".join(cells)
    if edit == "missing":
        text = [",".join(c for j, c in enumerate(r.split(",")) if j != 5) for r in text]
    demo.write_text("\n".join(text) + "\n")
    model = tmp_path / "m.json"
    res = run("fit", str(demo), "--method", "spd", "-o", str(model))
    assert res.returncode == 3, res.stderr
    assert message in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and b"Traceback" not in res.stderr
    assert not model.exists()
    if edit in ("indefinite", "ill"):
        again = run("fit", str(demo), "--method", "spd", "--drop-invalid", "-o", str(model))
        assert again.returncode == 0, again.stderr
        assert b"dropped 1 of 400 rows" in again.stderr
        check = run("check", str(demo))
        assert check.returncode == 1 and b"FAIL" in check.stdout


@pytest.mark.parametrize(
    ("args", "hint"),
    [
        (["--topic", "/k"], b"--topic"),
        (["--online"], b"--online"),
        (["--force"], b"--force"),
    ],
)
def test_orientation_options_are_refused_for_spd(tmp_path: Path, args, hint: bytes) -> None:
    res = run("fit", str(SAMPLE), "--method", "spd", *args, "-o", str(tmp_path / "m.json"))
    assert res.returncode == 2 and hint in res.stderr, res.stderr


def test_generate_refuses_orientation_options_for_an_spd_model(tmp_path: Path) -> None:
    model = tmp_path / "m.json"
    assert run("fit", str(SAMPLE), "--method", "spd", "-o", str(model)).returncode == 0
    for args, hint in (
        (["--goal", "1,0,0,0"], b"--goal"),
        (["-o", str(tmp_path / "x.mcap")], b"-o"),
        (["--start", "1,2,3"], b"--start"),
    ):
        res = run("generate", str(model), *args)
        assert res.returncode == 2 and hint in res.stderr, (args, res.stderr)


def test_plot_of_an_spd_model_against_its_demo_writes_a_real_png(tmp_path: Path) -> None:
    import matplotlib.image

    model = tmp_path / "k.json"
    assert run("fit", str(SAMPLE), "--method", "spd", "-o", str(model)).returncode == 0
    fig = tmp_path / "k.png"
    res = run("plot", str(model), "--demo", str(SAMPLE), "-o", str(fig))
    assert res.returncode == 0, res.stderr
    image = matplotlib.image.imread(fig)
    assert image.ndim == 3 and image.shape[0] > 1000  # panels plus the ellipsoid row
    # A generated profile on stdin, and a 2 x 2 profile file, plot too.
    gen = run("generate", str(model), "--cycles", "2")
    piped = run("plot", "-", "-o", str(tmp_path / "g.svg"), stdin=gen.stdout)
    assert piped.returncode == 0, piped.stderr
    assert b"<svg" in (tmp_path / "g.svg").read_bytes()[:400]
    t = np.arange(200) / 100.0
    k2 = np.stack([np.diag([100 + 50 * np.sin(np.pi * ti), 200.0]) for ti in t])
    two = write_profile(tmp_path / "two.csv", k2, t)
    assert run("plot", str(two), "-o", str(tmp_path / "two.png")).returncode == 0


def test_plot_refuses_mixing_spd_and_orientation_files(tmp_path: Path) -> None:
    model = tmp_path / "k.json"
    assert run("fit", str(SAMPLE), "--method", "spd", "-o", str(model)).returncode == 0
    wiping = REPO / "sample_data" / "wiping.csv"
    fig = tmp_path / "x.png"
    res = run("plot", str(model), "--demo", str(wiping), "-o", str(fig))
    assert res.returncode != 0 and b"expected an SPD profile (t,k11,k12,...)" in res.stderr
    orientation = tmp_path / "w.json"
    assert run("fit", str(wiping), "-o", str(orientation)).returncode == 0
    res = run("plot", str(orientation), "--demo", str(SAMPLE), "-o", str(fig))
    assert res.returncode != 0 and b"is the demonstration of an spd model" in res.stderr
    res = run("plot", str(SAMPLE), "--cycles", "2", "-o", str(fig))
    assert res.returncode == 2 and b"applies to a model file" in res.stderr
    assert not fig.exists()


def test_fit_of_several_spd_demonstrations(tmp_path: Path) -> None:
    profile = synthetic.stiffness(period_s=2.0)
    t = np.arange(700) / 100.0
    a = write_profile(tmp_path / "a.csv", profile.k(t), t)
    b = write_profile(tmp_path / "b.csv", profile.k(t + 0.5), t, full=True)
    model = tmp_path / "k.json"
    res = run("fit", str(a), str(b), "--method", "spd", "-o", str(model))
    assert res.returncode == 0, res.stderr
    assert b"combined 2 demonstrations" in res.stderr and b"phase +270.0 deg" in res.stderr
    import json

    saved = json.loads(model.read_text())
    assert [i["input"] for i in saved["provenance"]["inputs"]] == [str(a), str(b)]
    assert saved["diagnostics"]["train_max_error"] < 1e-4  # affine-invariant, no unit
    assert "train_max_error_rad" not in saved["diagnostics"] and "quaternion_order" not in saved
    fast = write_profile(tmp_path / "c.csv", synthetic.stiffness(period_s=1.5).k(t), t)
    res = run("fit", str(a), str(fast), "--method", "spd", "-o", str(tmp_path / "x.json"))
    assert res.returncode == 3 and res.stderr.count(b"\n") == 1
    assert b"periods differ by 33 %" in res.stderr and not (tmp_path / "x.json").exists()


def test_phase_oscillator_follows_a_drifting_rhythm(tmp_path: Path) -> None:
    """A profile whose period drifts from 2 s to 2.3 s over 20 cycles: no fixed period fits it;
    the adaptive oscillator's phase does (its second pass starts locked: no lock-in cycle)."""
    profile = synthetic.stiffness(period_s=2.0)
    t = np.arange(4300) / 100.0
    f0, f1 = 1 / 2.0, 1 / 2.3  # Hz, linearly from the first sample to the last
    phase = 2 * np.pi * (f0 * t + (f1 - f0) * t**2 / (2 * t[-1]))
    demo = write_profile(tmp_path / "drift.csv", profile.at_phase(phase), t)
    fixed, tracked = tmp_path / "fixed.json", tmp_path / "tracked.json"
    res = run("fit", str(demo), "--method", "spd", "--period", "2.15", "-o", str(fixed))
    assert res.returncode == 0, res.stderr
    res = run("fit", str(demo), "--method", "spd", "--phase", "oscillator", "-o", str(tracked))
    assert res.returncode == 0, res.stderr
    import json

    err_fixed = json.loads(fixed.read_text())["diagnostics"]["train_rms_error"]
    saved = json.loads(tracked.read_text())
    err_tracked = saved["diagnostics"]["train_rms_error"]
    assert saved["diagnostics"]["period_source"] == "oscillator"
    assert err_tracked < 0.2 * err_fixed, (err_tracked, err_fixed)  # 0.095 vs 0.71 (one pass: 0.19)
    two = run("fit", str(demo), str(SAMPLE), "--method", "spd", "--phase", "oscillator")
    assert two.returncode == 2 and b"follows one demonstration's drift" in two.stderr


def write_pose_with_stiffness(path: Path, cycles: float) -> Path:
    """A wiping-like motion (2 s period, 100 Hz) with positions and the sample stiffness."""
    from pdmp_cli.core.rotations import quaternion as quat

    t = np.arange(round(cycles * 200)) / 100.0
    k = synthetic.stiffness(period_s=2.0).k(t)
    q = quat.exp(np.column_stack([0.3 * np.sin(np.pi * t), 0.2 * np.cos(np.pi * t), 0 * t]))
    write_profile(path, k, t)
    lines = path.read_text().splitlines()
    rows = [
        f"{a},{w},{x},{y},{z},{0.1 * np.sin(np.pi * ti)},0,0"
        for a, (w, x, y, z), ti in zip(lines[1:], q, t, strict=True)
    ]
    path.write_text("\n".join([lines[0] + ",qw,qx,qy,qz,x,y,z", *rows]) + "\n")
    return path


def test_a_pose_csv_with_stiffness_columns_gives_one_model_for_a_variable_impedance_controller(
    tmp_path: Path,
) -> None:
    """Orientation, position and stiffness columns together: one model; generate writes all of
    them, check verifies the stiffness too; what cannot carry the profile says so."""
    import json

    path = write_pose_with_stiffness(tmp_path / "pose_k.csv", cycles=4)
    model = tmp_path / "m.json"
    res = run("fit", str(path), "--period", "2", "--basis", "100", "-o", str(model))
    assert res.returncode == 0, res.stderr
    assert b"stiffness (affine-invariant) max" in res.stderr
    saved = json.loads(model.read_text())
    assert saved["position"] is not None and saved["stiffness"]["train_max_error"] < 1e-5
    gen = tmp_path / "g.csv"
    assert run("generate", str(model), "--cycles", "2", "-o", str(gen)).returncode == 0
    header = gen.read_text().splitlines()[0]
    assert header == "t,qw,qx,qy,qz,wx,wy,wz,x,y,z,k11,k12,k13,k22,k23,k33,l1,l2,l3"
    table = np.loadtxt(gen, delimiter=",", skiprows=1)
    got = spd.from_mandel(
        table[:, 11:17] * np.where(np.triu_indices(3)[0] == np.triu_indices(3)[1], 1, np.sqrt(2))
    )
    assert float(np.max(spd.distance(got, synthetic.stiffness(period_s=2.0).k(table[:, 0])))) < 1e-5
    check = run("check", str(gen))
    assert check.returncode == 0 and b"stiffness 3 x 3: smallest eigenvalue 150" in check.stdout
    piped = run("check", "-", stdin=gen.read_bytes())
    assert piped.returncode == 0 and b"ok   eigenvalues: l1..ln match" in piped.stdout
    bad = gen.read_text().splitlines()
    cells = bad[5].split(",")
    cells[14] = str(-float(cells[14]))  # k22 negative: not positive definite
    bad[5] = ",".join(cells)
    (tmp_path / "bad.csv").write_text("\n".join(bad) + "\n")
    failed = run("check", str(tmp_path / "bad.csv"))
    assert failed.returncode == 1 and b"FAIL positive definite" in failed.stdout
    assert b"(first at line 6: " in failed.stdout  # the header is line 1
    assert failed.stdout == run(
        "check", "-", stdin=(tmp_path / "bad.csv").read_bytes()
    ).stdout.replace(b"<stdin>", str(tmp_path / "bad.csv").encode())
    tum = run("generate", str(model), "--cycles", "1", "-o", str(tmp_path / "g.tum"))
    assert tum.returncode == 0 and b"carries a stiffness profile; a tum file has no place" in (
        tum.stderr
    )
    only = run("fit", str(path), "--period", "2", "--orientation-only", "-o", str(model))
    assert only.returncode == 0 and b"are ignored (--orientation-only" in only.stderr
    assert "stiffness" not in json.loads(model.read_text())
    res = run("fit", str(path), "--method", "spd", "-o", str(tmp_path / "k.json"))
    assert res.returncode == 0, res.stderr
    assert b"its orientation columns (qw, qx, qy, qz) are not part of an spd model" in res.stderr


def test_follow_plays_the_carried_stiffness_at_the_followed_phase(tmp_path: Path) -> None:
    """pdmp follow of a model carrying a stiffness: every row's stiffness is the profile at the
    phase that row plays (the model's phase 0 is the demonstration's), whatever the lock."""
    demo = write_pose_with_stiffness(tmp_path / "pose_k.csv", cycles=6)
    model = tmp_path / "m.json"
    assert (
        run("fit", str(demo), "--period", "2", "--basis", "100", "-o", str(model)).returncode == 0
    )
    out = tmp_path / "f.csv"
    res = run("follow", str(model), str(demo), "-o", str(out))
    assert res.returncode == 0, res.stderr
    header = out.read_text().splitlines()[0].split(",")
    assert header[-9:] == ["k11", "k12", "k13", "k22", "k23", "k33", "l1", "l2", "l3"]
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    rows, cols = np.triu_indices(3)
    k = np.zeros((len(table), 3, 3))
    k[:, rows, cols] = table[:, -9:-3]
    k[:, cols, rows] = table[:, -9:-3]
    truth = synthetic.stiffness(period_s=2.0).at_phase(table[:, 1])
    assert float(np.max(spd.distance(k, truth))) < 1e-5
    np.testing.assert_allclose(table[:, -3:], np.linalg.eigvalsh(k), rtol=1e-9)
    tum = run("follow", str(model), str(demo), "-o", str(tmp_path / "f.tum"))
    assert tum.returncode == 0 and b"a tum file has no place for it" in tum.stderr
    alone = tmp_path / "k.json"
    assert run("fit", str(SAMPLE), "--method", "spd", "-o", str(alone)).returncode == 0
    refused = run("follow", str(alone), str(demo), "-o", str(tmp_path / "x.csv"))
    assert refused.returncode == 3 and b"no rhythm to follow" in refused.stderr
    assert refused.stderr.count(b"\n") == 1 and not (tmp_path / "x.csv").exists()
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.core.online.follow import Follower
    from pdmp_cli.io import model_json

    est = model_json.estimator_from_model(model_json.loads(alone.read_bytes(), "k.json"))
    with pytest.raises(InputError, match="expected an orientation model"):
        Follower(est)


def test_plot_draws_a_carried_stiffness_with_the_stiffness_flag(tmp_path: Path) -> None:
    import matplotlib.image

    demo = write_pose_with_stiffness(tmp_path / "pose_k.csv", cycles=3)
    model = tmp_path / "m.json"
    assert run("fit", str(demo), "--period", "2", "-o", str(model)).returncode == 0
    fig = tmp_path / "k.png"
    res = run("plot", str(model), "--stiffness", "--demo", str(demo), "-o", str(fig))
    assert res.returncode == 0, res.stderr
    assert matplotlib.image.imread(fig).shape[0] > 1000
    motion = run("plot", str(model), "-o", str(tmp_path / "q.png"))
    assert motion.returncode == 0 and b"--stiffness draws the profile" in motion.stderr
    plain = tmp_path / "w.json"
    assert run("fit", str(REPO / "sample_data" / "wiping.csv"), "-o", str(plain)).returncode == 0
    res = run("plot", str(plain), "--stiffness", "-o", str(tmp_path / "x.png"))
    assert res.returncode == 3 and b"carries no stiffness profile" in res.stderr
    assert not (tmp_path / "x.png").exists()


def _profile(scale: float = 1.0, seconds: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(int(seconds * 100)) / 100.0
    return t, scale * synthetic.stiffness(period_s=2.0).k(t)


@pytest.mark.parametrize("scale", [1e-12, 1e-200, 1e3])
def test_the_scale_of_a_profile_does_not_matter(tmp_path: Path, scale: float) -> None:
    """The affine-invariant metric is scale-free, and so are the fit, the output and check:
    at 1e-200 generate had written all-zero matrices, at 1e-12 check failed pdmp's output."""
    t, k = _profile(scale)
    demo = write_profile(tmp_path / "p.csv", k, t)
    model = tmp_path / "m.json"
    assert run("fit", str(demo), "--method", "spd", "-o", str(model)).returncode == 0
    out = run("generate", str(model), "--cycles", "1")
    assert out.returncode == 0
    assert run("check", "-", stdin=out.stdout).returncode == 0
    table = np.loadtxt(out.stdout.decode().splitlines()[1:], delimiter=",")
    got = spd.from_upper(table[:, 1:7], 3)
    truth = synthetic.stiffness(period_s=2.0).k(table[:, 0]) * scale
    assert float(np.max(spd.distance(got, truth))) < 1e-5


def test_a_profile_too_large_for_a_model_file_says_so(tmp_path: Path) -> None:
    t, k = _profile(1e200)
    res = run("fit", str(write_profile(tmp_path / "p.csv", k, t)), "--method", "spd")
    err = res.stderr.decode()
    assert res.returncode == 3 and "more than the 1e+09 a model file holds" in err, err
    assert "larger unit" in err
    assert "degenerate" not in err


def test_bad_cells_duplicates_and_outliers_are_named(tmp_path: Path) -> None:
    t, k = _profile()
    base = write_profile(tmp_path / "p.csv", k, t).read_text().splitlines()
    twice = [base[0] + ",K11", *(row + "," + row.split(",")[1] for row in base[1:])]
    (tmp_path / "twice.csv").write_text("\n".join(twice) + "\n")
    res = run("fit", str(tmp_path / "twice.csv"), "--method", "spd")
    assert res.returncode == 3 and b"'k11' and 'K11' name the same matrix entry" in res.stderr
    hole = list(base)
    cells = hole[11].split(",")
    hole[11] = ",".join([cells[0], cells[1], "", *cells[3:]])
    (tmp_path / "hole.csv").write_text("\n".join(hole) + "\n")
    res = run("fit", str(tmp_path / "hole.csv"), "--method", "spd")
    err = res.stderr.decode()
    assert res.returncode == 3 and "line 12: column k12" in err and "an empty or NaN cell" in err
    assert "np.float64" not in err
    res = run("fit", str(tmp_path / "hole.csv"), "--method", "spd", "--drop-invalid")
    assert res.returncode == 0 and b"dropped 1 of 600 rows with a missing" in res.stderr
    big = list(base)
    big[101] = ",".join([big[101].split(",")[0], "1e300", "0", "0", "1e300", "0", "1e300"])
    (tmp_path / "big.csv").write_text("\n".join(big) + "\n")
    res = run("fit", str(tmp_path / "big.csv"), "--method", "spd", "--period", "2")
    assert res.returncode == 3 and b"line 102: the matrix's size" in res.stderr
    assert b"an outlier" in res.stderr
    res = run("fit", str(tmp_path / "big.csv"), "--method", "spd", "--drop-invalid", "-o", "-")
    assert res.returncode == 0 and b"outlier in size" in res.stderr
    shown = run("inspect", str(tmp_path / "hole.csv")).stdout.decode()
    assert "600 samples of 3 x 3 matrices" in shown and "1 row(s) with a missing" in shown


def test_a_profile_that_does_not_repeat_at_its_period_is_warned(tmp_path: Path) -> None:
    """A stiffness profile of a 3 s period carried by a 2 s motion (training error 0.49, its
    own spread 0.49) fitted without a word; so did a profile fitted at a wrong --period."""
    t = np.arange(1200) / 100.0
    q = synthetic.wiping(period_s=2.0).q_wxyz(t)
    for period, warned in ((3.0, True), (2.0, False)):
        k = synthetic.stiffness(period_s=period).k(t)
        rows = [
            ",".join(
                repr(float(v))
                for v in [ti, *qi, m[0, 0], m[0, 1], m[0, 2], m[1, 1], m[1, 2], m[2, 2]]
            )
            for ti, qi, m in zip(t, q, k, strict=True)
        ]
        demo = tmp_path / f"carried{period:g}.csv"
        demo.write_text("t,qw,qx,qy,qz,k11,k12,k13,k22,k23,k33\n" + "\n".join(rows) + "\n")
        res = run("fit", str(demo), "-o", str(tmp_path / "m.json"))
        assert res.returncode == 0
        assert (b"does not repeat at the motion's period" in res.stderr) is warned
    t, k = _profile()
    demo = write_profile(tmp_path / "p.csv", k, t)
    res = run("fit", str(demo), "--method", "spd", "--period", "2.6", "-o", "-")
    assert res.returncode == 0 and b"does not repeat at this period" in res.stderr
    res = run("fit", str(demo), "--method", "spd", "-o", "-")
    assert b"warning" not in res.stderr


def test_a_profile_s_times_follow_the_time_unit_rule(tmp_path: Path) -> None:
    """Epoch milliseconds read as seconds had given a 2000 s period, exit 0, and --time-unit
    was refused for --method spd; relative ns as floats were 'degenerate'."""
    t, k = _profile()
    epoch = write_profile(tmp_path / "ms.csv", k, 1.7e12 + 1e3 * t)
    res = run("fit", str(epoch), "--method", "spd", "-o", str(tmp_path / "m.json"))
    assert res.returncode == 0 and b"as Unix ms" in res.stderr and b"period 2 s" in res.stderr
    relative = write_profile(tmp_path / "ns.csv", k, 1e9 * t)
    res = run("fit", str(relative), "--method", "spd", "-o", str(tmp_path / "n.json"))
    assert res.returncode == 3 and b"the period would be 2e+09 s" in res.stderr
    res = run("fit", str(relative), "--method", "spd", "--time-unit", "ns", "-o", "-")
    assert res.returncode == 0 and b"period 2 s" in res.stderr


def test_an_entry_given_twice_that_disagrees_is_refused(tmp_path: Path) -> None:
    t, k = _profile()
    rows = write_profile(tmp_path / "p.csv", k, t).read_text().splitlines()
    bent = [rows[0] + ",k21", *(r + "," + repr(float(r.split(",")[2]) + 500.0) for r in rows[1:])]
    (tmp_path / "k21.csv").write_text("\n".join(bent) + "\n")
    res = run("fit", str(tmp_path / "k21.csv"), "--method", "spd")
    assert res.returncode == 3 and b"line 2: the matrix is not symmetric" in res.stderr
    same = [rows[0] + ",k21", *(r + "," + r.split(",")[2] for r in rows[1:])]
    (tmp_path / "same.csv").write_text("\n".join(same) + "\n")
    assert run("fit", str(tmp_path / "same.csv"), "--method", "spd", "-o", "-").returncode == 0
