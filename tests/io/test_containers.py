"""The container table: every kind of input file carries its own recognition, reading and
inspection (``CONTAINERS``); ``sources`` knows none of them by name, so a new kind is one entry
and the module of its functions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pdmp_cli as pdmp
from pdmp_cli import synthetic
from pdmp_cli.io import formats, sources
from pdmp_cli.io.formats import CONTAINERS, READERS, Container

MAGIC = b"PDMPJSONL\n"
ROOT = Path(__file__).resolve().parents[2]


def read_jsonl(source, opts, progress=None) -> sources.Samples:
    """A test container: ``PDMPJSONL`` then one ``{"t": ns, "q": [w, x, y, z]}`` per line."""
    assert source.path is not None
    rows = [json.loads(line) for line in source.path.read_bytes()[len(MAGIC) :].splitlines()]
    t = np.array([r["t"] for r in rows], dtype=np.int64)
    q = np.array([r["q"] for r in rows], dtype=float)
    return sources.Samples(t, q, None, what=f"{len(rows)} JSON lines")


def inspect_jsonl(source, opts) -> dict:
    return {"file": source.name, "format": "jsonl", "lines": len(read_jsonl(source, opts).t)}


@pytest.fixture
def jsonl(monkeypatch: pytest.MonkeyPatch) -> Container:
    entry = Container(
        "jsonl",
        ((MAGIC, ".jsonl"),),
        folder=False,
        whole=False,
        read=f"{__name__}:read_jsonl",
        inspect=f"{__name__}:inspect_jsonl",
    )
    monkeypatch.setitem(CONTAINERS, "jsonl", entry)
    return entry


def _write(path: Path) -> tuple[np.ndarray, np.ndarray]:
    motion = synthetic.shaking(period_s=1.0)
    t = np.arange(400) * 0.01
    q = motion.q_wxyz(t)
    lines = [
        json.dumps({"t": round(s * 1e9), "q": list(map(float, r))})
        for s, r in zip(t, q, strict=True)
    ]
    path.write_bytes(MAGIC + "\n".join(lines).encode())
    return t, q


def test_a_new_container_is_read_through_its_entry(tmp_path: Path, jsonl: Container) -> None:
    path = tmp_path / "demo.data"  # a suffix the entry does not read by: linked as .jsonl
    t, q = _write(path)
    assert sources.detect(path.read_bytes()[:16], path) == "jsonl"
    traj = pdmp.read_trajectory(path)
    np.testing.assert_allclose(traj.t_s, t, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(traj.q_wxyz * q, axis=1)), 1.0, atol=1e-12)
    assert "read 400 samples from 400 JSON lines" in traj.notes
    source = sources.open_source(str(path))
    try:
        assert source.path is not None and source.path.suffix == ".jsonl"
        assert sources.inspect_source(source, sources.ReadOptions()) == {
            "file": str(path),
            "format": "jsonl",
            "lines": 400,
        }
    finally:
        source.cleanup()


def test_stdin_is_spooled_with_the_entrys_suffix(tmp_path: Path, jsonl: Container) -> None:
    import subprocess
    import sys

    path = tmp_path / "demo.jsonl"
    _write(path)
    code = (
        f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
        "import tests.io.test_containers as m; "
        "from pdmp_cli.io.formats import CONTAINERS; from pdmp_cli.io import sources; "
        "CONTAINERS['jsonl'] = m.formats.Container('jsonl', ((m.MAGIC, '.jsonl'),), "
        "folder=False, whole=False, read='tests.io.test_containers:read_jsonl', "
        "inspect='tests.io.test_containers:inspect_jsonl'); "
        "s = sources.open_source('-'); print(s.kind, s.path.suffix, "
        "len(sources.load_trajectory(s, sources.ReadOptions()).t_s)); s.cleanup()"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], input=path.read_bytes(), capture_output=True, check=True
    )
    assert out.stdout.split() == [b"jsonl", b".jsonl", b"400"]


def test_every_reader_names_a_container_and_every_container_its_functions() -> None:
    assert {r.container for r in READERS.values()} <= set(CONTAINERS)
    fallback = [c.name for c in CONTAINERS.values() if not c.magic]
    assert fallback == ["text"]  # exactly one takes what no magic claims
    for container in CONTAINERS.values():
        assert callable(container.load("read")) and callable(container.load("inspect"))
        if not container.whole:
            assert container.magic  # opened by path: a suffix to name a spooled stdin by
    assert formats.CONTAINERS is CONTAINERS


def test_a_file_whose_suffix_names_another_magic_is_read_by_its_magic(tmp_path: Path) -> None:
    bag = tmp_path / "recording.db3"  # a ROS 1 bag under the sqlite suffix
    bag.write_bytes((ROOT / "sample_data" / "wiping.bag").read_bytes())
    traj = pdmp.read_trajectory(bag, topic="/ee_pose")
    assert len(traj) == 1200


@pytest.mark.parametrize(
    ("sample", "fmt", "noun"),
    [("wiping.bag", "mcap", "an MCAP file"), ("wiping.csv", "bag", "a ROS bag")],
)
def test_stdin_given_another_format_is_refused(sample: str, fmt: str, noun: str) -> None:
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "fit", "-", "--format", fmt, "--period", "2"],
        input=(ROOT / "sample_data" / sample).read_bytes(),
        capture_output=True,
    )
    assert res.returncode == 3
    assert res.stderr.decode() == (
        f"pdmp: error: <stdin>: --format {fmt} given, but the input is not {noun}\n"
    )
