"""Parse a BVH HIERARCHY section into joints, channels and End Sites.

Tolerant of what real exporters write: braces sharing a line with a keyword, blank
lines anywhere, tabs and runs of spaces, ``End site`` spelling, joint names that are
the whole rest of the line (spaces, ``:``, ``.``, ``#``, non-ASCII). Strict about what
would misalign data: a CHANNELS count that lies, OFFSET without three numbers,
unbalanced braces. Iterative (an explicit stack), so nesting depth is unlimited.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from motionconv.plugin_api import ReadError, warn

POSITION = {"XPOSITION": 0, "YPOSITION": 1, "ZPOSITION": 2}
ROTATION = {"XROTATION": "X", "YROTATION": "Y", "ZROTATION": "Z"}
_TRAILING_BRACES = re.compile(r"^(.*?)\s*([{}][{}\s]*)?$")


@dataclass
class Node:
    """A joint (or End Site) as declared in the file."""

    name: str
    parent: int
    line: int
    is_end_site: bool = False
    offset: tuple[float, float, float] | None = None
    channels: list[str] = field(default_factory=list)
    channels_declared: bool = False
    children: int = 0


@dataclass
class Hierarchy:
    joints: list[Node]
    end_sites: list[Node]
    parents: list[int]  # parent of each joint (index into joints), -1 for roots


def _numbers(tokens: list[str]) -> tuple[list[float], list[str]]:
    """Leading numeric tokens as floats, and the tokens after them."""
    values: list[float] = []
    for i, tok in enumerate(tokens):
        try:
            values.append(float(tok))
        except ValueError:
            return values, tokens[i:]
    return values, []


_KEYWORDS = {"ROOT", "JOINT", "END", "OFFSET", "CHANNELS", "HIERARCHY", "{", "}"}


def parse_hierarchy(path: Path, lines: list[str], first_line: int = 1) -> Hierarchy:
    """Parse hierarchy lines (already split, without line ends) into a Hierarchy."""
    parser = _Parser(path)
    for line_no, raw in enumerate(lines, start=first_line):
        parser.line(line_no, raw.strip())
    return parser.finish(first_line, first_line + len(lines) - 1)


class _Parser:
    """A tokenizer over each line's text, and one handler per keyword. Each handler takes
    the line's text after its keyword and returns what is left of the line."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.nodes: list[Node] = []
        self.stack: list[int] = []  # open node indices
        self.pending: int | None = None  # declared node waiting for its "{"
        self.seen_hierarchy = False
        self.handlers = {
            "HIERARCHY": self._hierarchy,
            "ROOT": self._joint,
            "JOINT": self._joint,
            "END": self._end_site,
            "OFFSET": self._offset,
            "CHANNELS": self._channels,
            "MOTION": self._motion,
        }

    def error(self, message: str, line_no: int) -> ReadError:
        return ReadError(self.path, message, line=line_no)

    # -- the tokenizer ---------------------------------------------------------------

    def line(self, line_no: int, rest: str) -> None:
        while rest:
            if rest[0] == "{":
                rest = self._open(line_no, rest)
                continue
            if rest[0] == "}":
                rest = self._close(line_no, rest)
                continue
            parts = rest.split(None, 1)
            keyword = parts[0].upper()
            tail = parts[1] if len(parts) > 1 else ""
            if keyword.endswith(("{", "}")) and keyword.rstrip("{}") in _KEYWORDS:
                keyword = keyword.rstrip("{}")
                tail = parts[0][len(keyword) :] + " " + tail
            handler = self.handlers.get(keyword)
            if handler is None:
                raise self.error(
                    f"unexpected {parts[0]!r} (expected ROOT, JOINT, End Site, "
                    f"OFFSET, CHANNELS or a brace)",
                    line_no,
                )
            rest = handler(line_no, keyword, tail)

    def _open(self, line_no: int, rest: str) -> str:
        if self.pending is None:
            raise self.error("'{' without a ROOT, JOINT or End Site before it", line_no)
        self.stack.append(self.pending)
        self.pending = None
        return rest[1:].lstrip()

    def _close(self, line_no: int, rest: str) -> str:
        if self.pending is not None:
            raise self.error(f"'}}' before the '{{' of {self.nodes[self.pending].name!r}", line_no)
        if not self.stack:
            raise self.error("unbalanced '}' (no joint is open)", line_no)
        self.stack.pop()
        return rest[1:].lstrip()

    # -- declarations ----------------------------------------------------------------

    def declare(self, name: str, line_no: int, end_site: bool) -> None:
        nodes = self.nodes
        if self.pending is not None:
            raise self.error(
                f"expected '{{' after {nodes[self.pending].name!r} "
                f"(declared on line {nodes[self.pending].line})",
                line_no,
            )
        parent = self.stack[-1] if self.stack else -1
        if parent >= 0 and nodes[parent].is_end_site:
            raise self.error("an End Site cannot contain joints", line_no)
        if end_site and parent < 0:
            raise self.error("End Site outside any joint", line_no)
        nodes.append(Node(name=name, parent=parent, line=line_no, is_end_site=end_site))
        if parent >= 0:
            nodes[parent].children += 1
        self.pending = len(nodes) - 1

    def current(self, line_no: int, what: str) -> Node:
        if self.pending is not None:
            raise self.error(
                f"{what} before the '{{' of {self.nodes[self.pending].name!r}", line_no
            )
        if not self.stack:
            raise self.error(f"{what} outside any joint", line_no)
        return self.nodes[self.stack[-1]]

    # -- one handler per keyword ---------------------------------------------------------

    def _hierarchy(self, line_no: int, keyword: str, tail: str) -> str:
        self.seen_hierarchy = True
        return tail.strip()

    def _joint(self, line_no: int, keyword: str, tail: str) -> str:
        match = _TRAILING_BRACES.match(tail.strip())
        name = match.group(1).strip() if match else ""
        if not name:
            raise self.error(f"{keyword} without a joint name", line_no)
        if keyword == "ROOT" and self.stack:
            raise self.error(
                f"ROOT {name!r} inside joint {self.nodes[self.stack[-1]].name!r} (missing '}}'?)",
                line_no,
            )
        if keyword == "JOINT" and not self.stack and self.pending is None:
            raise self.error(f"JOINT {name!r} outside any ROOT", line_no)
        self.declare(name, line_no, end_site=False)
        return (match.group(2) or "").strip() if match else ""

    def _end_site(self, line_no: int, keyword: str, tail: str) -> str:
        words = tail.split(None, 1)
        if not words or not words[0].upper().startswith("SITE"):
            raise self.error("expected 'End Site'", line_no)
        self.declare("End Site", line_no, end_site=True)
        rest = (words[0][4:] + (" " + words[1] if len(words) > 1 else "")).strip()
        return "" if rest and rest[0] not in "{}" else rest  # a named End Site: name unused

    def _offset(self, line_no: int, keyword: str, tail: str) -> str:
        node = self.current(line_no, "OFFSET")
        values, after = _numbers(_braces_apart(tail))
        if len(values) != 3:
            raise self.error(f"OFFSET expects 3 numbers, got {len(values)}", line_no)
        if not all(math.isfinite(v) for v in values):
            raise self.error(f"OFFSET must hold finite numbers, got {tail.strip()!r}", line_no)
        if node.offset is not None:
            raise self.error(f"second OFFSET for {node.name!r}", line_no)
        node.offset = (values[0], values[1], values[2])
        return " ".join(after)

    def _channels(self, line_no: int, keyword: str, tail: str) -> str:
        node = self.current(line_no, "CHANNELS")
        if node.is_end_site:
            raise self.error("an End Site cannot have CHANNELS", line_no)
        tokens = _braces_apart(tail)
        count = self._channel_count(line_no, tokens)
        names, after = tokens[1 : 1 + count], tokens[1 + count :]
        if len(names) < count or any(n in ("{", "}") for n in names):
            listed = len([n for n in names if n not in "{}"])
            raise self.error(f"CHANNELS declares {count} channels but lists {listed}", line_no)
        if after and after[0].upper() not in _KEYWORDS:
            raise self.error(
                f"CHANNELS declares {count} channels but lists "
                f"{count + len([a for a in after if a not in '{}'])}",
                line_no,
            )
        if node.channels_declared:
            raise self.error(f"second CHANNELS for {node.name!r}", line_no)
        node.channels = names
        node.channels_declared = True
        return " ".join(after)

    def _channel_count(self, line_no: int, tokens: list[str]) -> int:
        if not tokens:
            raise self.error("CHANNELS without a count", line_no)
        try:
            count = int(tokens[0])
        except ValueError:
            raise self.error(
                f"CHANNELS count must be a whole number, got {tokens[0]!r}", line_no
            ) from None
        if count < 0:
            raise self.error(f"CHANNELS count must not be negative, got {count}", line_no)
        return count

    def _motion(self, line_no: int, keyword: str, tail: str) -> str:
        raise self.error("MOTION inside the hierarchy", line_no)

    # -- the end -------------------------------------------------------------------------

    def finish(self, first_line: int, last: int) -> Hierarchy:
        nodes = self.nodes
        if self.pending is not None:
            raise self.error(
                f"missing '{{' after {nodes[self.pending].name!r}", nodes[self.pending].line
            )
        if self.stack:
            node = nodes[self.stack[-1]]
            raise self.error(f"missing '}}' for {node.name!r} opened on line {node.line}", last)
        if not nodes:
            raise self.error("no ROOT in the hierarchy", last)
        if not self.seen_hierarchy:
            warn("no HIERARCHY keyword; reading the joints anyway", self.path, line=first_line)
        return _finish(self.path, nodes)


def _braces_apart(text: str) -> list[str]:
    """Tokens of ``text``, braces on their own."""
    return text.replace("{", " { ").replace("}", " } ").split()


def _finish(path: Path, nodes: list[Node]) -> Hierarchy:
    joints: list[Node] = []
    end_sites: list[Node] = []
    joint_index: dict[int, int] = {}
    parents: list[int] = []
    missing_offsets = 0
    for i, node in enumerate(nodes):
        if node.offset is None:
            missing_offsets += 1
            node.offset = (0.0, 0.0, 0.0)
        if node.is_end_site:
            node.parent = joint_index[node.parent]
            end_sites.append(node)
            continue
        joint_index[i] = len(joints)
        parents.append(joint_index[node.parent] if node.parent >= 0 else -1)
        joints.append(node)
        if not node.channels_declared:
            warn(
                f"joint {node.name!r} has no CHANNELS line; reading it as CHANNELS 0",
                path,
                line=node.line,
            )
    if missing_offsets:
        warn(f"{missing_offsets} joint(s) or End Site(s) without OFFSET; using 0 0 0", path)
    return Hierarchy(joints=joints, end_sites=end_sites, parents=parents)
