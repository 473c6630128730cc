"""The only place that writes to the terminal: data to stdout (or a file), messages to stderr."""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import typer

__all__ = [
    "ClosedPipe",
    "emit",
    "emit_chunks",
    "error",
    "info",
    "printable",
    "refuse_overwrite",
    "writer_for",
]


class ClosedPipe(Exception):
    """stdout was closed by the reader (``pdmp generate m.json | head``)."""


def printable(text: str) -> str:
    """``text`` with control and format characters escaped (``\\x1b``, ``\\n``, ``\\u202e``):
    names that come from files (topics, frame ids, columns, paths) can neither drive the
    terminal nor forge a second ``pdmp:`` line."""
    import unicodedata

    out = []
    for ch in text:
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp"):
            code = ord(ch)
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}")
        else:
            out.append(ch)
    return "".join(out)


@functools.cache
def _flags() -> dict[str, tuple[str, bool]]:
    """Each declared option's flag, and whether it is a yes/no flag."""
    from pdmp_cli.core.options import OSCILLATOR_OPTIONS, all_params

    return {p.name: (p.flag, p.kind == "bool") for p in (*OSCILLATOR_OPTIONS, *all_params())}


def flag_spelling(name: str, value: Any) -> str:
    """How the command line names an option a message suggests: ``--period 0.39``,
    ``--force``, ``--orientation-only`` for ``position=False``, ``--start`` (see
    :func:`pdmp_cli.core.errors.option`)."""
    flag, yes_no = _flags().get(name) or ("--" + name.replace("_", "-"), False)
    return flag if value is ... or value is True or yes_no else f"{flag} {value}"


def spelled(message: str) -> str:
    """``message`` (a string, a core :class:`~pdmp_cli.core.errors.Message` or error) with its
    option references spelled as flags."""
    from pdmp_cli.core.errors import render

    template = getattr(message, "template", None)
    return str(message) if template is None else render(template, flag_spelling)


def info(message: str, prefix: str = "") -> None:
    """A message for the user on stderr, prefixed ``pdmp:`` (one line, options spelled as flags,
    control characters escaped)."""
    typer.echo(f"pdmp: {prefix}{printable(spelled(message))}", err=True)


def error(message: str) -> None:
    """The one-line error report on stderr (options spelled as flags, control characters
    escaped)."""
    typer.echo(f"pdmp: error: {printable(spelled(message))}", err=True)


def refuse_overwrite(path: str | None, *inputs: str | None) -> None:
    """Refuse an output path that is one of the command's input files (it would destroy it)."""
    if path in (None, "-"):
        return
    from pathlib import Path

    from pdmp_cli.core.errors import InputError

    target = Path(path).resolve()
    for source in inputs:
        if source not in (None, "-") and Path(source).resolve() == target:
            raise InputError(f"{path}: the output would overwrite the input {source}")


