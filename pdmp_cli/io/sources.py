"""One reader for every input pdmp takes: text trajectories, ROS bags and MCAP files.

:func:`load_trajectory` turns a path (or ``-``) and :class:`ReadOptions` into a validated
:class:`~pdmp_cli.core.trajectory.Trajectory`; ``pdmp fit``, ``pdmp ingest`` and
``pdmp plot --demo`` all go through it. The format is detected from the path and the first
bytes (``#ROSBAG V2.0``, ``\\x89MCAP0``, ``SQLite format 3``, a rosbag2 folder, else text), or
forced with ``format``.
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.trajectory import Trajectory, crop, trajectory_from_samples
from pdmp_cli.io.formats import CONTAINERS, INPUT_FORMATS, READERS

__all__ = [
    "FORMATS",
    "ReadOptions",
    "Samples",
    "Source",
    "detect",
    "inspect_source",
    "load_trajectory",
    "open_source",
]

Format = str
"""``auto`` or a name of :data:`pdmp_cli.io.formats.READERS`."""
FORMATS: tuple[str, ...] = INPUT_FORMATS
TEXT_FORMATS = tuple(name for name, r in READERS.items() if CONTAINERS[r.container].whole)
"""The formats read into memory and parsed (forcing one reads any file as text)."""


@dataclass(frozen=True)
class ReadOptions:
    """How to take one orientation stream out of an input (all optional)."""

    topic: str | None = None
    frame: str | None = None
    parent: str | None = None
    time: Literal["header", "log"] = "header"
    start_s: float | None = None
    end_s: float | None = None
    drop_invalid: bool = False
    format: Format = "auto"
    columns: str | None = None
    time_unit: str | None = None
    msg_type: str | None = None


@dataclass
class Source:
    """An input located and classified: its display name, kind (a key of
    :data:`~pdmp_cli.io.formats.CONTAINERS`), and content or path."""

    name: str
    kind: str
    path: Path | None = None
    data: bytes | None = None
    sha256: str = ""
    _tmp: list[Path] = field(default_factory=list)

    def cleanup(self) -> None:
        """Remove temporary spools and drop the in-memory content (once read, a large file's
        bytes would otherwise stay alive through the whole fit); name and sha256 remain."""
        self.data = None
        for p in self._tmp:
            shutil.rmtree(p, ignore_errors=True)


@dataclass
class Samples:
    """What a container's ``read`` returns: the raw samples of the chosen stream, before
    validation (``t``: float seconds or int64 nanoseconds, rows in file order), the row number
    of the first (error messages count from it), a description of the stream (None for a text
    file) and the notes on how it was read."""

    t: np.ndarray
    q_wxyz: np.ndarray
    p_xyz: np.ndarray | None
    row_offset: int = 1
    what: str | None = None
    notes: list = field(default_factory=list)


def detect(head: bytes, path: Path | None) -> str:
    """Kind of an input (a key of :data:`~pdmp_cli.io.formats.CONTAINERS`) from its first bytes
    and folder-ness: the first container that claims it, else the one without magic bytes."""
    for container in CONTAINERS.values():
        if container.folder and path is not None and path.is_dir():
            return container.name
        if any(head.startswith(magic) for magic, _ in container.magic):
            return container.name
    return next(c.name for c in CONTAINERS.values() if not c.magic)


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    if path.is_dir():
        for f in sorted(path.iterdir()):
            if f.is_file():
                h.update(f.name.encode())
                h.update(_sha256_file(f).encode())
        return h.hexdigest()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def open_source(source: str, fmt: Format = "auto") -> Source:
    """Locate an input; stdin is read whole and spooled to a temporary file when its container
    is opened by path (bag and MCAP readers need a seekable file with the right suffix)."""
    from pdmp_cli.io.tabular import display_name, read_bytes

    name = display_name(source)
    if fmt not in FORMATS:
        raise InputError(f"{option('format')}: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    if source == "-":
        data = read_bytes(source)
        kind = detect(data[:16], None)
        container = CONTAINERS[kind]
        if fmt in TEXT_FORMATS and not container.whole:
            raise InputError(
                f"{name}: {option('format', fmt)} given, but the input is a {kind} file"
            )
        if fmt not in ("auto", *TEXT_FORMATS) and READERS[fmt].container != kind:
            raise InputError(
                f"{name}: {option('format', fmt)} given, but the input is not {READERS[fmt].noun}"
            )
        if container.whole:
            return Source(name, kind, data=data, sha256=hashlib.sha256(data).hexdigest())
        folder = Path(tempfile.mkdtemp(prefix="pdmp-stdin-"))
        spooled = folder / f"stdin{_suffix(kind, data[:16])}"
        spooled.write_bytes(data)
        return Source(
            name, kind, path=spooled, sha256=hashlib.sha256(data).hexdigest(), _tmp=[folder]
        )
    path = Path(source)
    if not path.exists():
        raise InputError(f"{name}: no such file")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        # Refused before hashing: a large folder would take its whole size to read.
        raise InputError(
            f"{name}: a folder without metadata.yaml is not a ROS 2 bag; expected a file, or a "
            "rosbag2 folder"
        )
    head = b""
    if path.is_file():
        with open(path, "rb") as fh:
            head = fh.read(16)
    kind = detect(head, path)
    if fmt in TEXT_FORMATS:
        kind = READERS[fmt].container
    elif fmt != "auto" and READERS[fmt].container != kind:
        raise InputError(
            f"{name}: {option('format', fmt)} given, but this is not {READERS[fmt].noun}"
        )
    container = CONTAINERS[kind]
    if container.whole:
        data = read_bytes(source)
        return Source(name, kind, path=path, data=data, sha256=hashlib.sha256(data).hexdigest())
    if path.is_file() and path.suffix != _suffix(kind, head):
        # The libraries choose their reader by suffix: give them a correctly named link.
        folder = Path(tempfile.mkdtemp(prefix="pdmp-"))
        link = folder / f"input{_suffix(kind, head)}"
        link.symlink_to(path.resolve())
        return Source(name, kind, path=link, sha256=_sha256_file(path), _tmp=[folder])
    return Source(name, kind, path=path, sha256=_sha256_file(path))


def _suffix(kind: str, head: bytes) -> str:
    """The file-name suffix a container's library reads a file starting with ``head`` by."""
    magic = CONTAINERS[kind].magic
    return next((suffix for m, suffix in magic if head.startswith(m)), magic[0][1])


