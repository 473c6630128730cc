"""What ``pdmp follow`` reads and writes: input rows (CSV on a pipe or in a text file, a
recording's messages, paced at their stamps) and output rows (CSV flushed in bursts as they
come, or a recording written whole)."""

from __future__ import annotations

from pdmp_cli.cli import output

ABSENT = "no message"
"""The problem of a row that no input gave: a live topic's last sample repeated at the time now
while its publisher is silent (followed as still input, never locked)."""

MAX_COLLECTED_ROWS = 20_000_000
"""Most rows kept in memory for an output that is not streamed (a recording, TUM)."""


def _is_stream(source: str) -> bool:
    """Whether a path names a pipe or device (a FIFO, ``/dev/stdin``, ``<(...)``): read once, as
    CSV rows (a second open, or a peek before it, would lose what was read)."""
    import os
    import stat

    try:
        return not stat.S_ISREG(os.stat(source).st_mode) and not os.path.isdir(source)
    except OSError:
        return False


def _reads_as_rows(source: str, read: dict) -> bool:
    """Whether a file is a headed CSV that the row reader takes as it takes stdin (so a file and
    the same bytes through a pipe are followed alike): text, a header row, no recording option."""
    from pdmp_cli.cli.options import RECORDING_ONLY
    from pdmp_cli.io.sources import detect

    if read.get("format") not in (None, "auto", "csv"):
        return False
    if any(
        read.get(key) not in (None, False, "auto", "header")
        for key in RECORDING_ONLY
        if key != "format"
    ):
        return False
    try:
        with open(source, "rb") as fh:
            head = fh.read(1 << 16)
    except OSError:
        return False  # the recording reader names the problem
    from pathlib import Path

    if detect(head, Path(source)) != "text":
        return False
    line = next((x for x in head.decode("utf-8", "replace").splitlines() if x.strip()), "")
    if line.lstrip().startswith("#"):
        return False  # TUM comments, EuRoC's header: the file reader's formats
    from pdmp_cli.io.tabular import is_number

    cells = line.replace(";", ",").replace("\t", ",").replace(" ", ",").split(",")
    return not all(is_number(c) for c in cells if c.strip())


def _never() -> bool:
    return False


def _always() -> bool:
    return True


BURST_BYTES = 1 << 16
"""Most output held back while more input is already waiting."""


def _bursts(chunks, waiting):
    """The chunks, joined while ``waiting()`` says another input row has already arrived (a
    burst gets one write and one flush), each passed on as soon as the input pauses: a live
    row-by-row stream is answered row by row."""
    held: list[bytes] = []
    size = 0
    try:
        for chunk in chunks:
            held.append(chunk)
            size += len(chunk)
            if size >= BURST_BYTES or not waiting():
                yield b"".join(held)
                held, size = [], 0
    except Exception:
        if held:  # the rows before a refusal are written, as its message says
            yield b"".join(held)
        raise
    if held:
        yield b"".join(held)


def _csv_rows(source: str, read: dict):
    """The rows of CSV text as they arrive, from stdin or a file, and a function saying whether
    another line has already arrived. Rows are (where, t, q, problem): ``t`` as the row reader
    gives it (int nanoseconds or float seconds), ``problem`` what is wrong with the row (or
    None). Notes (a guessed unit, a detected message type) are printed when they arise."""
    from pdmp_cli.cli.options import refuse_row_type
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.linestream import Arrivals
    from pdmp_cli.io.tabular import display_name, stdin_bytes

    refuse_row_type(read)
    name = display_name(source)
    try:
        stream = stdin_bytes() if source == "-" else open(source, "rb")
    except OSError as exc:
        raise InputError(f"{name}: cannot read: {exc.strerror}") from None
    arrivals = Arrivals.direct(stream, name)  # nothing has read from it yet
    return _rows_of(arrivals, stream, name, read), arrivals.waiting