def refuse_if_it_cannot_fit(path: str | None, least_bytes: int) -> None:
    """Refuse, before any work, an output file that cannot fit the free space of its file
    system (stdout and devices are unlimited: a controller may read forever)."""
    if path in (None, "-"):
        return
    from pathlib import Path

    from pdmp_cli.core.errors import OutputError

    target = Path(path.rstrip("/") or path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        if target.exists() and not target.is_file():
            return
        fs = os.statvfs(folder)
    except OSError:
        return  # the write will say what is wrong with the folder
    free = fs.f_bavail * fs.f_frsize
    if least_bytes > free:
        raise OutputError(
            f"{path}: the output needs at least {least_bytes / 1e9:.3g} GB and its file system "
            f"has {free / 1e9:.3g} GB free; shorten it (--cycles, --duration, --rate) or write "
            "elsewhere"
        )


def writer_for(path: str | None):  # -> pdmp_cli.io.formats.Writer
    """The output format a path asks for; an unknown suffix is a usage error of ``-o``."""
    from pdmp_cli.core.errors import InputError
    from pdmp_cli.io.formats import writer_for as lookup

    try:
        return lookup(path)
    except InputError as exc:
        raise typer.BadParameter(str(exc), param_hint="--output") from None


PUBLISHED = [0]
"""Messages published live so far (``--ros2-out``), for the message of an interrupted run."""

STDOUT_ROWS = [0]
"""Lines written to stdout so far (an interrupted stream says how many went out)."""


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush stays quiet."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, AttributeError, ValueError):
        pass


def write_stdout(data: bytes) -> None:
    """Write to stdout and flush, or fail loudly: a closed reader is :class:`ClosedPipe` (quiet,
    exit 141); any other write error (disk full, file-size limit, I/O error, a closed stdout) is
    an ``OutputError`` naming how many rows went out before it."""
    from pdmp_cli.core.errors import OutputError
    from pdmp_cli.io.atomic import write_all

    out, written = sys.stdout, [0]
    if out is None:
        raise OutputError("<stdout>: standard output is closed; give -o FILE")
    try:
        # Pieces of 1 MB keep the count of lines sent exact enough when a signal interrupts.
        write_all(out.buffer, data, piece=1 << 20, progress=written)
        out.buffer.flush()
    except BrokenPipeError:
        _silence_stdout()
        raise ClosedPipe from None
    except (OSError, ValueError) as exc:
        _silence_stdout()
        reason = getattr(exc, "strerror", None) or str(exc)
        rows = STDOUT_ROWS[0] + data[: written[0]].count(b"\n")
        raise OutputError(
            f"<stdout>: write failed after {rows} complete line(s): {reason}; the output is "
            "incomplete"
        ) from None
    finally:
        STDOUT_ROWS[0] += data[: written[0]].count(b"\n")


STDOUT_NAMES = ("/dev/stdout", "/dev/fd/1", "/proc/self/fd/1")
"""Paths that name standard output itself: written as stdout (a closed reader exits 141
quietly), never through a temporary file renamed over a device."""


def is_stdout(path: str | None) -> bool:
    """Whether an output path means standard output (None, ``-`` or one of
    :data:`STDOUT_NAMES`)."""
    return path is None or path == "-" or path in STDOUT_NAMES


def emit(data: bytes, path: str | None) -> None:
    """Send a command's data to ``path`` atomically, or to stdout when ``path`` is None or ``-``."""
    if is_stdout(path):
        write_stdout(data)
        return
    from pdmp_cli.io.atomic import write_atomic

    write_atomic(path, data)
    wrote(path)


FILES_WRITTEN: list[str] = []
"""Files this run has written whole (a checkpoint survives an interrupted stream)."""


def wrote(path: str) -> None:
    """Record that ``path`` was written whole."""
    if path not in FILES_WRITTEN:
        FILES_WRITTEN.append(path)


def emit_chunks(chunks: Iterable[bytes], path: str | None) -> None:
    """Like :func:`emit` for data made piece by piece: stdout gets each piece as it comes; a
    file gets them all or, if making one fails, nothing (the temporary file is removed)."""
    if is_stdout(path):
        for chunk in chunks:
            emit(chunk, None)
        return
    from pdmp_cli.io.atomic import write_all, write_atomic

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            for chunk in chunks:
                write_all(fh, chunk)

    write_atomic(path, write)


def prefetched(pieces: Iterator[Any]) -> Iterator[Any]:
    """The items of ``pieces``, each next one computed on a worker thread while the caller
    formats and writes the current one (the compiled kernels and NumPy's large operations
    release the GIL, so integration and output overlap). Errors surface where the item would
    have; at most one item is computed ahead."""
    from concurrent.futures import ThreadPoolExecutor

    done = object()
    pool = ThreadPoolExecutor(1, thread_name_prefix="pdmp-prefetch")
    try:
        future = pool.submit(next, pieces, done)
        while True:
            item = future.result()
            if item is done:
                return
            future = pool.submit(next, pieces, done)
            yield item
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


class Progress:
    """A percentage on stderr, redrawn in place, only when stderr is a terminal.

    Call it as ``progress(done, total)``; :meth:`close` ends the line. ``force`` shows it anyway
    (for tests).
    """

    def __init__(self, label: str, *, force: bool = False) -> None:
        self.label = label
        self.enabled = force or sys.stderr.isatty()
        self._shown = -1

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        pct = int(100 * done / total)
        if pct != self._shown:
            self._shown = pct
            sys.stderr.write(f"\rpdmp: {self.label} {pct:3d}%")
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._shown >= 0:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def write_paced(
    rows: Iterable[tuple[float, Any]], step_s: float, sink: Callable[[Any], None] | None = None
) -> dict[str, float]:
    """Write each ``(t, line)`` to stdout (or hand it to ``sink``) at ``t`` seconds after the
    first (monotonic clock), flushed; a line whose time has passed is written at once, never
    skipped. Returns the lateness statistics: ``rows``, ``median_ms``, ``p99_ms``, ``max_ms``
    and ``late`` (rows written more than ``step_s`` after their time)."""
    sink = write_stdout if sink is None else sink
    import time

    lateness: list[float] = []
    start: float | None = None
    t0 = 0.0
    for t, line in rows:
        now = time.monotonic()
        if start is None:
            start, t0 = now, t
        due = start + (t - t0)
        wait = due - now
        if wait > 0.0005:
            time.sleep(wait - 0.0003)  # the last fraction of a millisecond spun, not slept
        while time.monotonic() < due:
            pass
        lateness.append(time.monotonic() - due)
        sink(line)
    lateness.sort()
    n = len(lateness)
    if n == 0:
        return {"rows": 0, "median_ms": 0.0, "p99_ms": 0.0, "max_ms": 0.0, "late": 0}
    return {
        "rows": n,
        "median_ms": 1e3 * lateness[n // 2],
        "p99_ms": 1e3 * lateness[min(n - 1, int(0.99 * n))],
        "max_ms": 1e3 * lateness[-1],
        "late": sum(1 for x in lateness if x > step_s),
    }


def drain(items) -> None:
    """Run an iterator to its end, keeping nothing (its effects are what is wanted)."""
    for _ in items:
        pass