def load_trajectory(
    source: Source, opts: ReadOptions, progress: Callable[[int, int], None] | None = None
) -> Trajectory:
    """The validated, cropped trajectory of an input, read by its container's ``read``."""
    raw: Samples = CONTAINERS[source.kind].load("read")(source, opts, progress)
    t, q, p, offset, what = raw.t, raw.q_wxyz, raw.p_xyz, raw.row_offset, raw.what
    finite = np.flatnonzero(np.isfinite(t)) if t.dtype.kind == "f" else np.arange(min(len(t), 1))
    # --start/--end count from the recording's first sample or message, dropped or not.
    origin = t[finite[0]] if len(finite) else None
    try:
        traj = trajectory_from_samples(
            t, q, drop_invalid=opts.drop_invalid, row_offset=offset, p_xyz=p, origin=origin
        )
    except InputError as exc:
        where = "" if what is None else f" {what}:"
        unit = "" if what is None else " (message numbers count from 1)"
        raise exc.prefixed(f"{source.name}:{where} ", unit) from None
    if what is not None:
        traj.notes.insert(0, f"read {len(t)} samples from {what}")
    traj.notes[:0] = raw.notes
    if opts.start_s is not None or opts.end_s is not None:
        try:
            traj = crop(traj, opts.start_s, opts.end_s)
        except InputError as exc:
            raise exc.prefixed(f"{source.name}: ") from None
    return traj


def inspect_source(source: Source, opts: ReadOptions) -> dict:
    """What an input holds, by its container's ``inspect``: for recordings every topic (type,
    count, duration, rate, whether pdmp can take an orientation, TF frame pairs); for text the
    detected columns and span."""
    return CONTAINERS[source.kind].load("inspect")(source, opts)
