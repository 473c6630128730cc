"""The format tables: TUM output read back (by pdmp and by evo), unknown suffixes refused, the
README's format tables and ``--format`` choices derived from the tables."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pdmp_cli.core.errors import InputError
from pdmp_cli.io.formats import INPUT_FORMATS, READERS, WRITERS, formats_markdown, writer_for
from tests.conftest import REPO

SAMPLE_BAG = REPO / "sample_data" / "wiping.bag"
POSE_MODEL = REPO / "tests" / "data" / "wiping_pose_qp_v1.json"


def pdmp(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdmp_cli", *args], capture_output=True, text=True, cwd=cwd
    )


def read_tum(path: Path) -> np.ndarray:
    lines = path.read_text().splitlines()
    assert lines[0] == "# timestamp tx ty tz qx qy qz qw"
    table = np.array([[float(v) for v in line.split(" ")] for line in lines[1:]])
    assert table.shape[1] == 8
    return table


def test_generate_writes_tum_equal_to_its_csv(tmp_path: Path) -> None:
    csv, tum = tmp_path / "g.csv", tmp_path / "g.tum"
    assert pdmp("generate", str(POSE_MODEL), "--cycles", "2", "-o", str(csv)).returncode == 0
    res = pdmp("generate", str(POSE_MODEL), "--cycles", "2", "-o", str(tum), "--stamp-start", "5")
    assert res.returncode == 0, res.stderr
    ref = np.loadtxt(csv, delimiter=",", skiprows=1)  # t,qw,qx,qy,qz,wx,wy,wz,x,y,z
    got = read_tum(tum)
    np.testing.assert_allclose(got[:, 0], 5.0 + ref[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(got[:, 1:4], ref[:, 8:11])  # positions
    np.testing.assert_array_equal(got[:, 4:8], ref[:, [2, 3, 4, 1]])  # x y z w


def test_ingest_writes_tum_that_pdmp_reads_back_unchanged(tmp_path: Path) -> None:
    csv, tum, back = tmp_path / "d.csv", tmp_path / "d.tum", tmp_path / "back.csv"
    for out in (csv, tum):
        res = pdmp("ingest", str(SAMPLE_BAG), "--topic", "/ee_pose", "-o", str(out))
        assert res.returncode == 0, res.stderr
    assert pdmp("ingest", str(tum), "-o", str(back)).returncode == 0
    a = np.loadtxt(csv, delimiter=",", skiprows=1)
    b = np.loadtxt(back, delimiter=",", skiprows=1)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_an_orientation_only_tum_has_zero_positions(tmp_path: Path) -> None:
    tum = tmp_path / "o.tum"
    res = pdmp("ingest", str(REPO / "sample_data" / "shaking.csv"), "-o", str(tum))
    assert res.returncode == 0, res.stderr
    assert np.all(read_tum(tum)[:, 1:4] == 0.0)


def test_evo_reads_the_tum_file(tmp_path: Path) -> None:
    evo = shutil.which("evo_traj")
    if evo is None:
        pytest.skip("evo is not installed (pip install '.[test]' installs it)")
    tum = tmp_path / "g.tum"
    assert pdmp("generate", str(POSE_MODEL), "--cycles", "1", "-o", str(tum)).returncode == 0
    env = {**os.environ, "MPLBACKEND": "Agg", "HOME": str(tmp_path)}
    res = subprocess.run(
        [evo, "tum", str(tum), "--full_check"], capture_output=True, text=True, env=env
    )
    assert res.returncode == 0, res.stdout + res.stderr
    assert "\tnr. of poses\t400\n" in res.stdout and "\tduration (s)\t1.995\n" in res.stdout
    for check in ("SE(3) conform", "quaternions", "timestamps"):
        line = next(ln for ln in res.stdout.splitlines() if ln.strip().startswith(check))
        assert line.split("\t")[-1].strip() in ("yes", "ok"), line


@pytest.mark.parametrize("name", ["out.json", "out.db3", "out.xyz", "out.CSVX"])
@pytest.mark.parametrize("command", ["generate", "ingest"])
def test_an_unknown_output_suffix_is_refused(tmp_path: Path, name: str, command: str) -> None:
    source = str(POSE_MODEL) if command == "generate" else str(REPO / "sample_data" / "shaking.csv")
    res = pdmp(command, source, "-o", name, cwd=tmp_path)
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "does not write" in res.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("path", "writer"),
    [
        (None, "csv"),
        ("-", "csv"),
        ("a.csv", "csv"),
        ("a.TXT", "csv"),
        ("/dev/stdout", "csv"),
        ("a.tum", "tum"),
        ("a.mcap", "mcap"),
        ("a.bag", "bag"),
        ("dir/", "folder"),
    ],
)
def test_writer_from_the_name(path: str | None, writer: str) -> None:
    assert writer_for(path).name == writer


def test_writer_refuses_unknown_suffix() -> None:
    with pytest.raises(InputError, match=r"does not write '\.json'"):
        writer_for("m.json")


def test_every_writer_function_exists() -> None:
    for writer in WRITERS.values():
        assert callable(writer.load())


def test_format_choices_come_from_the_reader_table() -> None:
    from pdmp_cli.cli.options import InputFormat
    from pdmp_cli.io.sources import FORMATS

    assert INPUT_FORMATS == ("auto", *READERS) == FORMATS
    assert [f.value for f in InputFormat] == list(INPUT_FORMATS)


def test_readme_format_tables_are_generated() -> None:
    from tests.conftest import documents

    readme = documents()
    block = readme.split("<!-- formats:start -->\n")[1].split("<!-- formats:end -->")[0]
    assert block == formats_markdown()
