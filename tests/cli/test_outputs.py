"""Outputs that never lie: stdout write errors, odd ``-o`` targets, permissions, signals.

Every failure is one line on stderr and a non-zero exit; no truncated file is renamed into place,
no device or link is replaced, no temporary file is left behind.
"""

from __future__ import annotations

import os
import resource
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import REPO

PDMP = [sys.executable, "-m", "pdmp_cli"]
MODEL = REPO / "tests" / "data" / "shaking_qp_v1.json"
LONG = ["--cycles", "100"]  # 20,000 rows, ~1.1 MB


def run(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([*PDMP, *args], capture_output=True, timeout=300, **kwargs)


def one_line(err: bytes) -> str:
    text = err.decode()
    assert text.count("\n") == 1 and "Traceback" not in text, text
    return text


def _file_limit(nbytes: int):
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))

    return limit


def test_a_file_size_limit_on_stdout_is_an_error_not_a_short_file(tmp_path: Path) -> None:
    out = tmp_path / "out.csv"
    with open(out, "wb") as fh:
        res = subprocess.run(
            [*PDMP, "generate", str(MODEL), *LONG],
            stdout=fh,
            stderr=subprocess.PIPE,
            preexec_fn=_file_limit(50_000),
            timeout=300,
        )
    assert res.returncode == 74
    err = one_line(res.stderr)
    lines = out.read_bytes().count(b"\n")
    assert f"write failed after {lines} complete line(s): File too large" in err
    assert "generated" not in err  # no summary claiming rows that were not written


def test_a_file_size_limit_on_an_output_file_leaves_nothing(tmp_path: Path) -> None:
    res = subprocess.run(
        [*PDMP, "generate", str(MODEL), *LONG, "-o", str(tmp_path / "out.csv")],
        capture_output=True,
        preexec_fn=_file_limit(50_000),
        timeout=300,
    )
    assert res.returncode == 74
    assert "out.csv: cannot write: File too large" in one_line(res.stderr)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full on this system")
def test_a_full_disk_on_stdout_is_an_error() -> None:
    with open("/dev/full", "wb") as full:
        res = subprocess.run(
            [*PDMP, "generate", str(MODEL)], stdout=full, stderr=subprocess.PIPE, timeout=300
        )
    assert res.returncode == 74
    assert "No space left on device" in one_line(res.stderr)


