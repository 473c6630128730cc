"""Test helper: MCAP files with JSON-encoded Foxglove messages, written with mcap's writer (what
Foxglove and non-ROS loggers record), for pdmp's JSON MCAP reader to read back."""

from __future__ import annotations

import json
from pathlib import Path

from pdmp_cli.io.bagwriter import Series

__all__ = ["write_json_mcap"]


def write_json_mcap(path: Path, series: list[Series]) -> Path:
    """An MCAP file with JSON-encoded Foxglove messages: ``foxglove.PoseInFrame`` for pose
    series, ``foxglove.FrameTransform`` for ``tf2_msgs/msg/TFMessage`` series."""
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="pdmp tests")
        for s in series:
            name = (
                "foxglove.FrameTransform"
                if s.msgtype.endswith("TFMessage")
                else "foxglove.PoseInFrame"
            )
            schema = w.register_schema(
                name=name, encoding="jsonschema", data=json.dumps({"type": "object"}).encode()
            )
            channel = w.register_channel(topic=s.topic, message_encoding="json", schema_id=schema)
            for i in range(len(s.stamp_ns)):
                ns = int(s.stamp_ns[i])
                stamp = {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}
                w_, x, y, z = (float(v) for v in s.q_wxyz[i])
                p = (0.0, 0.0, 0.0) if s.p_xyz is None else tuple(float(v) for v in s.p_xyz[i])
                frame = s.frame_id[i] if isinstance(s.frame_id, list) else s.frame_id
                if name == "foxglove.PoseInFrame":
                    msg = {
                        "timestamp": stamp,
                        "frame_id": frame,
                        "pose": {
                            "position": {"x": p[0], "y": p[1], "z": p[2]},
                            "orientation": {"x": x, "y": y, "z": z, "w": w_},
                        },
                    }
                else:
                    msg = {
                        "timestamp": stamp,
                        "parent_frame_id": frame,
                        "child_frame_id": s.child_frame_id,
                        "translation": {"x": p[0], "y": p[1], "z": p[2]},
                        "rotation": {"x": x, "y": y, "z": z, "w": w_},
                    }
                w.add_message(
                    channel_id=channel,
                    log_time=ns + s.log_offset_ns,
                    data=json.dumps(msg).encode(),
                    publish_time=ns + s.log_offset_ns,
                )
        w.finish()
    return path
