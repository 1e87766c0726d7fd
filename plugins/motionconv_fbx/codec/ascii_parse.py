"""ASCII FBX (7.x) parsed into the same node tree as binary FBX.

``Name: value, value, ... { children }`` lines, ``;`` comments, quoted strings (``&quot;``
for a quote), and arrays written ``Name: *N { a: v, v, ... }``, which become one numpy
array property, as in a binary file (a node with braces is marked ``block``, as one with
a nested list in a binary file). An unclosed brace, an array whose count disagrees with
its values, a number too long for any FBX value, or text that is no FBX is one ReadError
naming the line.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from motionconv.plugin_api import ReadError

from .tree import Document, Node

_TOKEN = re.compile(
    r"""
    (?P<comment>;[^\n]*)
  | (?P<key>[A-Za-z_][\w|.\-]*)[ \t]*:
  | (?P<string>"[^"]*")
  | (?P<count>\*\d+)
  | (?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)
  | (?P<open>\{)
  | (?P<close>\})
  | (?P<comma>,)
  | (?P<word>[A-Za-z_][\w|.\-]*)
  | (?P<space>\s+)
  | (?P<other>.)
    """,
    re.VERBOSE,
)
MAX_DEPTH = 64
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
# A run of numbers and commas (a long property list on one line): read in one go, not
# token by token; what follows it goes through _TOKEN as usual.
_NUMBER_RUN = re.compile(rf"{_NUMBER}(?:[ \t]*,[ \t]*{_NUMBER})+")


def is_ascii(head: bytes) -> bool:
    """An ASCII FBX file starts with its comment line, or its header node."""
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    return text.startswith(b"; FBX") or text.startswith(b"FBXHeaderExtension:")


_ARRAY = object()  # the placeholder of an array property until its ``a:`` values are read
MAX_NUMBER_CHARS = 64  # longer is no number FBX can hold (and int() refuses past 4,300 digits)


def parse(path: Path, data: bytes) -> Document:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    root = _Parser(path, text).nodes()
    version = _version(root)
    if version < 7000:
        raise ReadError(
            path,
            f"ASCII FBX {version / 1000:g} is not read (FBX 7.0 to 7.7, binary or ASCII); "
            f"re-export it as FBX 7.4",
            field="FBXVersion",
        )
    return Document(version, False, root)


class _Parser:
    """One pass over the tokens: a stack of open nodes and the node being read."""

    def __init__(self, path: Path, text: str) -> None:
        self.path, self.text = path, text
        self.stack = [Node("")]
        self.current: Node | None = None  # the node whose properties are being read
        self.line = 1

    def fail(self, message: str) -> ReadError:
        return ReadError(self.path, message, line=self.line)

    def nodes(self) -> Node:
        pos, text = 0, self.text
        while pos < len(text):
            match = _TOKEN.match(text, pos)
            kind = match.lastgroup
            value = match.group(kind)
            pos = match.end()
            if kind in ("space", "comment"):
                self.line += value.count("\n")
            elif kind == "key" and value == "a" and _awaits_values(self.stack[-1]):
                pos, self.line = _read_array(self.path, text, pos, self.stack[-1], self.line)
            elif kind == "key":
                self.current = Node(value, [], [], self.line)
                self.stack[-1].children.append(self.current)
            elif kind == "open":
                self.open()
            elif kind == "close":
                self.close()
            elif kind == "number" and (run := self.number_run(match.start())) is not None:
                pos = self.numbers(run)
            elif kind != "comma":
                self.prop(kind, value)
        if len(self.stack) > 1:
            open_node = self.stack[-1]
            raise ReadError(
                self.path,
                f"the file ends inside {open_node.name!r}, opened here (a '}}' is missing)",
                line=open_node.offset,
            )
        return self.stack[0]

    def open(self) -> None:
        if self.current is None:
            raise self.fail("'{' with no node before it")
        self.current.block = True
        self.stack.append(self.current)
        if len(self.stack) > MAX_DEPTH:
            raise self.fail(f"nodes nested more than {MAX_DEPTH} deep")
        self.current = None

    def close(self) -> None:
        if len(self.stack) == 1:
            raise self.fail("'}' closes nothing")
        _finish_array(self.path, self.stack.pop())
        self.current = None

    def number_run(self, start: int) -> re.Match | None:
        """The run of comma-separated numbers (two or more) of the current node's
        properties that starts at ``start``, if there is one."""
        if self.current is None:
            return None
        return _NUMBER_RUN.match(self.text, start)

    def numbers(self, run: re.Match) -> int:
        """A run of numbers as properties of the current node, each as ``_value`` reads
        it; returns where the run ends."""
        values = [v.strip() for v in run.group().split(",")]
        longest = max(values, key=len)
        if len(longest) > MAX_NUMBER_CHARS:
            raise self.fail(f"a number of {len(longest)} characters")
        self.current.props.extend(
            float(v) if ("." in v or "e" in v or "E" in v) else int(v) for v in values
        )
        return run.end()

    def prop(self, kind: str, value: str) -> None:
        if self.current is None or kind == "other":
            raise self.fail(f"expected a node name, got {value[:20]!r}")
        if kind == "count":
            if len(value) > MAX_NUMBER_CHARS:
                raise self.fail(f"an array count of {len(value)} characters")
            self.current.props += [int(value[1:]), _ARRAY]
            return
        self.line += value.count("\n") if kind == "string" else 0
        self.current.props.append(_value(self.path, kind, value, self.line))


def _awaits_values(node: Node) -> bool:
    return bool(node.props) and node.props[-1] is _ARRAY


def _value(path: Path, kind: str, text: str, line: int):
    if kind == "string":
        return text[1:-1].replace("&quot;", '"')
    if kind == "number":
        if len(text) > MAX_NUMBER_CHARS:
            raise ReadError(path, f"a number of {len(text)} characters", line=line)
        return float(text) if any(c in text for c in ".eE") else int(text)
    return text  # a bare word (T, Y, W in old files)


def _read_array(path: Path, text: str, start: int, node: Node, line: int) -> tuple[int, int]:
    """The numbers of ``a: ...`` up to the closing brace, as the node's array property,
    checked against the ``*N`` count before them; where the brace is, and the line there."""
    end = text.find("}", start)
    if end < 0:
        raise ReadError(path, f"the array of {node.name!r} is not closed", line=line)
    body = text[start:end].strip().rstrip(",")
    tokens = [t.strip() for t in body.split(",")] if body else []
    declared = node.props[-2]
    if declared != len(tokens):
        raise ReadError(
            path, f"the array of {node.name!r} says *{declared} and holds {len(tokens)}", line=line
        )
    if any(len(t) > MAX_NUMBER_CHARS for t in tokens):
        raise ReadError(path, f"the array of {node.name!r} holds an overlong number", line=line)
    whole = node.name in _INTEGER_ARRAYS and not any(c in body for c in ".eEnN")
    try:
        values = np.array(tokens, dtype=str).astype(np.int64 if whole else np.float64)
    except (ValueError, OverflowError):
        raise ReadError(path, f"the array of {node.name!r} holds a non-number", line=line) from None
    del node.props[-2:]
    node.props.append(values)
    return end, line + text.count("\n", start, end)


def _finish_array(path: Path, node: Node) -> None:
    """An array node's values must have come."""
    if node.props and node.props[-1] is _ARRAY:
        raise ReadError(path, f"the array of {node.name!r} has no 'a:' values", line=node.offset)


_INTEGER_ARRAYS = {
    "KeyTime",
    "KeyAttrFlags",
    "KeyAttrRefCount",
    "PolygonVertexIndex",
    "Indexes",
    "Edges",
    "Materials",
    "UVIndex",
}


def _version(root: Node) -> int:
    header = root.find("FBXHeaderExtension")
    value = header.value("FBXVersion") if header is not None else None
    return int(value) if isinstance(value, (int, float)) else 0
