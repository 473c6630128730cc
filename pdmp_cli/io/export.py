"""Writing trajectories and reproductions in any format of :data:`pdmp_cli.io.formats.WRITERS`.

:func:`write_trajectory` picks the writer from the output's name. Text formats (CSV, TUM) are
encoded piece by piece, so a streamed rollout of any length is written in bounded memory.
Recordings a robot stack replays (ROS 2 MCAP, ROS 1 bag, ROS 2 bag folder) are written whole by
:func:`write_export`: each sample a ``geometry_msgs/PoseStamped`` (the orientation, and the
position where there is one, else zero) stamped ``stamp_start + t``, with rosbags' writers, into a
temporary place next to the target, then renamed, so a failed export leaves nothing behind.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from pdmp_cli.core.errors import InputError, OutputError
from pdmp_cli.io.bagwriter import Series, write_recording
from pdmp_cli.io.formats import Writer, writer_for

__all__ = ["write_export", "write_trajectory"]


def write_trajectory(
    data: Any,
    path: str | None,
    *,
    topic: str = "/pdmp/pose",
    frame_id: str = "world",
    stamp_start_s: float | None = None,
    emit_chunks: Callable[[Iterator[bytes], str | None], None] | None = None,
    ros_distro: str | None = None,
) -> Writer:
    """Write a trajectory or reproduction in the format its name asks for.

    Parameters
    ----------
    data : a :class:`~pdmp_cli.core.trajectory.Trajectory`, a
        :class:`~pdmp_cli.core.dmp.quaternion_dmp.Rollout`, or an iterable of them (consecutive
        pieces of one, e.g. from ``rollout_stream``)
    path : output file (``None``/``-``: stdout, only with ``emit_chunks``)
    topic, frame_id : of the PoseStamped messages of a recording
    stamp_start_s : stamp of the first sample, Unix seconds; default: now for recordings, 0 for
        TUM (CSV keeps ``t`` from the start)
    emit_chunks : how text is delivered (the CLI passes its stdout-or-atomic-file writer);
        default: the file, atomically
    ros_distro : the ROS 2 distribution a ROS 2 bag folder or MCAP file must open in
        (:data:`~pdmp_cli.io.bagwriter.ROS2_DISTROS`; default: the oldest LTS in service)

    Returns
    -------
    The :class:`~pdmp_cli.io.formats.Writer` used.
    """
    writer = writer_for(path)
    pieces: Iterable[Any] = [data] if hasattr(data, "t_s") else data
    if writer.streams:
        encode = writer.load()
        start = 0.0 if stamp_start_s is None else stamp_start_s
        chunks = (
            encode(piece, first=k == 0, stamp_start_s=start) for k, piece in enumerate(pieces)
        )
        if emit_chunks is not None:
            emit_chunks(chunks, path)
        elif path in (None, "-"):
            raise InputError("write_trajectory: give an output path")
        else:
            from pdmp_cli.io.atomic import write_all, write_atomic

            def write(tmp: str) -> None:
                with open(tmp, "wb") as fh:
                    for chunk in chunks:
                        write_all(fh, chunk)

            write_atomic(path, write)
        return writer
    assert path is not None
    parts = list(pieces)
    t = np.concatenate([p.t_s for p in parts])
    q = np.concatenate([p.q_wxyz for p in parts])
    p_xyz = None if parts[0].p_xyz is None else np.concatenate([p.p_xyz for p in parts])
    stamp_ns = time.time_ns() if stamp_start_s is None else round(stamp_start_s * 1e9)
    writer.load()(
        path,
        t,
        q,
        p_xyz,
        topic=topic,
        frame_id=frame_id,
        stamp_start_ns=stamp_ns,
        ros_distro=ros_distro,
    )
    return writer


def write_export(
    path: str,
    t_s: np.ndarray,
    q_wxyz: np.ndarray,
    p_xyz: np.ndarray | None,
    *,
    topic: str,
    frame_id: str,
    stamp_start_ns: int,
    ros_distro: str | None = None,
) -> Path:
    """Write the samples as PoseStamped messages (the format from the name: ``.mcap``, ``.bag``,
    ``folder/``); returns the path written."""
    kind = writer_for(path).name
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
    try:
        work = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=parent))
    except OSError as exc:  # read-only, no permission, no space: about the user's path
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    try:
        if kind == "bag":
            written = write_recording(work / target.name, "ros1", series)
        elif kind == "mcap":
            folder = write_recording(work / "bag", "mcap", series, ros_distro=ros_distro)
            written = next(folder.glob("*.mcap"))
        elif kind == "folder":
            written = write_recording(work / target.name, "sqlite3", series, ros_distro=ros_distro)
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
