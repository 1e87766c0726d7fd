"""Reading JSON text one value at a time: JSON Lines line by line, and a JSON document's
top-level object walked frame by frame with ``JSONDecoder.raw_decode`` over a bounded
buffer, so only the decoded arrays grow with a capture. Gzip is undone on the way in."""

from __future__ import annotations

import gzip
import io
import json
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from motionconv.plugin_api import ReadError, warn

CHUNK = 1 << 20
MAX_VALUE = 64 << 20  # characters one JSON value may span before it is called malformed

try:  # orjson (a dependency) parses lines about 4x faster; the stdlib is the fallback
    import orjson as _orjson

    def loads(text: str) -> Any:
        return _orjson.loads(text)

    DECODE_ERRORS: tuple[type[Exception], ...] = (_orjson.JSONDecodeError, ValueError)
except ImportError:  # pragma: no cover - exercised where orjson is absent
    loads = json.loads
    DECODE_ERRORS = (json.JSONDecodeError, ValueError)


def is_gzip(path: Path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(2) == b"\x1f\x8b"


def open_text(path: Path) -> io.TextIOBase:
    with open(path, "rb") as fh:
        magic = fh.read(2)
    if magic == b"\x1f\x8b":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="utf-8")
    if path.name.lower().endswith(".gz"):
        raise ReadError(path, "named .gz but is not gzip-compressed")
    return open(path, encoding="utf-8-sig")


def iter_jsonl(path: Path, text: io.TextIOBase, first: str) -> Iterator[tuple[int, Any, int]]:
    """(line number, decoded frame, line length) for every frame line; stops at a
    truncated end."""
    pending_error: tuple[int, str] | None = None
    line_no = 1
    try:
        for line_no, line in enumerate(text, start=2):
            if pending_error is not None:
                raise ReadError(path, f"not valid JSON: {pending_error[1]}", line=pending_error[0])
            if not line.strip():
                continue
            try:
                yield line_no, loads(line), len(line)
            except DECODE_ERRORS as exc:
                pending_error = (line_no, str(exc)[:80])
    except (EOFError, zlib.error, gzip.BadGzipFile) as exc:
        warn(f"the compressed stream ends early ({exc}); kept every complete frame", path)
        return
    except UnicodeDecodeError as exc:
        raise ReadError(path, f"not UTF-8 text ({exc.reason})", line=line_no + 1) from None
    if pending_error is not None:
        warn(
            "the last line is incomplete (a recorder that stopped mid-write?); kept every "
            "complete frame",
            path,
            line=pending_error[0],
        )


class Stream:
    """A bounded text buffer over a file, for raw_decode one value at a time."""

    def __init__(self, path: Path, text: io.TextIOBase) -> None:
        self.path, self.text = path, text
        self.buf, self.pos, self.eof = "", 0, False
        self.decoder = json.JSONDecoder()

    def _more(self) -> bool:
        if self.eof:
            return False
        chunk = self.text.read(CHUNK)
        if not chunk:
            self.eof = True
            return False
        self.buf = self.buf[self.pos :] + chunk
        self.pos = 0
        return True

    def peek(self) -> str:
        while True:
            while self.pos < len(self.buf) and self.buf[self.pos] in " \t\r\n":
                self.pos += 1
            if self.pos < len(self.buf):
                return self.buf[self.pos]
            if not self._more():
                return ""

    def expect(self, char: str, what: str) -> None:
        got = self.peek()
        if got != char:
            if got == "":
                raise EOFError(what)
            raise ReadError(self.path, f"expected {char!r} {what}, got {got!r}")
        self.pos += 1

    def value(self) -> Any:
        self.peek()
        while True:
            try:
                value, end = self.decoder.raw_decode(self.buf, self.pos)
                if end == len(self.buf) and not self.eof and self.buf[self.pos] in "-0123456789":
                    raise json.JSONDecodeError("number may continue", self.buf, end)
                self.pos = end
                return value
            except json.JSONDecodeError:
                if len(self.buf) - self.pos > MAX_VALUE:
                    raise ReadError(self.path, "malformed JSON value") from None
                if not self._more():
                    raise EOFError("inside a value") from None


def iter_json(path: Path, stream: Stream) -> Iterator[tuple[str, Any]]:
    """Walk the top-level object (the caller has seen its "{"): (key, value) for every
    field, and ("frame", value) for every item of its "frames" list."""
    stream.expect("{", "at the start of the file")
    first = True
    while True:
        c = stream.peek()
        if c == "}":
            return
        if not first:
            stream.expect(",", "between top-level fields")
        first = False
        key = stream.value()
        stream.expect(":", f"after {key!r}")
        if key != "frames":
            yield key, stream.value()
            continue
        stream.expect("[", "at the start of 'frames'")
        if stream.peek() == "]":
            stream.pos += 1
            continue
        while True:
            yield "frame", stream.value()
            c = stream.peek()
            if c == "]":
                stream.pos += 1
                break
            stream.expect(",", "between frames")
