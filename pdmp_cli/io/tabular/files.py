"""Reading a whole file within a bound (limits read, never reserved), display names, stdin."""

from __future__ import annotations

import codecs
import io
import os
import stat
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from pdmp_cli.core.errors import InputError


def display_name(source: str) -> str:
    return "<stdin>" if source == "-" else source


MODEL_MAX_BYTES = 64 << 20
"""Largest model file pdmp reads (a model of 1000 kernels is ~100 kB)."""

CONFIG_MAX_BYTES = 1 << 20
"""Largest YAML config pdmp reads."""


@contextmanager
def reading(source: str, what: str = "file") -> Iterator[None]:
    r"""The OS errors of reading ``source`` inside the block, as one-line :class:`InputError`\ s
    naming it: missing, a directory where a ``what`` was expected, or the system's reason."""
    try:
        yield
    except FileNotFoundError:
        raise InputError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{source}: is a directory, expected a {what}") from None
    except OSError as exc:
        raise InputError(f"{source}: cannot read: {exc.strerror or exc}") from None


def read_bytes(source: str, *, limit: int | None = None, what: str = "file") -> bytes:
    """All bytes of a file, or of stdin for ``-``; missing files raise :class:`InputError`.

    With ``limit`` (models, configs, start files): only a regular file or stdin is read (a
    device such as /dev/zero or a FIFO would be read forever or block), and a larger one is
    refused before it is read whole, naming both sizes.
    """
    if limit is not None:
        return _read_bounded(source, limit, what)
    if source == "-":
        return stdin_bytes().read()
    with reading(source):
        return Path(source).read_bytes()


def _read_bounded(source: str, limit: int, what: str) -> bytes:
    def too_large(size: str) -> InputError:
        return InputError(
            f"{display_name(source)}: {size} bytes, more than a {what} can be ({limit} bytes)"
        )

    if source == "-":
        data = _read_upto(stdin_bytes(), limit + 1)
        if len(data) > limit:
            raise too_large(f"over {limit}")
        return data
    with reading(source, what):
        st = os.stat(source)
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{source}: is a directory, expected a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(
            f"{source}: not a regular file (a device or a pipe); expected a {what}, or - for stdin"
        )
    if st.st_size > limit:
        raise too_large(str(st.st_size))
    with reading(source, what), open(source, "rb") as fh:
        data = _read_upto(fh, limit + 1)
    if len(data) > limit:  # it grew while we looked
        raise too_large(f"over {limit}")
    return data


def _read_upto(stream, most: int, piece: int = 1 << 22) -> bytes:
    """At most ``most`` bytes of ``stream``, read in pieces: ``read(most)`` reserves ``most``
    bytes at once, which a 4 GiB limit turns into a failure under a modest ``ulimit -v``."""
    parts, got = [], 0
    while got < most:
        chunk = stream.read(min(piece, most - got))
        if not chunk:
            break
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def looks_like_json(data: bytes) -> bool:
    """Whether the content starts (after whitespace) like a JSON object."""
    return data.lstrip()[:1] == b"{"


def stdin_bytes():  # -> BinaryIO
    """Standard input as bytes, or :class:`InputError` when it is closed (``pdmp fit - <&-``)."""
    if sys.stdin is None:
        raise InputError(
            "<stdin>: standard input is closed; give a file, or pipe the data in (... | pdmp ...)"
        )
    try:
        return sys.stdin.buffer
    except (AttributeError, ValueError):
        raise InputError("<stdin>: standard input is not readable as bytes") from None


def _open_binary(source: str):
    if source == "-":
        return stdin_bytes()
    with reading(source):
        return open(source, "rb")  # closed by the caller


class _Replay(io.RawIOBase):
    """``head`` then the rest of ``stream``, less the stream's trailing whitespace (held back
    until something else follows it, dropped at the end), as :func:`_without_trailing_space`."""

    def __init__(self, head: bytes, stream) -> None:
        self._stream = stream
        self._held = b""
        self._ready = self._release(head)

    def _release(self, data: bytes) -> bytes:
        data = self._held + data
        end = _content_end(data)
        self._held = data[end:]
        return data[:end]

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        while not self._ready:
            chunk = self._stream.read(1 << 16)
            if not chunk:
                # The end: what is held is trailing whitespace; keep the last row's own
                # (its trailing separators, up to its line break) and one line break.
                held = self._held
                row_end = held.find(b"\n")
                own = held if row_end < 0 else held[:row_end].rstrip(b"\r")
                out, self._held = (own + b"\n" if held else b""), b""
                self._ready = out
                if not out:
                    return 0
                break
            self._ready = self._release(chunk)
        n = min(len(buffer), len(self._ready))
        buffer[:n] = self._ready[:n]
        self._ready = self._ready[n:]
        return n


def _check_utf8(name: str, data: bytes) -> None:
    """Refuse non-UTF-8 input, decoding 1 MB at a time (not the whole file as one str)."""
    if data.isascii():  # the usual file: ASCII is UTF-8 (one fast pass)
        return
    decoder = codecs.getincrementaldecoder("utf-8")()
    step = 1 << 20
    try:
        for start in range(0, len(data), step):
            decoder.decode(data[start : start + step], final=start + step >= len(data))
    except UnicodeDecodeError:
        raise InputError(f"{name}: not UTF-8 text, expected a CSV trajectory") from None


def _lines(data: bytes, limit: int | None = None) -> list[str]:
    """The first ``limit`` lines (all when None) of UTF-8 ``data``, BOM removed.

    Only ``\\n``, ``\\r\\n`` and ``\\r`` end lines (as for pandas); str.splitlines would also split
    at ``\\x1c``-``\\x1e``, ``\\x85`` and ``\\u2028``.
    """
    size = len(data) if limit is None else 1 << 16
    while True:
        # A prefix holding more than `limit` lines: every one of the first `limit` is complete.
        text = data[:size].decode("utf-8-sig", errors="replace")
        lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
        if limit is None or size >= len(data):
            return lines if limit is None else lines[:limit]
        if len(lines) > limit:
            return lines[:limit]
        size *= 4


def _without_trailing_space(data: bytes) -> bytes:
    """``data`` less trailing whitespace (trailing blank lines are not samples).

    The usual file, ending in one line break after its last row, is returned as it is: pandas
    then reads it through a ``BytesIO`` that shares the bytes instead of copying them.
    """
    end = _content_end(data)
    if data[end:] in (b"", b"\n", b"\r\n", b"\r"):
        return data
    # Only blank lines go: the last row keeps its own trailing separators (a tab-separated
    # export whose every row ends in a tab has as many fields in its last row as in the others).
    row_end = data.find(b"\n", end)
    if row_end < 0:
        return data
    if data[row_end - 1 : row_end] == b"\r":
        row_end -= 1
    return data[:row_end]


def _content_end(data: bytes) -> int:
    """Index just after the last non-whitespace byte of ``data`` (0 if there is none)."""
    end = len(data)
    while end and data[end - 1] in b" \t\r\n\x0b\x0c":
        end -= 1
    return end
