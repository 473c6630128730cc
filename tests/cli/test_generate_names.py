"""What ``pdmp generate`` names: a recording's topic is a ROS topic name (an empty or spaced one
wrote a bag nothing reads back), and its summary counts cycles in words."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "tests" / "data" / "wiping_rmp_v1.json"


def _generate(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "generate", str(MODEL), *args],
        capture_output=True,
        text=True,
        cwd=cwd,
    )


@pytest.mark.parametrize("topic", ["", "bad topic", "/a//b", "/x/"])
@pytest.mark.parametrize("out", ["o.bag", "o.mcap"])
def test_a_recording_topic_must_be_a_topic_name(tmp_path: Path, topic: str, out: str) -> None:
    res = _generate("--topic", topic, "-o", out, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert res.stderr.startswith("pdmp: error: Invalid value for --topic: expected a ROS 2 topic")
    assert not (tmp_path / out).exists()


def test_the_written_topic_reads_back(tmp_path: Path) -> None:
    assert _generate("--topic", "ee_target", "-o", "o.bag", cwd=tmp_path).returncode == 0
    res = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", "inspect", "o.bag"],
        capture_output=True, text=True, cwd=tmp_path,
    )  # fmt: skip
    assert res.returncode == 0 and "ee_target" in res.stdout


@pytest.mark.parametrize(("cycles", "words"), [("1", "(1 cycle of 2 s"), ("2.5", "(2.5 cycles of")])
def test_the_summary_counts_cycles_in_words(tmp_path: Path, cycles: str, words: str) -> None:
    res = _generate("--cycles", cycles, "-o", "g.csv", cwd=tmp_path)
    assert res.returncode == 0 and words in res.stderr, res.stderr
