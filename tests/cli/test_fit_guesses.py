"""What ``pdmp fit`` guesses, and what it says when a guess of the user's looks wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cli.test_follow_cli import run
from tests.conftest import REPO


@pytest.mark.parametrize("period", ["0.75", "0.4"])
def test_a_wrong_period_is_blamed_not_the_data(tmp_path: Path, period: str) -> None:
    """The 0.8 s shaking sample with --period 0.75 or 0.4: pdmp's own estimate fits over 100x
    better, and the warning says so instead of suggesting the data drifts."""
    demo = str(REPO / "sample_data" / "shaking.csv")
    res = run("fit", demo, "--period", period, "-o", str(tmp_path / "m.json"))
    err = res.stderr.decode()
    assert res.returncode == 0, err
    assert f"the given period, {period} s, fits" in err and "pdmp's own estimate, 0.8" in err
    assert "no fixed-period model does better" not in err
    right = run("fit", demo, "--period", "0.8", "-o", str(tmp_path / "m.json"))
    assert b"warning" not in right.stderr


def _write_rows(path: Path, stamps: list[str]) -> Path:
    import numpy as np

    from pdmp_cli import synthetic

    t = np.arange(len(stamps)) / 100.0
    q = synthetic.wiping(period_s=2.0).q_wxyz(t)
    rows = "".join(
        f"{s},{a:.9f},{b:.9f},{c:.9f},{d:.9f}\n" for s, (a, b, c, d) in zip(stamps, q, strict=True)
    )
    path.write_text("t,qw,qx,qy,qz\n" + rows)
    return path


def test_float_epoch_nanoseconds_are_read_as_such_and_said(tmp_path: Path) -> None:
    """1.7e18 written as a float is only ns since 1970: read so on every path, with a note."""
    demo = _write_rows(tmp_path / "ns.csv", [f"{1.7e18 + i * 1e7:.1f}" for i in range(1000)])
    note = "read the times of column 't' as Unix ns"
    for args in (["fit", str(demo), "-o", str(tmp_path / "m.json")], ["phase", str(demo)]):
        res = run(*args)
        assert res.returncode == 0 and note in res.stderr.decode(), res.stderr.decode()
    assert b"period 2 s" in run("phase", str(demo)).stdout
    shown = run("inspect", str(demo)).stdout.decode()
    assert "10 s" not in shown and "9.99 s" in shown and f"note: {note}" in shown
    piped = run("follow", str(tmp_path / "m.json"), stdin=demo.read_bytes())
    assert piped.returncode == 0 and note in piped.stderr.decode()
    assert piped.stdout == run("follow", str(tmp_path / "m.json"), str(demo)).stdout


def test_a_period_of_years_is_refused_as_a_unit_problem(tmp_path: Path) -> None:
    """Relative float ns read as seconds make samples 1e7 s apart: refused, naming the unit."""
    demo = _write_rows(tmp_path / "rel.csv", [f"{i * 1e7:.1f}" for i in range(1000)])
    for args in (["fit", str(demo), "-o", str(tmp_path / "m.json")], ["phase", str(demo)]):
        res = run(*args)
        err = res.stderr.decode()
        assert res.returncode == 3 and "the period would be 2e+09 s" in err and "--time-unit" in err
    assert not (tmp_path / "m.json").exists()
    ok = run("fit", str(demo), "--time-unit", "ns", "-o", str(tmp_path / "m.json"))
    assert ok.returncode == 0 and b"period 2 s" in ok.stderr


def test_times_with_too_few_digits_are_counted_and_named(tmp_path: Path) -> None:
    demo = _write_rows(tmp_path / "e.csv", [f"{1.7e18 + i * 1e7:.6e}" for i in range(1000)])
    shown = run("inspect", str(demo)).stdout.decode()
    assert "999 row(s) with a time not after the previous row's" in shown
    res = run("fit", str(demo), "-o", str(tmp_path / "m.json"))
    err = res.stderr.decode()
    assert res.returncode == 3 and "too few digits" in err and err.count("\n") == 1


def test_a_copy_of_a_demonstration_counts_once(tmp_path: Path) -> None:
    """The same data under two names (a copy: one SHA-256) is used once, said in a note, and
    gives the model the one file gives (combined, harmonics had jumped from 2 to 23)."""
    import json
    import shutil

    first = tmp_path / "a.csv"
    shutil.copy(REPO / "sample_data" / "shaking.csv", first)
    shutil.copy(first, tmp_path / "copy.csv")
    both = run("fit", str(first), str(tmp_path / "copy.csv"), "-o", str(tmp_path / "ab.json"))
    err = both.stderr.decode()
    assert both.returncode == 0 and "copy.csv is the same data as" in err and "used once" in err
    one = run("fit", str(first), "-o", str(tmp_path / "a.json"))
    assert one.returncode == 0
    a, ab = (json.loads((tmp_path / n).read_text()) for n in ("a.json", "ab.json"))
    assert ab["state"] == a["state"]
    listed = [i["input"] for i in ab["provenance"]["inputs"]]
    assert listed == [str(first), str(tmp_path / "copy.csv")]  # the copy is on record


def _wiping_lines() -> list[str]:
    return (REPO / "sample_data" / "wiping.csv").read_text().splitlines()


def test_messages_say_what_is_wrong(tmp_path: Path) -> None:
    """Each of these was refused for another reason than its own."""
    import numpy as np

    lines = _wiping_lines()
    rng = np.random.default_rng(1)
    noise = rng.normal(size=(2000, 4))
    noise /= np.linalg.norm(noise, axis=1)[:, None]
    body = "".join(
        f"{i / 100:.2f},{a:.9f},{b:.9f},{c:.9f},{d:.9f}\n" for i, (a, b, c, d) in enumerate(noise)
    )
    cases = {
        "noise.csv": ("t,qw,qx,qy,qz\n" + body, ["--period", "2"], "does not repeat at the period"),
        "xX.csv": (
            "t,qw,qx,qy,qz,x,y,z,X\n" + "".join(f"{row},0,0,0,0\n" for row in lines[1:]),
            [],
            "columns 'x' and 'X' name the same position axis",
        ),
        "joined.csv": (
            "\n".join(lines + lines) + "\n",
            [],
            f"line {len(lines) + 1} repeats the header",
        ),
    }
    for name, (text, args, message) in cases.items():
        (tmp_path / name).write_text(text)
        res = run("fit", str(tmp_path / name), *args, "-o", str(tmp_path / "m.json"))
        err = res.stderr.decode()
        assert res.returncode == 3 and message in err and err.count("\n") == 1, err
        assert "a crank turning" not in err and "quaternion component" not in err
        assert "missing" not in err
    assert not (tmp_path / "m.json").exists()


def test_a_number_too_long_for_a_time_is_named(tmp_path: Path) -> None:
    lines = _wiping_lines()
    model = tmp_path / "m.json"
    assert run("fit", str(REPO / "sample_data" / "wiping.csv"), "-o", str(model)).returncode == 0
    rows = "\n".join([*lines[:50], "1" * 400 + ",1,0,0,0"]) + "\n"
    res = run("follow", str(model), stdin=rows.encode())
    err = res.stderr.decode()
    assert res.returncode == 3 and "line 51: time '111111111111'... (400 characters)" in err
    assert "too large for a number" in err and "inf" not in err


def test_a_stream_of_relative_nanoseconds_is_named_a_unit_problem(tmp_path: Path) -> None:
    """Floats 1e7 apart read as seconds: follow had refused each row as a bad stamp (and
    --drop-invalid dropped them all); it names the unit at the first step."""
    demo = _write_rows(tmp_path / "rel.csv", [f"{i * 1e7:.1f}" for i in range(400)])
    res = run("follow", "--learn", "-", stdin=demo.read_bytes())
    err = res.stderr.decode()
    assert res.returncode == 3 and "line 3: the first two rows are 1e+07 s apart" in err
    assert "--time-unit ns" in err
    assert "--time-unit ns" in run("inspect", str(demo)).stdout.decode()
