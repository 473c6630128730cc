"""The format tables: every input pdmp reads (``READERS``) and every output it writes (``WRITERS``).

``--format`` choices, the detection of an output's format from its name, and the README's format
tables come from these two tables, and ``CONTAINERS`` says how each kind of input file is
recognised, opened and read: adding an input format or an export is one entry here plus its
reader or writer function. Standard library only at import (the CLI builds ``--help`` from it);
the functions an entry names are imported when it is used.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pdmp_cli.core.errors import InputError

__all__ = [
    "CONTAINERS",
    "READERS",
    "WRITERS",
    "Container",
    "Reader",
    "Writer",
    "formats_markdown",
    "writer_for",
]


@dataclass(frozen=True)
class Container:
    """A kind of input file and the functions that read it.

    ``magic``: the first bytes that identify it, each with the file-name suffix its library
    reads such a file by (none: the fallback, what no other container claims); ``folder``: a
    folder is one; ``whole``: read into memory and parsed, else opened by path (stdin is
    spooled to a temporary file with the suffix). ``read`` and ``inspect``:
    ``"module:function"`` of ``read(source, opts, progress) -> sources.Samples`` and
    ``inspect(source, opts) -> dict`` (what ``pdmp inspect`` prints).
    """

    name: str
    magic: tuple[tuple[bytes, str], ...]
    folder: bool
    whole: bool
    read: str
    inspect: str

    def load(self, which: Literal["read", "inspect"]) -> Callable[..., Any]:
        module, _, name = getattr(self, which).partition(":")
        return getattr(importlib.import_module(module), name)


CONTAINERS: dict[str, Container] = {
    "text": Container(
        "text",
        (),
        folder=False,
        whole=True,
        read="pdmp_cli.io.text_input:read_text",
        inspect="pdmp_cli.io.text_input:inspect_text",
    ),
    "bag": Container(
        "bag",
        ((b"#ROSBAG V2.0", ".bag"), (b"SQLite format 3\x00", ".db3")),
        folder=True,
        whole=False,
        read="pdmp_cli.io.recording_input:read_recording",
        inspect="pdmp_cli.io.recording_input:inspect_recording",
    ),
    "mcap": Container(
        "mcap",
        ((b"\x89MCAP0\r\n", ".mcap"),),
        folder=False,
        whole=False,
        read="pdmp_cli.io.recording_input:read_recording",
        inspect="pdmp_cli.io.recording_input:inspect_recording",
    ),
}
"""How each kind of input is recognised, opened and read (:mod:`pdmp_cli.io.sources` dispatches
on it): text files (:mod:`pdmp_cli.io.text_input`), ROS bags and MCAP files
(:mod:`pdmp_cli.io.recording_input`)."""


@dataclass(frozen=True)
class Reader:
    """An input format: its ``--format`` name, its container (a key of :data:`CONTAINERS`:
    how pdmp opens and reads it) and how auto-detection knows it."""

    name: str
    container: str
    title: str
    recognised: str
    noun: str


@dataclass(frozen=True)
class Writer:
    """An output format.

    ``suffixes``: file name endings that select it (``"/"``: a path ending in a slash);
    ``streams``: written piece by piece (memory bounded for any length) by ``encode(piece,
    first) -> bytes``, else written whole by ``export(path, t_s, q_wxyz, p_xyz, **options)``;
    ``function``: ``"module:function"`` of that encoder or exporter.
    """

    name: str
    suffixes: tuple[str, ...]
    title: str
    streams: bool
    function: str

    def load(self) -> Callable[..., Any]:
        module, _, name = self.function.partition(":")
        return getattr(importlib.import_module(module), name)


ROS2_DISTROS: dict[str, int] = {"humble": 8, "iron": 8, "jazzy": 9, "kilted": 9, "rolling": 9}
"""The rosbag2 metadata version each ROS 2 distribution reads, of the two rosbags writes (8, 9).

