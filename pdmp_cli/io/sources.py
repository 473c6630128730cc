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

from pdmp_cli.core import stats
from pdmp_cli.core.errors import InputError, option
from pdmp_cli.core.trajectory import Trajectory, crop, trajectory_from_samples
from pdmp_cli.io.formats import INPUT_FORMATS, READERS

__all__ = ["FORMATS", "ReadOptions", "Source", "detect", "load_trajectory", "open_source"]

Format = str
"""``auto`` or a name of :data:`pdmp_cli.io.formats.READERS`."""
FORMATS: tuple[str, ...] = INPUT_FORMATS
TEXT_FORMATS = tuple(name for name, r in READERS.items() if r.container == "text")

ROS1_MAGIC = b"#ROSBAG V2.0"
MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"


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
    """An input located and classified: its display name, kind, and content or path."""

    name: str
    kind: Literal["text", "bag", "mcap"]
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


def detect(head: bytes, path: Path | None) -> Literal["text", "bag", "mcap"]:
    """Kind of an input from its first bytes (and folder-ness)."""
    if path is not None and path.is_dir():
        return "bag"
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(ROS1_MAGIC) or head.startswith(SQLITE_MAGIC):
        return "bag"
    return "text"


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
    """Locate an input; stdin is read whole and spooled to a temporary file when it is a
    bag or MCAP (their readers need a seekable file with the right suffix)."""
    from pdmp_cli.io.tabular import display_name, read_bytes

    name = display_name(source)
    if fmt not in FORMATS:
        raise InputError(f"{option('format')}: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    if source == "-":
        data = read_bytes(source)
        kind = detect(data[:16], None)
        if fmt in TEXT_FORMATS and kind != "text":
            raise InputError(
                f"{name}: {option('format', fmt)} given, but the input is a {kind} file"
            )
        if kind == "text":
            return Source(name, "text", data=data, sha256=hashlib.sha256(data).hexdigest())
        folder = Path(tempfile.mkdtemp(prefix="pdmp-stdin-"))
        suffix = ".bag"
        if kind == "mcap":
            suffix = ".mcap"
        elif data.startswith(SQLITE_MAGIC):
            suffix = ".db3"
        spooled = folder / f"stdin{suffix}"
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
        kind = "text"
    elif fmt != "auto" and READERS[fmt].container != kind:
        raise InputError(
            f"{name}: {option('format', fmt)} given, but this is not {READERS[fmt].noun}"
        )
    if kind == "text":
        data = read_bytes(source)
        return Source(name, "text", path=path, data=data, sha256=hashlib.sha256(data).hexdigest())
    if kind == "bag" and path.is_file() and path.suffix not in (".bag", ".db3"):
        # rosbags chooses its reader by suffix: give it a correctly named link.
        folder = Path(tempfile.mkdtemp(prefix="pdmp-"))
        link = folder / ("input.db3" if head.startswith(SQLITE_MAGIC) else "input.bag")
        link.symlink_to(path.resolve())
        return Source(name, kind, path=link, sha256=_sha256_file(path), _tmp=[folder])
    if kind == "mcap" and path.suffix != ".mcap":
        folder = Path(tempfile.mkdtemp(prefix="pdmp-"))
        link = folder / "input.mcap"
        link.symlink_to(path.resolve())
        return Source(name, kind, path=link, sha256=_sha256_file(path), _tmp=[folder])
    return Source(name, kind, path=path, sha256=_sha256_file(path))


def _choose_topic(rec, opts: ReadOptions) -> str:
    from pdmp_cli.io.recordings import TF_TYPES

    topics = rec.topics
    if opts.topic is not None:
        wanted = opts.topic
        if wanted not in topics:
            alt = wanted.lstrip("/") if wanted.startswith("/") else "/" + wanted
            if alt in topics:
                wanted = alt
            else:
                raise InputError(
                    f"{rec.name}: no topic {opts.topic!r}; topics: {', '.join(topics) or 'none'}"
                )
        info = topics[wanted]
        if not info.orientation:
            raise InputError(
                f"{rec.name}: topic {wanted} ({info.msgtype}) has no orientation; pdmp reads "
                "PoseStamped, PoseWithCovarianceStamped, TransformStamped, QuaternionStamped, "
                "Imu, Odometry, TFMessage and Foxglove PoseInFrame/FrameTransform"
            )
        if info.count == 0:
            raise InputError(f"{rec.name}: topic {wanted} has no messages")
        return wanted
    if opts.frame is not None:
        tf = [t for t, i in topics.items() if i.msgtype in TF_TYPES and t != "/tf_static"]
        if len(tf) == 1:
            return tf[0]
        if not tf:
            raise InputError(f"{rec.name}: {option('frame')} given but the file has no TF topic")
        raise InputError(
            f"{rec.name}: several TF topics ({', '.join(tf)}); choose one with {option('topic')}"
        )
    candidates = [
        t for t, i in topics.items() if i.orientation and i.count > 0 and i.msgtype not in TF_TYPES
    ]
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        tf = [t for t, i in topics.items() if i.msgtype in TF_TYPES]
        hint = f" (TF topics {', '.join(tf)}: choose a frame with {option('frame')})" if tf else ""
        raise InputError(f"{rec.name}: no orientation topic{hint}; topics: {', '.join(topics)}")
    listing = ", ".join(f"{t} ({topics[t].msgtype})" for t in candidates)
    raise InputError(
        f"{rec.name}: several orientation topics, choose one with {option('topic')}: {listing}"
    )


def read_recording(
    source: Source, opts: ReadOptions, progress: Callable[[int, int], None] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, str]:
    """Raw ``(t_ns, q_wxyz, p_xyz, description)`` of the chosen stream of a bag or MCAP file."""
    from pdmp_cli.io.recordings import TF_TYPES, open_recording
    from pdmp_cli.io.tf import select_frame

    assert source.path is not None
    if opts.msg_type is not None:
        raise InputError(
            f"{source.name}: {option('msg_type')} says how to read headerless text rows; a "
            "recording names the type of every topic (choose one with "
            f"{option('topic')})"
        )
    with open_recording(source.path, source.name) as rec:
        topic = _choose_topic(rec, opts)
        info = rec.topics[topic]
        if info.msgtype in TF_TYPES:
            if opts.frame is None:
                pairs = sorted({(e.parent, e.child) for e in rec.tf_edges(topic)})
                raise InputError(
                    f"{source.name}: topic {topic} is TF; choose a child frame with "
                    f"{option('frame')} "
                    f"(pairs: {', '.join(f'{p}->{c}' for p, c in pairs)})"
                )
            static = []
            for t, i in rec.topics.items():
                if t != topic and t.rstrip("/").endswith("tf_static") and i.msgtype in TF_TYPES:
                    static = rec.tf_edges(t)
            fs = select_frame(rec.tf_edges(topic), static, opts.frame, opts.parent, source.name)
            t_ns = fs.header_ns if opts.time == "header" else fs.log_ns
            return t_ns, fs.q_wxyz, fs.p_xyz, f"{topic} {fs.parent}->{fs.frame}"
        stream = _one_frame(rec.stream(topic, progress), opts.parent, source.name)
        t_ns = stream.header_ns if opts.time == "header" else stream.log_ns
        if opts.time == "header" and np.all(t_ns == 0):
            raise InputError(
                f"{source.name}: topic {topic} has no header stamps (all zero); use "
                f"{option('time', 'log')}"
            )
        what = f"{topic} ({info.msgtype})"
        if opts.parent is not None:
            what = f"{topic} ({info.msgtype}, header.frame_id {opts.parent!r})"
        return t_ns, stream.q_wxyz, stream.p_xyz, what


def _one_frame(stream, parent: str | None, name: str):
    """The messages of a pose stream in one frame: those whose ``header.frame_id`` is
    ``parent`` when given; refused when the frame id changes and none was chosen (samples
    expressed in two frames are not one motion)."""
    from dataclasses import replace

    if stream.frame_index is None:
        return stream
    # "/map" and "map" are one frame (ROS1's leading slash).
    names = list(dict.fromkeys(n.lstrip("/") for n in stream.frame_names))
    of_raw = np.array([names.index(n.lstrip("/")) for n in stream.frame_names], dtype=np.int64)
    index = of_raw[stream.frame_index]
    if parent is None and len(names) <= 1:
        return stream
    counts = np.bincount(index, minlength=len(names))
    listed = ", ".join(
        f"{n or '(empty)'!r}: {int(c)} messages" for n, c in zip(names, counts, strict=True)
    )
    if parent is None:
        raise InputError(
            f"{name}: topic {stream.topic}: header.frame_id changes mid-recording ({listed}); "
            f"one demonstration is in one frame: keep one with {option('parent', names[0])}"
        )
    want = parent.lstrip("/")
    if want not in names:
        raise InputError(
            f"{name}: topic {stream.topic}: no message has header.frame_id {want!r} ({listed})"
        )
    keep = index == names.index(want)
    if keep.all():
        return stream
    return replace(
        stream,
        header_ns=stream.header_ns[keep],
        log_ns=stream.log_ns[keep],
        q_wxyz=stream.q_wxyz[keep],
        p_xyz=None if stream.p_xyz is None else stream.p_xyz[keep],
        frame_names=(want,),
        frame_index=np.zeros(int(keep.sum()), dtype=np.int64),
    )


def _read_text(source: Source, opts: ReadOptions):
    """The raw columns of a text input, as :func:`~pdmp_cli.io.tabular.read_samples` reads them."""
    from pdmp_cli.io.tabular import read_samples

    return read_samples(
        source.name if source.path is None else str(source.path),
        columns=opts.columns,
        data=source.data,
        fmt=opts.format,
        time=opts.time,
        sha256=source.sha256 or None,
        time_unit=opts.time_unit,
        msg_type=opts.msg_type,
    )


def load_trajectory(
    source: Source, opts: ReadOptions, progress: Callable[[int, int], None] | None = None
) -> Trajectory:
    """The validated, cropped trajectory of an input."""
    if source.kind == "text":
        raw = _read_text(source, opts)
        # Parsed: let a large file's bytes go before validation allocates its own arrays. (A
        # source is read once; its name and sha256 stay.)
        source.data = None
        t, q, p, offset, what = raw.t, raw.q_wxyz, raw.p_xyz, raw.row_offset, None
        time_notes = list(raw.notes)
    else:
        t, q, p, what = read_recording(source, opts, progress)
        offset, time_notes = 1, []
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
    traj.notes[:0] = time_notes
    if opts.start_s is not None or opts.end_s is not None:
        try:
            traj = crop(traj, opts.start_s, opts.end_s)
        except InputError as exc:
            raise exc.prefixed(f"{source.name}: ") from None
    return traj


def _spd_header(source: Source) -> bool:
    """Whether a text input's first line names an SPD profile's matrix entries."""

    if source.data is not None:
        head = source.data[:65536]
    else:
        with open(source.path, "rb") as fh:  # type: ignore[arg-type]
            head = fh.read(65536)
    first = head.decode("utf-8-sig", errors="replace").lstrip().split("\n", 1)[0]
    import re

    if not re.search(r"(^|[,;\t ])[A-Za-z]+_?[1-9][1-9]\s*($|[,;\t ])", first):
        return False  # no matrix entry named: the SPD reader is not even imported
    from pdmp_cli.io.spd_table import is_spd_header

    return is_spd_header(first)


def _inspect_spd(source: Source) -> dict:
    """What an SPD profile CSV holds: its rows, span, matrix size and how many rows a fit
    would refuse (a missing cell, not symmetric, not positive definite or ill-conditioned)."""
    from pdmp_cli.core.methods.spd import MAX_CONDITION, SYMMETRY_TOL, check_spd
    from pdmp_cli.io.spd_table import read_matrices

    table = read_matrices(
        source.name if source.path is None else str(source.path), data=source.data, missing=True
    )
    t, k = table.t_s, table.k
    finite = np.isfinite(t) & np.all(np.isfinite(k), axis=(1, 2))
    _, ok = check_spd(0.5 * (k + np.swapaxes(k, 1, 2)))
    kept = t[finite]
    steps = np.diff(kept)
    median = float(stats.median(steps)) if len(steps) else 0.0
    span = float(kept[-1] - kept[0]) if len(kept) else 0.0
    return {
        "file": source.name,
        "format": "spd profile",
        "samples": len(t),
        "size": int(k.shape[-1]),
        "duration_s": span,
        "rate_hz": (len(kept) - 1) / span if span > 0 else 0.0,
        "median_step_s": median,
        "median_rate_hz": 1.0 / median if median > 0 else 0.0,
        "incomplete_rows": int(np.sum(~finite)),
        "unordered_rows": int(np.count_nonzero(steps <= 0)),
        "asymmetric_rows": int(np.sum(finite & ~(table.asymmetry <= SYMMETRY_TOL))),
        "not_spd_rows": int(np.sum(finite & ~ok)),
        "max_condition": MAX_CONDITION,
        "notes": [],
    }


def inspect_source(source: Source, opts: ReadOptions) -> dict:
    """What an input holds: for recordings every topic (type, count, duration, rate, whether pdmp
    can take an orientation, TF frame pairs); for text the detected columns and span."""
    from pdmp_cli.io.recordings import TF_TYPES, open_recording

    if source.kind == "text" and opts.columns is None and _spd_header(source):
        return _inspect_spd(source)
    if source.kind == "text" and opts.columns is None and _spd_header(source):
        return _inspect_spd(source)
    if source.kind == "text":
        raw = _read_text(source, opts)
        t = raw.t
        usable = np.all(np.isfinite(raw.q_wxyz), axis=1)
        if t.dtype.kind == "f":
            usable &= np.isfinite(t)
        if raw.p_xyz is not None:
            usable &= np.all(np.isfinite(raw.p_xyz), axis=1)
        kept = raw.seconds_from(t[usable][0]) if usable.any() else np.zeros(0)
        kept = kept[usable]
        span = float(kept[-1] - kept[0]) if len(kept) else 0.0
        steps = np.diff(kept)
        backwards = int(np.count_nonzero(kept[1:] <= np.maximum.accumulate(kept)[:-1]))
        median = float(stats.median(steps)) if len(steps) else 0.0
        return {
            "file": source.name,
            "format": "text",
            "samples": len(t),
            "incomplete_rows": int(len(t) - usable.sum()),
            "unordered_rows": backwards,
            "notes": list(raw.notes),
            "duration_s": span,
            "rate_hz": (len(kept) - 1) / span if span > 0 else 0.0,
            "median_step_s": median,
            "median_rate_hz": 1.0 / median if median > 0 else 0.0,
            "columns": list(raw.columns),
            "header_rows": raw.header_rows,
            "layout": raw.layout or None,
            "position": raw.p_xyz is not None,
        }
    assert source.path is not None
    with open_recording(source.path, source.name) as rec:
        topics = []
        for name, info in rec.topics.items():
            first = last = None
            count = 0
            for t, _ in rec.raw(name):
                first = t if first is None else min(first, t)
                last = t if last is None else max(last, t)
                count += 1
            info.count, info.start_ns, info.end_ns = count, first, last
            if info.msgtype in TF_TYPES:
                info.tf_pairs = sorted({(e.parent, e.child) for e in rec.tf_edges(name)})
            topics.append(
                {
                    "topic": name,
                    "type": info.msgtype,
                    "encoding": info.encoding,
                    "count": info.count,
                    "duration_s": info.duration_s,
                    "rate_hz": info.rate_hz,
                    "orientation": info.orientation,
                    "tf_pairs": [list(p) for p in info.tf_pairs],
                    "message_types": list(info.msgtypes),
                    "publishers": [{"node": n, "count": c} for n, c in info.publishers],
                }
            )
    return {"file": source.name, "format": source.kind, "topics": topics}
