"""Mapping files: the joints of rigs no naming scheme knows, named by the user.

``KEY = JOINT`` lines (``#`` starts a comment), or a JSON object. KEY is a role
(``leftUpperArm``) or a joint of the source; JOINT a joint of the target. Parsing only:
the API reads the file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from ..body.schemes import ROLES
from ..errors import MotionConvError


@dataclass
class Mapping:
    """What a mapping file says: target joint per role, and source joint -> target joint."""

    roles: dict[str, str] = field(default_factory=dict)
    joints: dict[str, str] = field(default_factory=dict)
    lines: dict[str, int] = field(default_factory=dict)  # key -> its line, for messages
    path: Path | None = None


def parse_mapping(text: str, path: Path | str) -> Mapping:
    """What a mapping file's ``text`` says; ``path`` names it in messages."""
    path = Path(path)
    pairs: list[tuple[str, str, int]] = []
    if text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise MotionConvError(f"{path}: line {exc.lineno}: not valid JSON: {exc.msg}") from None
        if not isinstance(data, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in data.items()
        ):
            raise MotionConvError(
                f"{path}: expected a JSON object of names, ROLE_OR_JOINT: TARGET_JOINT"
            )
        pairs = [(k, v, 0) for k, v in data.items()]
    else:
        for number, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            key, sep, value = line.partition("=")
            if not sep:
                key, sep, value = line.partition(":")
            if not sep or not key.strip() or not value.strip():
                raise MotionConvError(
                    f"{path}: line {number}: expected ROLE_OR_JOINT = TARGET_JOINT, got {line!r}"
                )
            pairs.append((key.strip(), value.strip(), number))
    return mapping_from_pairs(pairs, path)


def mapping_from_pairs(pairs: list[tuple[str, str, int]], path: Path | str) -> Mapping:
    """A Mapping of ``(key, target joint, line)`` triples (line 0: none)."""
    mapping = Mapping(path=Path(path))
    for key, value, number in pairs:
        if key in ROLES:  # exact: "LeftHand" may be a source joint; settled when applied
            mapping.roles[key] = value
        else:
            mapping.joints[key] = value
        mapping.lines[key] = number
    return mapping


def where(mapping: Mapping, key: str) -> str:
    """``FILE: line N`` of a key, for messages."""
    number = mapping.lines.get(key, 0)
    return f"{mapping.path}: line {number}" if number else f"{mapping.path}"