def test_a_closed_stdout_is_an_error() -> None:
    res = subprocess.run(
        [*PDMP, "generate", str(MODEL)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    assert res.returncode == 0  # the control: /dev/null takes it
    res = subprocess.run(
        ["bash", "-c", f"{sys.executable} -m pdmp_cli generate {MODEL} >&-"],
        capture_output=True,
        timeout=300,
    )
    assert res.returncode == 74
    assert "standard output is closed" in one_line(res.stderr)


PIPE_TO_HEAD = (
    "{python} -m pdmp_cli generate {model} --cycles 1000 | head -1; exit ${{PIPESTATUS[0]}}"
)


def test_a_closed_pipe_is_quiet() -> None:
    res = subprocess.run(
        ["bash", "-c", PIPE_TO_HEAD.format(python=sys.executable, model=MODEL)],
        capture_output=True,
        timeout=300,
    )
    assert res.returncode == 141 and res.stderr == b""


def test_output_to_a_character_device_writes_into_it() -> None:
    before = os.stat("/dev/null")
    res = run("generate", str(MODEL), "-o", "/dev/null")
    after = os.stat("/dev/null")
    try:
        assert res.returncode == 0, res.stderr
        assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    finally:
        if not stat.S_ISCHR(os.stat("/dev/null").st_mode) and os.geteuid() == 0:
            os.unlink("/dev/null")  # repair what a regression destroyed
            os.mknod("/dev/null", 0o666 | stat.S_IFCHR, os.makedev(1, 3))


def test_output_to_a_fifo_streams_into_it(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    res = run("generate", str(MODEL), "-o", str(fifo))
    data, _ = reader.communicate(timeout=60)
    assert res.returncode == 0, res.stderr
    assert data.startswith(b"t,qw,qx,qy,qz") and data.count(b"\n") == 201
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_output_through_a_symlink_replaces_its_target_and_keeps_the_mode(tmp_path: Path) -> None:
    target = tmp_path / "target.csv"
    target.write_text("old\n")
    target.chmod(0o600)
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    res = run("generate", str(MODEL), "-o", str(link))
    assert res.returncode == 0, res.stderr
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text().startswith("t,qw")
    assert stat.S_IMODE(target.stat().st_mode) == 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.csv", "target.csv"]


def test_a_read_only_file_is_not_replaced(tmp_path: Path) -> None:
    out = tmp_path / "keep.csv"
    out.write_text("keep\n")
    out.chmod(0o444)
    res = run("generate", str(MODEL), "-o", str(out))
    assert res.returncode == 3
    assert "read-only" in one_line(res.stderr)
    assert out.read_text() == "keep\n"


@pytest.mark.parametrize("target", ["", ".", "DIR"])
def test_a_directory_or_empty_name_is_refused(tmp_path: Path, target: str) -> None:
    (tmp_path / "DIR").mkdir()
    res = run("generate", str(MODEL), "-o", target, cwd=tmp_path)
    assert res.returncode in (2, 3)
    one_line(res.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["DIR"]
    assert list((tmp_path / "DIR").iterdir()) == []


def test_a_long_but_legal_name_is_written_and_an_overlong_one_refused(tmp_path: Path) -> None:
    legal = "a" * 245 + ".csv"  # 249 bytes: its ".<name>.XXXXXXXX.tmp.csv" would not fit
    res = run("generate", str(MODEL), "-o", legal, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert [p.name for p in tmp_path.iterdir()] == [legal]
    res = run("generate", str(MODEL), "-o", "b" * 300 + ".csv", cwd=tmp_path)
    assert res.returncode == 3
    assert "file name too long" in one_line(res.stderr).lower()


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_sigterm_and_sighup_remove_temporary_files(tmp_path: Path, sig: int, code: int) -> None:
    proc = subprocess.Popen(
        [*PDMP, "generate", str(MODEL), "--cycles", "200000", "-o", str(tmp_path / "o.csv")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.time() + 60
    while not any(p.name.startswith(".o.csv") for p in tmp_path.iterdir()):
        assert time.time() < deadline, "the temporary file never appeared"
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err.decode()
    assert f"stopped by {signal.Signals(sig).name}; no output written" in one_line(err)
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_while_streaming_to_stdout_says_rows_went_out(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [*PDMP, "generate", str(MODEL), "--cycles", "200000"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None
    # Rows have gone out: stdout is written in 1 MB pieces and counted when a piece's write
    # returns, so after 3 MB at least two pieces are counted (after 1 MB the signal could land
    # between the first write and its count: seen once in CI).
    proc.stdout.read(3 << 20)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    text = one_line(err)
    assert "line(s) had gone to stdout, the output is incomplete" in text
    assert "no output written" not in text


def test_names_from_files_cannot_drive_the_terminal(tmp_path: Path) -> None:
    """A topic named with escape sequences or a newline is printed escaped, in an
    error and in ``pdmp inspect``, never as a control sequence or a forged second line."""
    import numpy as np

    from pdmp_cli.io.bagwriter import Series, write_recording

    evil = "/pose\x1b[2J\x1b]0;PWNED\x07\npdmp: error: forged"
    t = np.arange(50, dtype=np.int64) * 10_000_000 + 1_700_000_000_000_000_000
    q = np.tile([1.0, 0.0, 0.0, 0.0], (50, 1))
    bag = write_recording(
        tmp_path / "evil.bag", "ros1", [Series(evil, "geometry_msgs/msg/PoseStamped", t, q, None)]
    )
    res = run("ingest", str(bag), "--topic", "/nope")
    assert res.returncode == 3
    err = one_line(res.stderr)
    assert "\x1b" not in err and "\x07" not in err and "\\x1b[2J" in err
    out = run("inspect", str(bag))
    assert out.returncode == 0, out.stderr
    text = out.stdout.decode()
    assert "\x1b" not in text and "\x07" not in text
    assert not any(line.startswith("pdmp: error: forged") for line in text.splitlines())


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["generate", "/dev/zero"], "/dev/zero: not a regular file"),
        (["plot", "/dev/zero", "-o", "f.png"], "expected a model or trajectory to plot"),
        (["fit", "demo.csv", "--config", "/dev/zero"], "expected a YAML config, or - for stdin"),
        (["generate", "FIFO"], "FIFO: not a regular file (a device or a pipe)"),
        (["fit", "DIR"], "a folder without metadata.yaml is not a ROS 2 bag"),
        (["fit", "demo.csv", "--config", "big.yaml"], "more than a YAML config can be (1048576"),
    ],
)
def test_inputs_that_would_hang_or_run_away_are_refused_before_reading(
    tmp_path: Path, args: list[str], message: str
) -> None:
    """/dev/zero as a model, a FIFO with no writer, a large folder as DEMO and an
    oversized config are refused at once (each would hang, exhaust memory or take minutes)."""
    (tmp_path / "m.json").write_text(MODEL.read_text())
    (tmp_path / "demo.csv").write_text((REPO / "sample_data" / "wiping.csv").read_text())
    (tmp_path / "big.yaml").write_text(" " * 2_000_000)
    (tmp_path / "DIR").mkdir()
    os.mkfifo(tmp_path / "FIFO")
    res = run(*args, cwd=tmp_path)
    assert res.returncode == 3
    assert message in one_line(res.stderr)


@pytest.mark.parametrize(
    "args",
    [
        ["fit", "-"],
        ["fit", "-", "--online"],
        ["ingest", "-"],
        ["check", "-"],
        ["phase", "-"],
        ["generate", "-"],
        ["plot", "-", "-o", "x.png"],
    ],
    ids=lambda a: " ".join(a),
)
def test_a_closed_stdin_is_one_line_not_an_internal_error(args: list[str], tmp_path: Path) -> None:
    res = subprocess.run(
        [sys.executable, "-m", "pdmp_cli", *args],
        capture_output=True,
        cwd=tmp_path,
        preexec_fn=lambda: os.close(0),  # fd 0 closed, as the shell's `<&-`
        timeout=60,
    )
    assert res.returncode == 3, res.stderr
    assert res.stderr.decode().strip() == (
        "pdmp: error: <stdin>: standard input is closed; give a file, or pipe the data in "
        "(... | pdmp ...)"
    )


def _read_only_mount(tmp_path: Path) -> list[str] | None:
    """A command prefix that runs a command with ``tmp_path/ro`` a read-only tmpfs (a user and
    mount namespace: no root needed), or None where the kernel does not allow one."""
    import shutil

    ro = tmp_path / "ro"
    ro.mkdir()
    unshare = shutil.which("unshare")
    if unshare is None:
        return None
    probe = subprocess.run(
        [unshare, "-rm", "sh", "-c", f"mount -t tmpfs -o ro,size=1m tmpfs {ro} && touch {ro}/x"],
        capture_output=True,
        text=True,
    )
    if "Read-only file system" not in probe.stderr:
        return None
    return [
        unshare,
        "-rm",
        "sh",
        "-c",
        f'mount -t tmpfs -o ro,size=1m tmpfs {ro} && exec "$@"',
        "sh",
    ]


@pytest.mark.parametrize("name", ["out.csv", "out.mcap", "out.bag", "dir/"])
def test_a_read_only_file_system_is_one_line_naming_the_path(tmp_path: Path, name: str) -> None:
    """EROFS on -o is the user's problem, reported in one line naming the path the
    user gave (not a temporary name), exit 74."""
    prefix = _read_only_mount(tmp_path)
    if prefix is None:
        pytest.skip(
            "this kernel allows no user mount namespace (unshare -rm) for a read-only tmpfs"
        )
    target = f"{tmp_path}/ro/{name}"
    res = subprocess.run(
        [*prefix, *PDMP, "generate", str(MODEL), "-o", target], capture_output=True, timeout=300
    )
    assert res.returncode == 74, res.stderr
    assert one_line(res.stderr) == f"pdmp: error: {target}: cannot write: Read-only file system\n"


def test_prefetched_pieces_come_in_order_with_errors_where_they_happen() -> None:
    import threading

    from pdmp_cli.cli.output import prefetched

    made: list[str] = []

    def pieces():
        for i in range(5):
            made.append(threading.current_thread().name)
            if i == 3:
                raise ValueError("piece 3")
            yield i

    got = []
    with pytest.raises(ValueError, match="piece 3"):
        for item in prefetched(pieces()):
            got.append(item)
    assert got == [0, 1, 2]  # every piece before the failing one, in order
    assert all(name.startswith("pdmp-prefetch") for name in made)  # computed on the worker
    stream = prefetched(iter(range(10)))
    assert next(stream) == 0
    stream.close()  # an early stop ends the worker (no thread left behind)
    assert not [t for t in threading.enumerate() if t.name.startswith("pdmp-prefetch")]


def test_reading_an_input_reserves_no_more_than_it_reads(tmp_path: Path) -> None:
    """plot may read a 4 GiB input and an SPD fit 1 GiB: both reserved their limit at once
    (read(limit + 1)) and died with a MemoryError under a modest ulimit -v."""
    import shutil

    from tests.cli.test_follow_cli import PDMP as CMD

    model = tmp_path / "m.json"
    demo = REPO / "sample_data" / "wiping.csv"
    assert subprocess.run([*CMD, "fit", str(demo), "-o", str(model)], timeout=300).returncode == 0
    shell = shutil.which("bash")
    assert shell is not None
    runs = {
        "plot": [*CMD, "plot", str(model), "-o", str(tmp_path / "p.png")],
        "spd": [*CMD, "fit", str(REPO / "sample_data" / "stiffness.csv"), "--method", "spd",
                "-o", str(tmp_path / "s.json")],
    }  # fmt: skip
    for name, cmd in runs.items():
        line = "ulimit -v 2500000; exec " + " ".join(f"'{c}'" for c in cmd)
        res = subprocess.run([shell, "-c", line], capture_output=True, timeout=300)
        assert res.returncode == 0, (name, res.stderr.decode())
