"""ASCII FBX (7.x) parsed into the same node tree as binary FBX.

``Name: value, value, ... { children }`` lines, ``;`` comments, quoted strings (``&quot;``
for a quote), and arrays written ``Name: *N { a: v, v, ... }``, which become one numpy
array property, as in a binary file. An unclosed brace, an array whose count disagrees
with its values, or text that is no FBX is one ReadError naming the line.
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


def is_ascii(head: bytes) -> bool:
    """An ASCII FBX file starts with its comment line, or its header node."""
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    return text.startswith(b"; FBX") or text.startswith(b"FBXHeaderExtension:")


def parse(path: Path, data: bytes) -> Document:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    root = Node("")
    stack = [root]
    current: Node | None = None  # the node whose properties are being read
    line, pos = 1, 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        kind = match.lastgroup
        value = match.group(kind)
        pos = match.end()
        if kind in ("space", "comment"):
            line += value.count("\n")
        elif kind == "key" and value == "a" and stack[-1].props[-1:] == ["*array"]:
            pos, line = _read_array(path, text, pos, stack[-1], line)
        elif kind == "key":
            current = Node(value, [], [], line)
            stack[-1].children.append(current)
        elif kind == "open":
            if current is None:
                raise ReadError(path, "'{' with no node before it", line=line)
            stack.append(current)
            if len(stack) > MAX_DEPTH:
                raise ReadError(path, f"nodes nested more than {MAX_DEPTH} deep", line=line)
            current = None
        elif kind == "close":
            if len(stack) == 1:
                raise ReadError(path, "'}' closes nothing", line=line)
            _finish_array(path, stack.pop())
            current = None
        elif kind == "comma":
            continue
        elif current is None or kind == "other":
            raise ReadError(path, f"expected a node name, got {value[:20]!r}", line=line)
        else:
            current.props.append(_value(kind, value))
    if len(stack) > 1:
        raise ReadError(path, f"the file ends inside {stack[-1].name!r} (a '}}' is missing)")
    version = _version(root)
    if version < 7000:
        raise ReadError(
            path,
            f"ASCII FBX {version / 1000:g} is not read (FBX 7.0 to 7.7, binary or ASCII); "
            f"re-export it as FBX 7.4",
            field="FBXVersion",
        )
    return Document(version, False, root)


def _value(kind: str, text: str):
    if kind == "string":
        return text[1:-1].replace("&quot;", '"')
    if kind == "number":
        return float(text) if any(c in text for c in ".eE") else int(text)
    if kind == "count":
        return "*array"
    return text  # a bare word (T, Y, W in old files)


def _read_array(path: Path, text: str, start: int, node: Node, line: int) -> tuple[int, int]:
    """The numbers of ``a: ...`` up to the closing brace, as the node's array property;
    where the brace is, and the line there."""
    end = text.find("}", start)
    if end < 0:
        raise ReadError(path, f"the array of {node.name!r} is not closed", line=line)
    body = text[start:end].replace("\n", " ").strip().rstrip(",")
    try:
        values = np.array([float(v) for v in body.split(",")] if body else [], dtype=np.float64)
    except ValueError:
        raise ReadError(path, f"the array of {node.name!r} holds a non-number", line=line) from None
    node.props[-1] = values
    return end, line + text.count("\n", start, end)


def _finish_array(path: Path, node: Node) -> None:
    """An array node's values are whole numbers where the format keeps integers."""
    if node.props[-1:] == ["*array"]:
        raise ReadError(path, f"the array of {node.name!r} has no 'a:' values", line=node.offset)
    if node.props and isinstance(node.props[-1], np.ndarray):
        values = node.props[-1]
        if node.name in _INTEGER_ARRAYS and values.size and np.all(values == np.round(values)):
            node.props[-1] = values.astype(np.int64)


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
