"""ROS1 bags, ROS2 bags (sqlite3 or MCAP storage) and bare MCAP files, read without ROS.

``rosbags`` reads ``.bag`` files, rosbag2 folders and bare ``.db3`` files; ``mcap`` reads bare
``.mcap`` files, whose channels may be CDR (ros2 profile, decoded with the schema the file carries)
or JSON (Foxglove schemas). Every reader yields, per topic, the raw messages and their log times;
orientations are decoded by :mod:`pdmp_cli.io.rawdecode` where the layout is fixed, else by full
deserialisation. Quaternions leave this module as ``w, x, y, z``; times as int64 nanoseconds.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pdmp_cli.core.errors import InputError
from pdmp_cli.io import rawdecode
from pdmp_cli.io.messages import (
    BadPayload,
    TfEdge,
    indexed,
    pose_fields,
    short_error,
    transforms_of,
)

__all__ = [
    "ORIENTATION_TYPES",
    "TF_TYPES",
    "Recording",
    "Stream",
    "TfEdge",
    "TopicInfo",
    "open_recording",
]

TF_TYPES = frozenset(
    {"tf2_msgs/msg/TFMessage", "foxglove.FrameTransform", "foxglove.FrameTransforms"}
)
ORIENTATION_TYPES = frozenset({*rawdecode.LAYOUTS, "foxglove.PoseInFrame", "foxglove.PosesInFrame"})


@dataclass
class TopicInfo:
    """One topic: type, count, time span (log times, ns), and what pdmp can take from it."""

    name: str
    msgtype: str
    encoding: str
    count: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    tf_pairs: list[tuple[str, str]] = field(default_factory=list)
    # Where the container records them: every message type on the topic, and (ROS1 bags) the
    # publishing nodes with their message counts.
    msgtypes: tuple[str, ...] = ()
    publishers: tuple[tuple[str, int], ...] = ()

    @property
    def orientation(self) -> bool:
        return self.msgtype in ORIENTATION_TYPES or self.msgtype in TF_TYPES

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) * 1e-9

    @property
    def rate_hz(self) -> float:
        d = self.duration_s
        return (self.count - 1) / d if d > 0 and self.count > 1 else 0.0


@dataclass(frozen=True)
class Stream:
    """Orientation samples of one topic, in message order.

    Attributes
    ----------
    header_ns, log_ns : ndarray, shape (n,), int64 nanoseconds (header stamp; bag log time)
    q_wxyz : ndarray, shape (n, 4), w x y z, as recorded (not normalised)
    p_xyz : ndarray, shape (n, 3), or None
    frame_names : the distinct ``header.frame_id`` values, in order of first appearance
    frame_index : ndarray, shape (n,), each message's index into ``frame_names``
    """

    topic: str
    msgtype: str
    header_ns: np.ndarray
    log_ns: np.ndarray
    q_wxyz: np.ndarray
    p_xyz: np.ndarray | None
    frame_names: tuple[str, ...] = ()
    frame_index: np.ndarray | None = None


class Recording:
    """An opened recording. Use :func:`open_recording`; close with ``close()`` or ``with``."""

    name: str
    topics: dict[str, TopicInfo]

    def raw(self, topic: str) -> Iterator[tuple[int, bytes]]:
        """(log time ns, serialised message) of one topic, in file order."""
        raise NotImplementedError

    def deserialize(self, topic: str, data: bytes) -> Any:
        """One message as an object (ROS) or a dict (JSON)."""
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- what users ask for -----------------------------------------------------------------
    def check_one_source(self, topic: str) -> None:
        """Refuse a topic that mixes message types, or (not TF, where many nodes publish by
        design) a topic with several publishers: their samples would interleave into one
        stream."""
        info = self.topics[topic]
        if len(info.msgtypes) > 1:
            raise InputError(
                f"{self.name}: topic {topic} carries {len(info.msgtypes)} message types "
                f"({', '.join(info.msgtypes)}): one demonstration is one type from one source; "
                "record them on separate topics, or split the recording by type"
            )
        if len(info.publishers) > 1 and info.msgtype not in TF_TYPES:
            listed = ", ".join(f"{p} ({n} messages)" for p, n in info.publishers)
            first = info.publishers[0][0]
            raise InputError(
                f"{self.name}: topic {topic} has {len(info.publishers)} publishers ({listed}), "
                "whose samples would interleave into one stream; keep one, e.g. rosbag filter "
                f"IN.bag OUT.bag \"topic == '{topic}' and "
                f"m._connection_header['callerid'] == '{first}'\""
            )

    def stream(self, topic: str, progress: Callable[[int, int], None] | None = None) -> Stream:
        """Orientation samples of a pose-like topic (not TF, see :meth:`tf_edges`)."""
        self.check_one_source(topic)
        info = self.topics[topic]
        log_ns: list[int] = []
        raws: list[bytes] = []
        total = info.count
        for i, (t, data) in enumerate(self.raw(topic)):
            log_ns.append(t)
            raws.append(data)
            if progress is not None and i % 20000 == 0:
                progress(i, total)
        if not raws:
            raise InputError(f"{self.name}: topic {topic} has no messages")
        log = np.asarray(log_ns, dtype=np.int64)
        fast = None
        if info.encoding in ("cdr", "ros1"):
            fast = rawdecode.decode(raws, info.msgtype, cdr=info.encoding == "cdr")
        if fast is not None:
            stream = Stream(
                topic,
                info.msgtype,
                fast.stamp_ns,
                log,
                fast.q_wxyz,
                fast.p_xyz,
                fast.frame_names,
                fast.frame_index,
            )
            cov0 = fast.cov0
        else:
            stream, cov0 = self._stream_slow(topic, info.msgtype, raws, log)
        if info.msgtype == "sensor_msgs/msg/Imu":
            no_orientation = np.all(stream.q_wxyz == 0.0, axis=1)
            if cov0 is not None:
                no_orientation |= cov0 == -1.0  # REP 145: orientation not provided
            if np.all(no_orientation):
                raise InputError(
                    f"{self.name}: topic {topic} ({info.msgtype}) carries no orientation "
                    "(all quaternions zero or orientation_covariance[0] = -1)"
                )
        if progress is not None:
            progress(total, total)
        return stream

    def _stream_slow(
        self, topic: str, msgtype: str, raws: list[bytes], log: np.ndarray
    ) -> tuple[Stream, np.ndarray | None]:
        stamps, qs, ps, cov0, frames = [], [], [], [], []
        for number, data in enumerate(raws, start=1):
            msg = self.deserialize(topic, data)
            try:
                header_stamp, q, p, frame = pose_fields(msgtype, msg)
            except BadPayload as exc:
                raise InputError(f"{self.name}: topic {topic}, message {number}: {exc}") from None
            stamps.append(header_stamp)
            qs.append(q)
            ps.append(p)
            frames.append(frame)
            if msgtype == "sensor_msgs/msg/Imu":
                cov0.append(float(msg.orientation_covariance[0]))
        has_p = any(p is not None for p in ps)
        p_arr = np.array([p if p is not None else (np.nan,) * 3 for p in ps]) if has_p else None
        stream = Stream(
            topic,
            msgtype,
            np.asarray(stamps, dtype=np.int64),
            log,
            np.asarray(qs, dtype=float),
            p_arr,
            *indexed(frames),
        )
        return stream, (np.asarray(cov0) if cov0 else None)

    def tf_edges(self, topic: str) -> list[TfEdge]:
        """Every transform in a TF topic (``tf2_msgs/TFMessage`` or Foxglove FrameTransform)."""
        self.check_one_source(topic)
        msgtype = self.topics[topic].msgtype
        edges: list[TfEdge] = []
        for number, (log, data) in enumerate(self.raw(topic), start=1):
            msg = self.deserialize(topic, data)
            try:
                edges.extend(transforms_of(msgtype, msg, log))
            except BadPayload as exc:
                raise InputError(f"{self.name}: topic {topic}, message {number}: {exc}") from None
        return edges


# -- rosbags: ROS1 bags, rosbag2 folders, bare .db3 ------------------------------------------------
class _RosbagsRecording(Recording):
    def __init__(self, path: Path, name: str) -> None:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.typesys import Stores, get_typestore

        self.name = name
        try:
            try:
                self._reader = AnyReader([path])
                self._reader.open()
            except AnyReaderError as exc:
                if "no type definitions" not in str(exc):
                    raise
                # Older rosbag2 files carry no message definitions: use ROS2 Humble's (loading
                # that store costs a few hundred ms, so only when needed).
                self._reader = AnyReader(
                    [path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)
                )
                self._reader.open()
        except (AnyReaderError, OSError, KeyError, ValueError, AssertionError) as exc:
            raise InputError(f"{name}: cannot read the bag: {short_error(exc)}") from None
        except Exception as exc:  # rosbags raises assorted errors on corrupt files
            raise InputError(
                f"{name}: cannot read the bag (corrupt or truncated?): {short_error(exc)}"
            ) from None
        self._conns: dict[str, list[Any]] = {}
        for c in self._reader.connections:
            self._conns.setdefault(c.topic, []).append(c)
        encoding = "cdr" if self._reader.is2 else "ros1"
        self.topics = {}
        for t, conns in sorted(self._conns.items()):
            publishers: dict[str, int] = {}
            for c in conns:
                caller = getattr(c.ext, "callerid", None)  # ROS1 connection headers have it
                if caller:
                    publishers[caller] = publishers.get(caller, 0) + c.msgcount
            self.topics[t] = TopicInfo(
                t,
                conns[0].msgtype,
                encoding,
                count=sum(c.msgcount for c in conns),
                msgtypes=tuple(dict.fromkeys(c.msgtype for c in conns)),
                publishers=tuple(publishers.items()),
            )

    def raw(self, topic: str) -> Iterator[tuple[int, bytes]]:
        try:
            for _, t, data in self._reader.messages(connections=self._conns[topic]):
                yield t, bytes(data)
        except Exception as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(
                f"{self.name}: cannot read topic {topic} (corrupt or truncated bag?): "
                f"{short_error(exc)}"
            ) from None

    def deserialize(self, topic: str, data: bytes) -> Any:
        try:
            return self._reader.deserialize(data, self._conns[topic][0].msgtype)
        except Exception as exc:
            raise InputError(
                f"{self.name}: cannot decode a {topic} message: {short_error(exc)}"
            ) from None

    def close(self) -> None:
        self._reader.close()


# -- mcap: bare .mcap files, CDR or JSON channels ------------------------------------------------
class _McapRecording(Recording):
    def __init__(self, path: Path, name: str) -> None:
        from mcap.exceptions import McapError
        from mcap.reader import make_reader

        self.name = name
        self._fh = open(path, "rb")  # closed in close()
        try:
            self._reader = make_reader(self._fh)
            summary = self._reader.get_summary()
        except (McapError, OSError, ValueError, EOFError, Exception) as exc:
            self._fh.close()
            raise InputError(
                f"{name}: cannot read the MCAP file (corrupt or truncated?): {short_error(exc)}"
            ) from None
        if summary is None:
            self._fh.close()
            raise InputError(f"{name}: the MCAP file has no summary section (truncated?)")
        self._summary = summary
        self._typestores: dict[int, Any] = {}
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        self.topics = {}
        self._channel_of: dict[str, int] = {}
        for cid, ch in sorted(summary.channels.items(), key=lambda kv: (kv[1].topic, kv[0])):
            schema = summary.schemas.get(ch.schema_id)
            msgtype = _normalise_type(schema.name if schema else "")
            info = self.topics.get(ch.topic)
            if info is None:  # the first channel of a topic decides its type and encoding
                self.topics[ch.topic] = TopicInfo(
                    ch.topic,
                    msgtype,
                    ch.message_encoding,
                    count=int(counts.get(cid, 0)),
                    msgtypes=(msgtype,),
                )
                self._channel_of[ch.topic] = cid
            else:  # more channels on it: every one's messages are read, so all must agree
                info.count += int(counts.get(cid, 0))
                if msgtype not in info.msgtypes:
                    info.msgtypes = (*info.msgtypes, msgtype)

    def raw(self, topic: str) -> Iterator[tuple[int, bytes]]:
        try:
            for _, _, message in self._reader.iter_messages(topics=[topic], log_time_order=False):
                yield int(message.log_time), message.data
        except Exception as exc:
            raise InputError(
                f"{self.name}: cannot read topic {topic} (corrupt or truncated "
                f"MCAP?): {short_error(exc)}"
            ) from None

    def _typestore(self, topic: str) -> Any:
        cid = self._channel_of[topic]
        if cid not in self._typestores:
            from rosbags.typesys import (
                Stores,
                get_types_from_idl,
                get_types_from_msg,
                get_typestore,
            )

            ch = self._summary.channels[cid]
            schema = self._summary.schemas[ch.schema_id]
            store = get_typestore(Stores.EMPTY)
            text = schema.data.decode()
            if schema.encoding == "ros2idl":
                store.register(get_types_from_idl(text))
            else:
                store.register(_types_from_concatenated_msg(text, schema.name, get_types_from_msg))
            self._typestores[cid] = store
        return self._typestores[cid]

    def deserialize(self, topic: str, data: bytes) -> Any:
        info = self.topics[topic]
        try:
            if info.encoding == "json":
                return json.loads(data)
            if info.encoding == "cdr":
                return self._typestore(topic).deserialize_cdr(data, info.msgtype)
        except Exception as exc:
            raise InputError(
                f"{self.name}: cannot decode a {topic} message: {short_error(exc)}"
            ) from None
        raise InputError(
            f"{self.name}: topic {topic} is {info.encoding}-encoded; pdmp reads cdr (ros2) "
            "and json MCAP channels"
        )

    def close(self) -> None:
        self._fh.close()


def _types_from_concatenated_msg(text: str, name: str, parse: Callable[..., Any]) -> dict:
    """A ros2msg schema: the main definition, then ``MSG: pkg/Type`` sections of dependencies."""
    sep = "=" * 80
    parts = [p.strip("\n") for p in text.split(sep)]
    types = dict(parse(parts[0], _normalise_type(name)))
    for part in parts[1:]:
        header, _, body = part.strip().partition("\n")
        if header.startswith("MSG: "):
            types.update(parse(body, _normalise_type(header[5:].strip())))
    return types


def _normalise_type(name: str) -> str:
    """``geometry_msgs/PoseStamped`` -> ``geometry_msgs/msg/PoseStamped``; others unchanged."""
    parts = name.split("/")
    if len(parts) == 2 and parts[0] and parts[1]:
        return f"{parts[0]}/msg/{parts[1]}"
    return name


def open_recording(path: Path, name: str) -> Recording:
    """Open a ``.bag``, a rosbag2 folder, a ``.db3`` or an ``.mcap`` file."""
    if path.is_dir():
        if not (path / "metadata.yaml").exists():
            raise InputError(f"{name}: a folder but not a rosbag2 bag (no metadata.yaml)")
        return _RosbagsRecording(path, name)
    if path.suffix == ".mcap":
        return _McapRecording(path, name)
    if path.suffix in (".bag", ".db3"):
        return _RosbagsRecording(path, name)
    raise InputError(f"{name}: expected a .bag, .db3, .mcap file or a rosbag2 folder")