From rosbag2's sources: Humble writes version 5 and reads ``offered_qos_profiles`` as a YAML
string for any version from 4 (``rosbag2_storage/src/rosbag2_storage/metadata_io.cpp``, branch
``humble``), ignoring the keys later versions add, so it reads version 8, whose QoS is that
string, but not version 9, whose QoS is a YAML sequence; Jazzy and later write 9 and read both
(``rosbag2_storage/include/rosbag2_storage/yaml.hpp``, branch ``jazzy``). Iron writes 7."""

DEFAULT_ROS2_DISTRO = "humble"
"""The oldest ROS 2 LTS still in service (to May 2027): what every supported distro opens."""


READERS: dict[str, Reader] = {
    "csv": Reader(
        "csv",
        "text",
        "header CSV (comma, semicolon, tab or space separated; a two-row group/field header); "
        "`rostopic echo -p` CSV; headerless `ros2 topic echo --csv` rows of a stamped pose, "
        "quaternion, transform, Imu or Odometry message (`--msg-type`)",
        "text with a header row naming a time column and a quaternion set; headerless rows whose "
        "first fits exactly one message layout",
        "a CSV file",
    ),
    "tum": Reader(
        "tum",
        "text",
        "TUM trajectory `timestamp tx ty tz qx qy qz qw`, space separated, `#` comments",
        "headerless text of 8 numeric columns",
        "a TUM file",
    ),
    "euroc": Reader(
        "euroc",
        "text",
        "EuRoC ground truth (`#timestamp [ns], …, q_RS_w [], …`)",
        "its header names",
        "a EuRoC file",
    ),
    "bag": Reader(
        "bag",
        "bag",
        "ROS 1 bag; ROS 2 bag (a folder with `metadata.yaml`, sqlite3 or MCAP storage, or a "
        "bare `.db3`)",
        "`#ROSBAG V2.0` or `SQLite format 3` magic, or a folder",
        "a ROS bag",
    ),
    "mcap": Reader(
        "mcap",
        "mcap",
        "MCAP: ros2 profile (CDR, decoded with the file's own schemas) or JSON channels with "
        "Foxglove schemas (`foxglove.PoseInFrame`, `foxglove.FrameTransform`)",
        "`\\x89MCAP0` magic",
        "an MCAP file",
    ),
}

WRITERS: dict[str, Writer] = {
    "csv": Writer(
        "csv",
        (".csv", ".txt", ""),
        "canonical CSV `t,qw,qx,qy,qz` (+ `wx,wy,wz` for a reproduction, `x,y,z` with "
        "positions); also stdout",
        True,
        "pdmp_cli.io.tabular:csv_piece",
    ),
    "tum": Writer(
        "tum",
        (".tum",),
        "TUM trajectory `timestamp tx ty tz qx qy qz qw` (what `evo_traj tum` reads); the "
        "position is zero for an orientation-only trajectory",
        True,
        "pdmp_cli.io.tabular:tum_piece",
    ),
    "mcap": Writer(
        "mcap",
        (".mcap",),
        "ROS 2 MCAP file, `geometry_msgs/msg/PoseStamped`",
        False,
        "pdmp_cli.io.export:write_export",
    ),
    "bag": Writer(
        "bag",
        (".bag",),
        "ROS 1 bag, `geometry_msgs/PoseStamped`",
        False,
        "pdmp_cli.io.export:write_export",
    ),
    "folder": Writer(
        "folder",
        ("/",),
        "ROS 2 bag folder (sqlite3), `geometry_msgs/msg/PoseStamped`",
        False,
        "pdmp_cli.io.export:write_export",
    ),
}

INPUT_FORMATS: tuple[str, ...] = ("auto", *READERS)
"""``--format`` choices: ``auto`` (detect) or a reader's name."""


def writer_for(path: str | None) -> Writer:
    """The writer an output path asks for (``None`` or ``-``: CSV on stdout).

    Raises
    ------
    InputError
        For a file name ending in a suffix no writer takes (``out.json``, ``out.db3``): pdmp
        refuses it rather than writing CSV under a misleading name.
    """
    if path is None or path == "-":
        return WRITERS["csv"]
    if path.endswith("/"):
        return WRITERS["folder"]
    suffix = Path(path).suffix.lower()
    for writer in WRITERS.values():
        if suffix in writer.suffixes:
            return writer
    known = ", ".join(s for w in WRITERS.values() for s in w.suffixes if s not in ("", "/"))
    raise InputError(
        f"{path}: pdmp does not write {suffix!r} files; a trajectory is written as {known} "
        "(a path ending in / is a ROS 2 bag folder; no suffix is CSV)"
    )


def formats_markdown() -> str:
    """The README's tables of input and output formats (a test keeps them current)."""
    rows = ["| input (`--format`) | what | auto-detected by |", "|---|---|---|"]
    rows += [f"| `{r.name}` | {r.title} | {r.recognised} |" for r in READERS.values()]
    rows += ["", "| output | chosen by | what |", "|---|---|---|"]
    for w in WRITERS.values():
        names = ", ".join(
            "a path ending in `/`" if s == "/" else f"`{s}`" if s else "no suffix, `-`"
            for s in w.suffixes
        )
        rows.append(f"| {w.name} | {names} | {w.title} |")
    return "\n".join(rows) + "\n"
