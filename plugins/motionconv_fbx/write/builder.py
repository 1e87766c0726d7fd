"""The parts of an FBX document every file has: the header extension, the scene settings,
the document and definitions sections, and the object and connection lists the writer
fills, with object ids handed out in order."""

from __future__ import annotations

from datetime import datetime, timezone

from ..codec.tree import Long, Node
from ..facts import CREATION_TIME, FILE_ID, WRITTEN_VERSION

CREATOR = "motionconv"


def add_properties70(node: Node, *entries: tuple) -> Node:
    """A Properties70 child: one ``P`` per (name, type, label, flags, values...)."""
    block = node.add("Properties70")
    for entry in entries:
        block.add("P", *entry)
    return block


class Builder:
    """Objects and connections as they are added; ``nodes()`` makes the document."""

    def __init__(self) -> None:
        self.objects = Node("Objects")
        self.connections = Node("Connections")
        self.counts: dict[str, int] = {}
        self._next = 1_000_000

    def new_id(self) -> Long:
        self._next += 1
        return Long(self._next)

    def add(
        self, kind: str, name: str, cls: str, subclass: str, block: bool = False
    ) -> tuple[Long, Node]:
        """An object ``kind`` named ``name`` (its class written after it, as FBX does);
        ``block``: with a nested list even when it has no children."""
        oid = self.new_id()
        node = self.objects.add(kind, oid, f"{name}\x00\x01{cls}", subclass, block=block)
        self.counts[kind] = self.counts.get(kind, 0) + 1
        return oid, node

    def connect(self, child: int, parent: int, prop: str | None = None) -> None:
        if prop is None:
            self.connections.add("C", "OO", Long(child), Long(parent))
        else:
            self.connections.add("C", "OP", Long(child), Long(parent), prop)

    def nodes(self, settings: Node, take: str, span: tuple[int, int]) -> list[Node]:
        return [
            _header(),
            Node("FileId", [FILE_ID]),
            Node("CreationTime", [CREATION_TIME]),
            Node("Creator", [CREATOR]),
            settings,
            _documents(take),
            Node("References"),
            self._definitions(),
            self.objects,
            self.connections,
            _takes(take, span),
        ]

    def _definitions(self) -> Node:
        node = Node("Definitions")
        node.add("Version", 100)
        node.add("Count", 1 + sum(self.counts.values()))
        node.add("ObjectType", "GlobalSettings").add("Count", 1)
        for kind, count in self.counts.items():
            node.add("ObjectType", kind).add("Count", count)
        return node


def _header() -> Node:
    header = Node("FBXHeaderExtension")
    header.add("FBXHeaderVersion", 1003)
    header.add("FBXVersion", WRITTEN_VERSION)
    header.add("EncryptionType", 0)
    stamp = header.add("CreationTimeStamp")
    now = datetime.now(timezone.utc)
    stamp.add("Version", 1000)
    for name, value in (
        ("Year", now.year),
        ("Month", now.month),
        ("Day", now.day),
        ("Hour", now.hour),
        ("Minute", now.minute),
        ("Second", now.second),
        ("Millisecond", now.microsecond // 1000),
    ):
        stamp.add(name, value)
    header.add("Creator", CREATOR)
    return header


def _documents(take: str) -> Node:
    documents = Node("Documents")
    documents.add("Count", 1)
    document = documents.add("Document", Long(1_000_000), "Scene", "Scene")
    add_properties70(
        document,
        ("SourceObject", "object", "", ""),
        ("ActiveAnimStackName", "KString", "", "", take),
    )
    document.add("RootNode", Long(0))
    return documents


def _takes(take: str, span: tuple[int, int]) -> Node:
    takes = Node("Takes")
    takes.add("Current", take)
    entry = takes.add("Take", take)
    entry.add("FileName", f"{take}.tak")
    entry.add("LocalTime", Long(span[0]), Long(span[1]))
    entry.add("ReferenceTime", Long(span[0]), Long(span[1]))
    return takes


def global_settings(unit_scale: float, time_mode: int, fps: float, span: tuple[int, int]) -> Node:
    """Y up, +Z front, +X across (right-handed), the unit, the frame rate and the span."""
    node = Node("GlobalSettings")
    node.add("Version", 1000)
    add_properties70(
        node,
        ("UpAxis", "int", "Integer", "", 1),
        ("UpAxisSign", "int", "Integer", "", 1),
        ("FrontAxis", "int", "Integer", "", 2),
        ("FrontAxisSign", "int", "Integer", "", 1),
        ("CoordAxis", "int", "Integer", "", 0),
        ("CoordAxisSign", "int", "Integer", "", 1),
        ("OriginalUpAxis", "int", "Integer", "", 1),
        ("OriginalUpAxisSign", "int", "Integer", "", 1),
        ("UnitScaleFactor", "double", "Number", "", float(unit_scale)),
        ("OriginalUnitScaleFactor", "double", "Number", "", float(unit_scale)),
        ("AmbientColor", "ColorRGB", "Color", "", 0.0, 0.0, 0.0),
        ("DefaultCamera", "KString", "", "", "Producer Perspective"),
        ("TimeMode", "enum", "", "", time_mode),
        ("TimeProtocol", "enum", "", "", 2),
        ("SnapOnFrameMode", "enum", "", "", 0),
        ("TimeSpanStart", "KTime", "Time", "", Long(span[0])),
        ("TimeSpanStop", "KTime", "Time", "", Long(span[1])),
        ("CustomFrameRate", "double", "Number", "", float(fps)),
        ("TimeMarker", "Compound", "", ""),
        ("CurrentTimeMarker", "int", "Integer", "", -1),
    )
    return node
