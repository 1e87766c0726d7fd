"""Parse a BVH HIERARCHY section into joints, channels and End Sites.

Tolerant of what real exporters write: braces sharing a line with a keyword, blank
lines anywhere, tabs and runs of spaces, ``End site`` spelling, joint names that are
the whole rest of the line (spaces, ``:``, ``.``, ``#``, non-ASCII). Strict about what
would misalign data: a CHANNELS count that lies, OFFSET without three numbers,
unbalanced braces. Iterative (an explicit stack), so nesting depth is unlimited.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from motionconv.errors import ReadError, warn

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
    nodes: list[Node] = []
    stack: list[int] = []  # open node indices
    pending: int | None = None  # declared node waiting for its "{"
    seen_hierarchy = False

    def declare(name: str, line_no: int, end_site: bool) -> None:
        nonlocal pending
        if pending is not None:
            raise ReadError(path, f"expected '{{' after {nodes[pending].name!r} "
                            f"(declared on line {nodes[pending].line})", line=line_no)
        parent = stack[-1] if stack else -1
        if parent >= 0 and nodes[parent].is_end_site:
            raise ReadError(path, "an End Site cannot contain joints", line=line_no)
        if end_site and parent < 0:
            raise ReadError(path, "End Site outside any joint", line=line_no)
        nodes.append(Node(name=name, parent=parent, line=line_no, is_end_site=end_site))
        if parent >= 0:
            nodes[parent].children += 1
        pending = len(nodes) - 1

    def current(line_no: int, what: str) -> Node:
        if pending is not None:
            raise ReadError(path, f"{what} before the '{{' of {nodes[pending].name!r}",
                            line=line_no)
        if not stack:
            raise ReadError(path, f"{what} outside any joint", line=line_no)
        return nodes[stack[-1]]

    for line_no, raw in enumerate(lines, start=first_line):
        rest = raw.strip()
        while rest:
            head = rest[0]
            if head == "{":
                if pending is None:
                    raise ReadError(path, "'{' without a ROOT, JOINT or End Site before it",
                                    line=line_no)
                stack.append(pending)
                pending = None
                rest = rest[1:].lstrip()
                continue
            if head == "}":
                if pending is not None:
                    raise ReadError(path, f"'}}' before the '{{' of {nodes[pending].name!r}",
                                    line=line_no)
                if not stack:
                    raise ReadError(path, "unbalanced '}' (no joint is open)", line=line_no)
                stack.pop()
                rest = rest[1:].lstrip()
                continue
            parts = rest.split(None, 1)
            keyword = parts[0].upper()
            tail = parts[1] if len(parts) > 1 else ""
            if keyword.endswith(("{", "}")) and keyword.rstrip("{}") in _KEYWORDS:
                keyword = keyword.rstrip("{}")
                tail = parts[0][len(keyword):] + " " + tail
            if keyword == "HIERARCHY":
                seen_hierarchy = True
                rest = tail.strip()
                continue
            if keyword in ("ROOT", "JOINT"):
                match = _TRAILING_BRACES.match(tail.strip())
                name = match.group(1).strip() if match else ""
                if not name:
                    raise ReadError(path, f"{keyword} without a joint name", line=line_no)
                if keyword == "ROOT" and stack:
                    raise ReadError(path, f"ROOT {name!r} inside joint "
                                    f"{nodes[stack[-1]].name!r} (missing '}}'?)", line=line_no)
                if keyword == "JOINT" and not stack and pending is None:
                    raise ReadError(path, f"JOINT {name!r} outside any ROOT", line=line_no)
                declare(name, line_no, end_site=False)
                rest = (match.group(2) or "").strip() if match else ""
                continue
            if keyword == "END":
                words = tail.split(None, 1)
                if not words or not words[0].upper().startswith("SITE"):
                    raise ReadError(path, "expected 'End Site'", line=line_no)
                declare("End Site", line_no, end_site=True)
                rest = words[0][4:] + (" " + words[1] if len(words) > 1 else "")
                rest = rest.strip()
                if rest and rest[0] not in "{}":
                    rest = ""  # some exporters name End Sites; the name is not used
                continue
            if keyword == "OFFSET":
                node = current(line_no, "OFFSET")
                tokens = tail.replace("{", " { ").replace("}", " } ").split()
                values, after = _numbers(tokens)
                if len(values) < 3:
                    raise ReadError(path, f"OFFSET expects 3 numbers, got {len(values)}",
                                    line=line_no)
                if len(values) > 3:
                    raise ReadError(path, f"OFFSET expects 3 numbers, got {len(values)}",
                                    line=line_no)
                if node.offset is not None:
                    raise ReadError(path, f"second OFFSET for {node.name!r}", line=line_no)
                node.offset = (values[0], values[1], values[2])
                rest = " ".join(after)
                continue
            if keyword == "CHANNELS":
                node = current(line_no, "CHANNELS")
                if node.is_end_site:
                    raise ReadError(path, "an End Site cannot have CHANNELS", line=line_no)
                tokens = tail.replace("{", " { ").replace("}", " } ").split()
                if not tokens:
                    raise ReadError(path, "CHANNELS without a count", line=line_no)
                try:
                    count = int(tokens[0])
                except ValueError:
                    raise ReadError(path, f"CHANNELS count must be a whole number, got "
                                    f"{tokens[0]!r}", line=line_no) from None
                if count < 0:
                    raise ReadError(path, f"CHANNELS count must not be negative, got {count}",
                                    line=line_no)
                names = tokens[1:1 + count]
                after = tokens[1 + count:]
                if len(names) < count or any(n in ("{", "}") for n in names):
                    listed = len([n for n in names if n not in "{}"])
                    raise ReadError(path, f"CHANNELS declares {count} channels but lists "
                                    f"{listed}", line=line_no)
                if after and after[0].upper() not in _KEYWORDS:
                    raise ReadError(path, f"CHANNELS declares {count} channels but lists "
                                    f"{count + len([a for a in after if a not in '{}'])}",
                                    line=line_no)
                if node.channels_declared:
                    raise ReadError(path, f"second CHANNELS for {node.name!r}", line=line_no)
                node.channels = names
                node.channels_declared = True
                rest = " ".join(after)
                continue
            if keyword == "MOTION":
                raise ReadError(path, "MOTION inside the hierarchy", line=line_no)
            raise ReadError(path, f"unexpected {parts[0]!r} (expected ROOT, JOINT, End Site, "
                            f"OFFSET, CHANNELS or a brace)", line=line_no)

    last = first_line + len(lines) - 1
    if pending is not None:
        raise ReadError(path, f"missing '{{' after {nodes[pending].name!r}",
                        line=nodes[pending].line)
    if stack:
        node = nodes[stack[-1]]
        raise ReadError(path, f"missing '}}' for {node.name!r} opened on line {node.line}",
                        line=last)
    if not nodes:
        raise ReadError(path, "no ROOT in the hierarchy", line=last)
    if not seen_hierarchy:
        warn("no HIERARCHY keyword; reading the joints anyway", path, line=first_line)
    return _finish(path, nodes)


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
            warn(f"joint {node.name!r} has no CHANNELS line; reading it as CHANNELS 0",
                 path, line=node.line)
    if missing_offsets:
        warn(f"{missing_offsets} joint(s) or End Site(s) without OFFSET; using 0 0 0", path)
    return Hierarchy(joints=joints, end_sites=end_sites, parents=parents)