def _rows_of(arrivals, stream, name: str, read: dict):
    from pdmp_cli.io.linestream import iter_rows

    with stream:
        notes: list = []
        rows = iter_rows(
            arrivals,
            name,
            columns=read["columns"],
            msg_type=read["msg_type"],
            time_unit=read["time_unit"],
            notes=notes,
        )
        for row in rows:
            if notes:
                for note in notes:
                    output.info(note)
                notes.clear()
            yield f"{name}: line {row.line}", row.t, row.q_wxyz, row.problem


def _paced(rows):
    """The rows, each passed on no sooner than its time after the first row's."""
    import math
    import time

    from pdmp_cli.io.linestream import seconds_between

    first = None
    start = time.monotonic()
    for row in rows:
        t = row[1]
        if row[3] is None and (isinstance(t, int) or math.isfinite(t)):
            if first is None:
                first = t
            wait = start + seconds_between(first, t) - time.monotonic()
            if wait > 0:
                time.sleep(min(wait, 3600.0))
        yield row


def _recording_rows(source: str, read: dict):
    """(where, t, q, None) of a recording's samples."""
    from pdmp_cli.cli.readers import load

    traj = load(source, read)
    for i, (t, q) in enumerate(zip(traj.t_s.tolist(), traj.q_wxyz.tolist(), strict=True)):
        yield f"{traj.source}: sample {i + 1}", t, q, None


def _with_header(header: str, lines):
    yield (header + "\n").encode()
    yield from lines


_ROW = "%r,%.9f,%.9g,%.12f,%.12f,%.12f,%.12f,%.9g,%.9g,%.9g,%d"


def _csv_line(s) -> bytes:
    q, w = s.q_wxyz.tolist(), s.omega.tolist()
    text = _ROW % (s.t_s, s.phase, s.frequency_hz, *q, *w, s.locked)
    if s.p_xyz is not None:
        p = s.p_xyz.tolist()
        text += f",{p[0]:.9g},{p[1]:.9g},{p[2]:.9g}"
    if s.stiffness is not None:
        import numpy as np

        k = s.stiffness
        n = len(k)
        text += "".join(f",{k[i, j]:.12g}" for i in range(n) for j in range(i, n))
        text += "".join(f",{v:.12g}" for v in np.linalg.eigvalsh(k).tolist())
    return (text + "\n").encode()


def _write_collected(states, output_path: str | None, pose: bool, ros_distro: str) -> None:
    """A recording or TUM file of the followed states (collected, then written atomically)."""
    import numpy as np

    from pdmp_cli.core.dmp.rollout import Rollout
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.export import write_trajectory

    t, q, w, p = [], [], [], []
    for s in states:
        if len(t) >= MAX_COLLECTED_ROWS:
            raise InputError(
                f"{output_path}: more than {MAX_COLLECTED_ROWS} rows for a file written at the "
                "end; write CSV (streamed) instead"
            )
        t.append(s.t_s)
        q.append(s.q_wxyz)
        w.append(s.omega)
        if pose:
            p.append(s.p_xyz)
    if not t:
        return
    roll = Rollout(
        t_s=np.asarray(t),
        q_wxyz=np.asarray(q),
        omega=np.asarray(w),
        velocity=np.zeros((len(t), 3)),
        p_xyz=np.asarray(p) if pose else None,
    )
    write_trajectory(roll, output_path, emit_chunks=output.emit_chunks, ros_distro=ros_distro)


def _row_problem(t: float, q, last: float, max_step: float, tolerance: float) -> str | None:
    """What makes a row unfit to follow, or None."""
    import math

    if not math.isfinite(t):
        return "a missing or non-finite time"
    w, x, y, z = q
    norm = math.sqrt(w * w + x * x + y * y + z * z)  # NaN or inf if any value is
    if not math.isfinite(norm):
        return "a missing or non-finite value"
    if abs(norm - 1.0) > tolerance:
        return f"a quaternion norm of {norm:.6g} (expected 1 within {tolerance})"
    if not t > last:
        return f"time {t!r} s not after the previous row's {last!r} s"
    if t - last > max_step and last > -math.inf:
        return f"time {t!r} s is {t - last:.6g} s after the previous row's (a bad stamp?)"
    return None
