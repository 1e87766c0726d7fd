"""An FBX document as a tree of nodes, whichever encoding it came in: each node has a
name, a list of properties (numbers, strings, bytes or numpy arrays) and child nodes.
The binary and ASCII parsers build it; the reader's scene reads it; the writer builds one
and the binary encoder writes it."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any


class Long(int):
    """An integer kept as a 64-bit property (ids, times), whatever its size: the binary
    parser gives its ``L`` properties as these, and the encoder writes them as ``L``."""


class Float32(float):
    """A float kept as a 32-bit property (``F``), as the binary parser found it."""


@dataclass
class Node:
    name: str
    props: list[Any] = field(default_factory=list)
    children: list[Node] = field(default_factory=list)
    offset: int = 0  # where it starts in the file (a byte, or a line of ASCII), for messages
    # Whether the node has a nested list even when it has no children (a null record in
    # binary, braces in ASCII): the FBX SDK drops some objects without one.
    block: bool = False

    def find(self, name: str) -> Node | None:
        """The first child called ``name``."""
        return next((c for c in self.children if c.name == name), None)

    def all(self, name: str) -> Iterator[Node]:
        """Every child called ``name``."""
        return (c for c in self.children if c.name == name)

    def value(self, name: str, default: Any = None) -> Any:
        """The first property of the first child called ``name``."""
        child = self.find(name)
        return child.props[0] if child is not None and child.props else default

    def add(self, name: str, *props: Any, block: bool = False) -> Node:
        """Append a child (the writer builds documents with it) and return it."""
        child = Node(name, list(props), block=block)
        self.children.append(child)
        return child


@dataclass
class Document:
    """A parsed file: its FBX version (7400 for 7.4), encoding and top-level nodes."""

    version: int
    binary: bool
    root: Node

    def section(self, name: str) -> Node | None:
        return self.root.find(name)
