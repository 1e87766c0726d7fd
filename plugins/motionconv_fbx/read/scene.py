"""What an FBX document says, object by object: every object by its id with its class,
name and properties (its own, else its type's template from Definitions), and the
connections between them (object to object, object to a property of another)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import ReadError

from ..codec.tree import Document, Node

ROOT_ID = 0  # the scene's root: what top-level objects connect to


@dataclass
class FbxObject:
    id: int
    kind: str  # the node name: Model, AnimationCurve, Pose, ...
    name: str  # without its class ("mixamorig:Hips")
    subclass: str  # LimbNode, Null, Mesh, BindPose, ...
    node: Node
    props: dict[str, list[Any]] = field(default_factory=dict)

    def prop(self, name: str, default: Any = None) -> Any:
        """A property's value (a number, or a list of numbers for vectors)."""
        values = self.props.get(name)
        if values is None:
            return default
        return values[0] if len(values) == 1 else values

    def enum(self, name: str, default: int = 0) -> int | None:
        """An enum property's value (``default`` where it is missing), None where it is
        not one whole number (a damaged file's word, vector or NaN in its place)."""
        value = self.prop(name, default)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if value == value and abs(value) < 2**31 and float(value).is_integer():
                return int(value)
        return None


@dataclass
class Scene:
    path: Path
    document: Document
    objects: dict[int, FbxObject]
    parents: dict[int, list[tuple[int, str | None]]]  # child -> [(parent, property)]
    children: dict[int, list[tuple[int, str | None]]]  # parent -> [(child, property)]
    settings: dict[str, list[Any]]

    def setting(self, name: str, default: Any = None) -> Any:
        values = self.settings.get(name)
        return default if not values else values[0]

    def of_kind(self, kind: str, subclass: str | None = None) -> list[FbxObject]:
        return [
            o
            for o in self.objects.values()
            if o.kind == kind and (subclass is None or o.subclass == subclass)
        ]

    def sources(self, target: int, kind: str | None = None) -> list[tuple[FbxObject, str | None]]:
        """The objects connected into ``target`` (its children), with the property each
        connects to."""
        return self._linked(self.children, target, kind)

    def targets(self, source: int, kind: str | None = None) -> list[tuple[FbxObject, str | None]]:
        """The objects ``source`` connects to (its parents), with the property."""
        return self._linked(self.parents, source, kind)

    def _linked(self, table, key: int, kind: str | None) -> list[tuple[FbxObject, str | None]]:
        found = ((self.objects.get(other), prop) for other, prop in table.get(key, ()))
        return [(o, p) for o, p in found if o is not None and (kind is None or o.kind == kind)]


def property_values(node: Node | None) -> dict[str, list[Any]]:
    """``Properties70`` (or FBX 6's ``Properties60``) as name -> values."""
    out: dict[str, list[Any]] = {}
    if node is None:
        return out
    block = node.find("Properties70") or node.find("Properties60")
    if block is None:
        return out
    start = 4 if block.name == "Properties70" else 3
    for p in block.all("P" if block.name == "Properties70" else "Property"):
        if p.props and isinstance(p.props[0], str):
            out[p.props[0]] = list(p.props[start:])
    return out


def _templates(document: Document) -> dict[str, dict[str, list[Any]]]:
    """Per object kind, the default properties Definitions gives it."""
    out: dict[str, dict[str, list[Any]]] = {}
    definitions = document.section("Definitions")
    for kind in definitions.all("ObjectType") if definitions is not None else ():
        if kind.props and isinstance(kind.props[0], str):
            for template in kind.all("PropertyTemplate"):
                out.setdefault(kind.props[0], {}).update(property_values(template))
    return out


def split_name(raw: Any, binary: bool) -> tuple[str, str]:
    """(name, class) of an object's name property: ``Hips\\0\\1Model`` in binary files,
    ``Model::Hips`` in ASCII ones."""
    text = str(raw)
    if binary and "\x00\x01" in text:
        name, _, cls = text.partition("\x00\x01")
        return name, cls
    if not binary and "::" in text:
        cls, _, name = text.partition("::")
        return name, cls
    return text, ""


SINGLE_SECTIONS = ("GlobalSettings", "Definitions", "Objects", "Connections", "Takes")


def _check_sections(path: Path, document: Document) -> None:
    """Each of the scene's sections once: a second one is a damaged or spliced file (which
    of the two would a reader believe?)."""
    seen: dict[str, Node] = {}
    for node in document.root.children:
        if node.name in SINGLE_SECTIONS and node.name in seen:
            where = "byte" if document.binary else "line"
            raise ReadError(
                path,
                f"a second {node.name} section (the first at {where} {seen[node.name].offset})",
                field=f"{node.name} ({where} {node.offset})",
            )
        seen.setdefault(node.name, node)


def read_scene(path: Path, document: Document) -> Scene:
    _check_sections(path, document)
    objects_node = document.section("Objects")
    if objects_node is None:
        raise ReadError(path, "no Objects section: not an FBX scene", field="Objects")
    templates = _templates(document)
    objects: dict[int, FbxObject] = {}
    for node in objects_node.children:
        if len(node.props) < 2 or not isinstance(node.props[0], int):
            raise ReadError(
                path,
                f"a {node.name} object has no numeric id (FBX 6 files are not read; re-export "
                f"as FBX 7.4)",
                field=f"Objects.{node.name}",
            )
        name, _ = split_name(node.props[1], document.binary)
        subclass = str(node.props[2]) if len(node.props) > 2 else ""
        props = dict(templates.get(node.name, {}))
        props.update(property_values(node))
        objects[node.props[0]] = FbxObject(node.props[0], node.name, name, subclass, node, props)
    parents: dict[int, list[tuple[int, str | None]]] = {}
    children: dict[int, list[tuple[int, str | None]]] = {}
    connections = document.section("Connections")
    for c in connections.all("C") if connections is not None else ():
        if len(c.props) < 3 or not all(isinstance(v, int) for v in c.props[1:3]):
            raise ReadError(
                path, "a connection without two object ids", field=_where(c, document.binary)
            )
        child, parent = c.props[1], c.props[2]
        for end in (child, parent):
            if end != ROOT_ID and end not in objects:
                raise ReadError(
                    path,
                    f"a connection names object {end}, which does not exist",
                    field=_where(c, document.binary),
                )
        prop = str(c.props[3]) if c.props[0] == "OP" and len(c.props) > 3 else None
        parents.setdefault(child, []).append((parent, prop))
        children.setdefault(parent, []).append((child, prop))
    settings = property_values(document.section("GlobalSettings"))
    return Scene(path, document, objects, parents, children, settings)


def _where(node: Node, binary: bool) -> str:
    """Where a connection is: its byte in a binary file, its line in an ASCII one."""
    if not node.offset:
        return "Connections"
    return f"Connections ({'byte' if binary else 'line'} {node.offset})"


def as_vector(value: Any, default: tuple[float, float, float]) -> np.ndarray:
    """A property's three numbers as floats (the default when absent or short)."""
    if isinstance(value, (list, tuple)) and len(value) >= 3:
        try:
            return np.array([float(v) for v in value[:3]])
        except (TypeError, ValueError):
            pass
    return np.array(default, dtype=np.float64)
