"""The bad-input matrix: every command against every kind of bad input.

Each case: one line on stderr (``pdmp: error: …`` naming the file or option), the documented exit
code (2 usage, 3 data), no traceback, nothing on stdout, the output path untouched. The README's
"What pdmp refuses" table is rendered from this matrix: ``python tests/cli/test_matrix.py``
prints it, and ``test_readme_table_is_current`` keeps the README equal to it.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve()
REPO = HERE.parents[2]
sys.path.insert(0, str(REPO))

from pdmp_cli import synthetic  # noqa: E402
from pdmp_cli.io.bagwriter import Series, write_recording  # noqa: E402

PDMP = [sys.executable, "-m", "pdmp_cli"]
MOTION = synthetic.wiping(period_s=1.0)


def _demo_rows(edit: Callable[[np.ndarray, np.ndarray], None] | None = None) -> str:
    t = np.arange(200) / 200.0
    q = MOTION.q_wxyz(t)
    if edit is not None:
        edit(t, q)
    rows = ["t,qw,qx,qy,qz"] + [
        ",".join(repr(float(v)) for v in (a, *b)) for a, b in zip(t, q, strict=True)
    ]
    return "\n".join(rows) + "\n"


def _set(index, value):
    def edit(t, q):
        q[index] = value

    return edit


def _time(i, j):
    def edit(t, q):
        t[i] = t[j]

    return edit


def _bag(path: Path, cut: bool = False) -> None:
    t = np.arange(200, dtype=np.int64) * 5_000_000 + 10**18
    q = MOTION.q_wxyz(np.arange(200) / 200.0)
    write_recording(path, "ros1", [Series("/pose", "geometry_msgs/msg/PoseStamped", t, q, None)])
    if cut:
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])


def _model(path: Path, mutate: Callable[[dict], None] | None = None) -> None:
    import json

    demo = path.with_suffix(".demo.csv")
    demo.write_text(_demo_rows())
    out = subprocess.run([*PDMP, "fit", str(demo)], capture_output=True, check=True).stdout
    d = json.loads(out)
    if mutate is not None:
        mutate(d)
    path.write_text(json.dumps(d))
    demo.unlink()


def _json_mcap(path: Path, payloads: list, schema: str = "foxglove.PoseInFrame") -> None:
    """A JSON MCAP file whose messages are ``payloads`` (any JSON values), on topic /p."""
    import json

    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="pdmp tests")
        sid = w.register_schema(name=schema, encoding="jsonschema", data=b'{"type": "object"}')
        ch = w.register_channel(topic="/p", message_encoding="json", schema_id=sid)
        for i, m in enumerate(payloads):
            t = 10**18 + i * 10_000_000
            w.add_message(channel_id=ch, log_time=t, data=json.dumps(m).encode(), publish_time=t)
        w.finish()


def _pose_json(i: int, **change) -> dict:
    msg = {
        "timestamp": {"sec": 1, "nsec": i * 10_000_000},
        "frame_id": "map",
        "pose": {
            "position": {"x": 0, "y": 0, "z": 0},
            "orientation": {"x": 0, "y": 0, "z": 0, "w": 1},
        },
    }
    msg.update(change)
    return msg


def _mixed_bag(path: Path, kind: str) -> None:
    """A ROS1 bag whose /pose mixes two sources: two types, two publishers or two frames."""
    t = np.arange(200, dtype=np.int64) * 5_000_000 + 10**18
    q = MOTION.q_wxyz(np.arange(200) / 200.0)
    pose = "geometry_msgs/msg/PoseStamped"
    if kind == "types":
        series = [
            Series("/pose", pose, t[:100], q[:100]),
            Series("/pose", "sensor_msgs/msg/Imu", t[100:], q[100:]),
        ]
    elif kind == "publishers":
        series = [
            Series("/pose", pose, t[:100], q[:100], callerid="/a"),
            Series("/pose", pose, t[100:], q[100:], callerid="/b"),
        ]
    else:
        series = [Series("/pose", pose, t, q, frame_id=["map"] * 120 + ["odom"] * 80)]
    write_recording(path, "ros1", series)


def _decimal_comma(path: Path) -> None:
    rows = _demo_rows().replace(",", ";").replace(".", ",")
    path.write_text(rows)


# what, command, file maker, extra args, exit code, message pattern
DEMO_COMMANDS = ("fit", "ingest", "phase")
CASES: list[tuple[str, str, Callable[[Path], None], list[str], int, str]] = []
DEMO_INPUTS = [
    ("empty file", lambda p: p.write_text(""), 3, "empty file"),
    ("binary data", lambda p: p.write_bytes(b"\x00\x9f\x01" * 40), 3, "binary data"),
    ("header only", lambda p: p.write_text("t,qw,qx,qy,qz\n"), 3, "no samples"),
    ("no header", lambda p: p.write_text("0,1,0,0,0\n0.1,1,0,0,0\n"), 3, "no header row"),
    ("wrong delimiter", lambda p: p.write_text("t|qw|qx|qy|qz\n0|1|0|0|0\n"), 3, "single column"),
    (
        "no quaternion columns",
        lambda p: p.write_text("t,a,b,c\n0,1,2,3\n"),
        3,
        "no quaternion columns",
    ),
    (
        "NaN value",
        lambda p: p.write_text(_demo_rows(_set((5, 1), np.nan))),
        3,
        "missing, NaN or infinite",
    ),
    (
        "infinite value",
        lambda p: p.write_text(_demo_rows(_set((6, 2), np.inf))),
        3,
        "missing, NaN or infinite",
    ),
    ("zero-norm quaternion", lambda p: p.write_text(_demo_rows(_set(7, 0.0))), 3, "zero-norm"),
    (
        "far non-unit quaternion",
        lambda p: p.write_text(_demo_rows(_set(8, 3.0))),
        3,
        "norm farther than 0.01",
    ),
    ("one sample", lambda p: p.write_text("t,qw,qx,qy,qz\n0,1,0,0,0\n"), 3, "too few samples"),
    (
        "integer times of no knowable unit",
        lambda p: p.write_text(
            "t,qw,qx,qy,qz\n" + "".join(f"{5 * i},1,0,0,0\n" for i in range(20))
        ),
        3,
        r"without a unit.*--time-unit",
    ),
    ("duplicate time", lambda p: p.write_text(_demo_rows(_time(9, 8))), 3, "duplicate"),
    ("time going back", lambda p: p.write_text(_demo_rows(_time(10, 3))), 3, "non-monotonic"),
    ("a model instead of a demo", lambda p: _model(p), 3, "JSON"),
    ("bag cut mid-chunk", lambda p: _bag(p, cut=True), 3, "cannot read"),
    ("unknown topic", lambda p: _bag(p), 3, "no topic '/nope'"),
    ("decimal-comma CSV", _decimal_comma, 3, "decimal comma"),
    (
        "integer stamps spanning centuries",
        lambda p: p.write_text(
            "t_ns,qw,qx,qy,qz\n-9223372036854775000,1,0,0,0\n"
            + "".join(f"{9 * 10**18 + i * 10**7},1,0,0,0\n" for i in range(40))
        ),
        3,
        "time stamps span 577 years",
    ),
    ("two message types on one bag topic", lambda p: _mixed_bag(p, "types"), 3, "2 message types"),
    ("two publishers on one bag topic", lambda p: _mixed_bag(p, "publishers"), 3, "2 publishers"),
    (
        "a bag topic whose frame id changes",
        lambda p: _mixed_bag(p, "frames"),
        3,
        r"header.frame_id changes mid-recording \('map': 120 messages, 'odom': 80",
    ),
    (
        "JSON MCAP message that is an array",
        lambda p: _json_mcap(p, [[1, 2, 3]] * 20),
        3,
        "message 1: message: expected an object, got an array",
    ),
    (
        "JSON MCAP orientation that is a string",
        lambda p: _json_mcap(p, [_pose_json(i, pose={"orientation": "abc"}) for i in range(20)]),
        3,
        "pose.orientation: expected an object, got a string",
    ),
    (
        "JSON MCAP quaternion field that is text",
        lambda p: _json_mcap(
            p, [_pose_json(i, pose={"orientation": {"w": "abc"}}) for i in range(20)]
        ),
        3,
        "pose.orientation.w: expected a number, got a string",
    ),
    (
        "JSON MCAP stamp of 1e300 s",
        lambda p: _json_mcap(p, [_pose_json(i, timestamp={"sec": 1e300}) for i in range(20)]),
        3,
        "timestamp: sec 1e.300, nsec 0 out of range",
    ),
    ("JSON MCAP null message", lambda p: _json_mcap(p, [None] * 20), 3, "got null"),
]
for what, make, code, pattern in DEMO_INPUTS:
    for command in DEMO_COMMANDS:
        extra = ["--topic", "/nope"] if what == "unknown topic" else []
        CASES.append((what, command, make, extra, code, pattern))
CASES += [
    (
        "constant orientation",
        "fit",
        lambda p: p.write_text(_demo_rows(lambda t, q: q.__setitem__(slice(None), q[0]))),
        [],
        3,
        "no motion",
    ),
    (
        "constant orientation",
        "phase",
        lambda p: p.write_text(_demo_rows(lambda t, q: q.__setitem__(slice(None), q[0]))),
        [],
        3,
        "no motion",
    ),
    (
        "subnormal time stamps",
        "fit",
        lambda p: p.write_text(_demo_rows(lambda t, q: t.__setitem__(slice(None), t * 1e-321))),
        [],
        3,
        "time steps of .* s \\(the median\\): below 1e-09 s no recording is sampled",
    ),
    (
        "huge time gap",
        "fit",
        lambda p: p.write_text(
            _demo_rows(lambda t, q: t.__setitem__(slice(100, None), t[100:] + 1e4))
        ),
        [],
        3,
        "a time gap of 10000 s",
    ),
    (
        "N = 0 kernels",
        "fit",
        lambda p: p.write_text(_demo_rows()),
        ["--basis", "0"],
        2,
        "--basis: expected an integer in",
    ),
    (
        "damping beyond the model file's bound",
        "fit",
        lambda p: p.write_text(_demo_rows()),
        ["--alpha-z", "20000"],
        2,
        r"--alpha-z: expected a number in \(0, 10000\], got 20000",
    ),
    (
        "an option of the other method",
        "fit",
        lambda p: p.write_text(_demo_rows()),
        ["--method", "qp", "--centre", "first"],
        2,
        "--centre: applies to --method rmp, not to --method qp",
    ),
    (
        "forgetting factor above 1",
        "fit",
        lambda p: p.write_text(_demo_rows()),
        ["--regression", "rls", "--forgetting", "1.5"],
        2,
        "forgetting",
    ),
    (
        "--online with a recording's option",
        "fit",
        lambda p: p.write_text(_demo_rows()),
        ["--online", "--topic", "/ee_pose"],
        2,
        "--topic: applies to a recording read whole; --online reads CSV rows as they come",
    ),
    (
        "--online on a recording",
        "fit",
        lambda p: p.write_bytes(b"#ROSBAG V2.0\n" + b"\0" * 64),
        ["--online"],
        2,
        "--online: reads CSV rows as they come; a recording is read whole",
    ),
    (
        "a trajectory instead of a model",
        "generate",
        lambda p: p.write_text(_demo_rows()),
        [],
        3,
        "not a pdmp model",
    ),
    (
        "truncated model JSON",
        "generate",
        lambda p: p.write_text('{"format": "pdmp-model", "v'),
        [],
        3,
        "invalid JSON",
    ),
    (
        "model JSON with a key twice",
        "generate",
        lambda p: p.write_text('{"format": "pdmp-model", "format": "pdmp-model"}'),
        [],
        3,
        "key 'format' appears twice in one object",
    ),
    (
        "model JSON nested 100000 deep",
        "generate",
        lambda p: p.write_text('{"a":' * 100000 + "1" + "}" * 100000),
        [],
        3,
        "JSON nested too deeply to be a pdmp model",
    ),
    (
        "model JSON with a 5000-digit number",
        "generate",
        lambda p: p.write_text('{"format": ' + "9" * 5000 + "}"),
        [],
        3,
        "a number with more than 4300 digits",
    ),
    (
        "model from a future version",
        "generate",
        lambda p: _model(p, lambda d: d.__setitem__("version", 7)),
        [],
        3,
        "version 7 is newer",
    ),
    (
        "model with wrong array shapes",
        "generate",
        lambda p: _model(p, lambda d: d["state"]["weights"].pop()),
        [],
        3,
        "expected shape 50 x 3",
    ),
    (
        "model with extra keys",
        "generate",
        lambda p: _model(p, lambda d: d.__setitem__("extra", 1)),
        [],
        3,
        "field extra",
    ),
    ("negative rate", "generate", lambda p: _model(p), ["--rate", "-5"], 2, r"\(0, 1e\+06\]"),
    ("zero cycles", "generate", lambda p: _model(p), ["--cycles", "0"], 2, r"\(0, 1e\+09\]"),
    ("an overflowing rate", "generate", lambda p: _model(p), ["--rate", "1e308"], 2, "1e\\+308"),
    (
        "an oscillator gain of 1e300",
        "phase",
        lambda p: p.write_text(_demo_rows()),
        ["--k", "1e300"],
        2,
        r"--k: expected",
    ),
    (
        "non-unit --start",
        "generate",
        lambda p: _model(p),
        ["--start", "2,0,0,0"],
        2,
        "unit quaternion",
    ),
    (
        "zero frequency scale",
        "generate",
        lambda p: _model(p),
        ["--frequency-scale", "0"],
        2,
        r"\[0.001, 1000\]",
    ),
    ("a model instead of a trajectory", "check", lambda p: _model(p), [], 3, "JSON"),
    ("empty file", "check", lambda p: p.write_text(""), [], 3, "empty file"),
    ("empty file", "inspect", lambda p: p.write_text(""), [], 3, "empty file"),
    ("bag cut mid-chunk", "inspect", lambda p: _bag(p, cut=True), [], 3, "cannot read"),
    ("unknown plot format", "plot", lambda p: _model(p), [], 2, r"\.png, \.svg or \.pdf"),
    ("unknown output format", "generate", lambda p: _model(p), [], 2, "does not write '.json'"),
    (
        "unknown output format",
        "ingest",
        lambda p: p.write_text(_demo_rows()),
        [],
        2,
        "does not write '.json'",
    ),
]
for command in DEMO_COMMANDS:
    CASES += [
        (
            "--msg-type of a TF message (no fixed row layout)",
            command,
            lambda p: p.write_text("1,0,map\n"),
            ["--msg-type", "tf2_msgs/msg/TFMessage"],
            2,
            "--msg-type: tf2_msgs/msg/TFMessage has a variable-length field .* ros2 bag record",
        ),
        (
            "echo rows of another message type than --msg-type",
            command,
            lambda p: p.write_text("1700000000,0,map,0.0,0.0,0.0,0.0,0.0,0.0,1.0\n" * 40),
            ["--msg-type", "sensor_msgs/msg/Imu"],
            3,
            "line 1 has 10 fields; a sensor_msgs/msg/Imu row has 40",
        ),
    ]


def _spd_rows(edit: Callable[[np.ndarray], None] | None = None, full: bool = False) -> str:
    """An SPD profile CSV (the sample stiffness, 2 cycles at 100 Hz), ``edit`` applied to the
    matrices (m, 3, 3) first; the upper triangle, or all nine entries."""
    t = np.arange(400) / 100.0
    k = synthetic.stiffness(period_s=2.0).k(t)
    if edit is not None:
        edit(k)
    pairs = [(i, j) for i in range(3) for j in range(3) if full or j >= i]
    rows = ["t," + ",".join(f"k{i + 1}{j + 1}" for i, j in pairs)]
    rows += [
        ",".join([repr(float(a)), *(repr(float(m[i, j])) for i, j in pairs)])
        for a, m in zip(t, k, strict=True)
    ]
    return "\n".join(rows) + "\n"


def _spd_set(row: int, value) -> Callable[[np.ndarray], None]:
    def edit(k: np.ndarray) -> None:
        k[row] = value

    return edit


SPD_FIT = ["--method", "spd"]
CASES += [
    (
        "SPD profile: a matrix that is not positive definite",
        "fit",
        lambda p: p.write_text(_spd_rows(_spd_set(7, np.diag([100.0, -5.0, 300.0])))),
        SPD_FIT,
        3,
        r"line 9: the matrix is not positive definite \(smallest eigenvalue -5, .*--drop-invalid",
    ),
    (
        "SPD profile: a full matrix that is not symmetric",
        "fit",
        lambda p: p.write_text(
            _spd_rows(lambda k: k.__setitem__((3, 0, 1), k[3, 0, 1] + 50.0), full=True)
        ),
        SPD_FIT,
        3,
        r"line 5: the matrix is not symmetric \(\|K - K\^T\| / \|K\| = .*at most 1e-09\)",
    ),
    (
        "SPD profile: condition number beyond 1e8",
        "fit",
        lambda p: p.write_text(_spd_rows(_spd_set(2, np.diag([1e-6, 100.0, 300.0])))),
        SPD_FIT,
        3,
        r"line 4: the matrix is ill-conditioned \(condition number 3e\+08, at most 1e\+08",
    ),
    (
        "SPD profile: an entry missing",
        "fit",
        lambda p: p.write_text(_spd_rows().replace("k23,", "note,", 1)),
        SPD_FIT,
        3,
        "column k23 missing: expected k11,k12,k13,k22,k23,k33",
    ),
    (
        "SPD profile: a 7 x 7 matrix",
        "fit",
        lambda p: p.write_text("t,k11,k17,k77\n0,1,0,1\n"),
        SPD_FIT,
        3,
        "a 7 x 7 matrix: at most 6 x 6",
    ),
    (
        "SPD profile: time going back",
        "fit",
        lambda p: p.write_text(_spd_rows().replace("\n0.05,", "\n0.01,", 1)),
        SPD_FIT,
        3,
        "line 7: time does not increase",
    ),
    (
        "SPD profile: constant",
        "fit",
        lambda p: p.write_text(_spd_rows(lambda k: k.__setitem__(slice(None), k[0]))),
        SPD_FIT,
        3,
        "no change: the matrix is constant",
    ),
]
OUT_NAMES = {"unknown plot format": "out.gif", "unknown output format": "out.json"}
WRITES = {"fit", "ingest", "generate", "plot", "phase"}


def _case_id(case) -> str:
    return f"{case[1]}: {case[0]}"


def run_case(case, tmp_path: Path) -> subprocess.CompletedProcess:
    what, command, make, extra, _, _ = case
    suffix = (
        ".bag"
        if "bag" in what or what == "unknown topic"
        else ".mcap"
        if "MCAP" in what
        else (
            ".json" if command == "generate" or ("model" in what and command != "fit") else ".csv"
        )
    )
    if command == "plot":
        suffix = ".json"
    src = tmp_path / f"input{suffix}"
    make(src)
    args = [*PDMP, command, str(src), *extra]
    if command in WRITES:
        out = tmp_path / OUT_NAMES.get(what, "out.txt")
        out.write_text("keep")
        args += ["-o", str(out)]
    return subprocess.run(args, capture_output=True, timeout=300)


@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_bad_input(case, tmp_path: Path) -> None:
    what, command, _, _, code, pattern = case
    res = run_case(case, tmp_path)
    err = res.stderr.decode()
    assert res.returncode == code, err
    assert "Traceback" not in err and res.stdout == b""
    text = re.sub(r"[\s│╭╮╰╯─]+", " ", err)
    assert re.search(pattern, text), err
    lines = [ln for ln in err.splitlines() if ln.startswith("pdmp: error:")]
    assert len(lines) == 1, err
    if code == 3:
        assert str(tmp_path) in lines[0], err
    else:  # a usage error is that one line and nothing else
        assert err.strip() == lines[0], err
    out = tmp_path / OUT_NAMES.get(what, "out.txt")
    if command in WRITES:
        assert out.read_text() == "keep"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left


def render_table(messages: dict[str, str]) -> str:
    rows = ["| input | commands | exit | what pdmp says |", "|---|---|---|---|"]
    seen: dict[tuple[str, int], list[str]] = {}
    for what, command, _, _, code, _ in CASES:
        seen.setdefault((what, code), []).append(command)
    for (what, code), commands in seen.items():
        said = messages[what].replace("|", "\\|")  # a literal bar, not a column
        rows.append(f"| {what} | {', '.join(commands)} | {code} | {said} |")
    return "\n".join(rows)


def collect_messages(tmp_root: Path) -> dict[str, str]:
    messages: dict[str, str] = {}
    for i, case in enumerate(CASES):
        if case[0] in messages:
            continue
        folder = tmp_root / f"c{i}"
        folder.mkdir()
        err = run_case(case, folder).stderr.decode()
        line = re.sub(r"[\s│╭╮╰╯─]+", " ", err).strip()
        line = line.split("pdmp: error: ", 1)[-1]
        line = line.replace(str(folder) + "/", "")
        line = re.sub(r"^.*?Invalid value for ", "invalid value for ", line)
        line = re.sub(r" \(see 'pdmp \w+ --help'\)$", "", line)
        messages[case[0]] = line[:140].rstrip() + ("…" if len(line) > 140 else "")
    return messages


def test_readme_table_is_current() -> None:
    from tests.conftest import documents

    readme = documents()
    block = readme.split("<!-- refusals:start -->")[1].split("<!-- refusals:end -->")[0]
    got = [tuple(c.strip() for c in row.split("|")[1:4]) for row in block.strip().splitlines()[2:]]
    expected = [
        tuple(c.strip() for c in row.split("|")[1:4])
        for row in render_table({c[0]: "" for c in CASES}).splitlines()[2:]
    ]
    assert got == expected, "rerun: python tests/cli/test_matrix.py, paste into docs/recordings.md"


if __name__ == "__main__":  # print the README table
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        print(render_table(collect_messages(Path(tmp))))
