"""The readers of recordings (ROS 1 bags, ROS 2 bags, MCAP files): one stream chosen by topic,
TF frame and header frame, and what a recording holds.

The ``read`` and ``inspect`` functions of the ``bag`` and ``mcap`` entries of
:data:`pdmp_cli.io.formats.CONTAINERS`; rosbags and mcap are imported when a file is opened.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pdmp_cli.core.errors import InputError, option
from pdmp_cli.io.sources import ReadOptions, Samples, Source

__all__ = ["inspect_recording", "read_recording"]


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
) -> Samples:
    """The chosen stream of a bag or MCAP file: times in int64 nanoseconds, the description
    names the topic (and the frames of a TF stream)."""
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
            return Samples(t_ns, fs.q_wxyz, fs.p_xyz, what=f"{topic} {fs.parent}->{fs.frame}")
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
        return Samples(t_ns, stream.q_wxyz, stream.p_xyz, what=what)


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


def inspect_recording(source: Source, opts: ReadOptions) -> dict:
    """Every topic of a bag or MCAP file: type, count, duration, rate, whether pdmp can take an
    orientation from it, its TF frame pairs and publishers."""
    from pdmp_cli.io.recordings import TF_TYPES, open_recording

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
