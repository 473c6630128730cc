"""Reproductions written as recordings a robot stack replays: ROS2 MCAP, ROS1 bag, ROS2 bag folder.

Each sample becomes a ``geometry_msgs/PoseStamped`` (the orientation, and the position where the
model has one, else zero) stamped ``stamp_start + t``. Written with rosbags' writers into a
temporary place next to the target, then renamed, so a failed export leaves nothing behind.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from pdmp_cli.core.errors import InputError
from pdmp_cli.io.bagwriter import Series, write_recording

__all__ = ["EXPORT_KINDS", "export_kind", "write_export"]

EXPORT_KINDS = ("mcap", "bag", "folder")


def export_kind(path: str) -> str | None:
    """``mcap`` for ``*.mcap``, ``bag`` for ``*.bag``, ``folder`` for a path ending in ``/``;
    ``None`` for anything else (a CSV)."""
    if path.endswith("/"):
        return "folder"
    suffix = Path(path).suffix.lower()
    return {".mcap": "mcap", ".bag": "bag"}.get(suffix)


def write_export(
    path: str,
    t_s: np.ndarray,
    q_wxyz: np.ndarray,
    p_xyz: np.ndarray | None,
    *,
    topic: str,
    frame_id: str,
    stamp_start_ns: int,
) -> Path:
    """Write the rollout as PoseStamped messages; returns the path written."""
    kind = export_kind(path)
    target = Path(path.rstrip("/"))
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{path}: folder {parent} does not exist")
    if target.exists() and kind == "folder":
        raise InputError(f"{path}: already exists; a ROS2 bag folder is written only anew")
    stamps = stamp_start_ns + np.round(np.asarray(t_s) * 1e9).astype(np.int64)
    positions = np.zeros((len(t_s), 3)) if p_xyz is None else p_xyz
    series = [
        Series(
            topic,
            "geometry_msgs/msg/PoseStamped",
            stamps,
            q_wxyz,
            positions,
            frame_id=frame_id,
            log_offset_ns=0,
        )
    ]
    work = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=parent))
    try:
        if kind == "bag":
            written = write_recording(work / target.name, "ros1", series)
        elif kind == "mcap":
            folder = write_recording(work / "bag", "mcap", series)
            written = next(folder.glob("*.mcap"))
        elif kind == "folder":
            written = write_recording(work / target.name, "sqlite3", series)
        else:
            raise InputError(f"{path}: expected a .mcap, .bag or folder/ output for a recording")
        if target.exists() and target.is_file():
            target.unlink()
        written.rename(target)
    except InputError:
        raise
    except Exception as exc:  # rosbags' writer errors (permissions, names) become one line
        raise InputError(f"{path}: cannot write the recording: {exc}") from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target
