"""Checks on a glTF document before the reader uses any of it: every index in range, every
type and count one the spec allows and the bytes can hold, the node graph a forest, our own
extras sane. A failure is one ReadError naming the field (``accessors[3].count``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from motionconv.plugin_api import ReadError

from .constants import COMPONENT_BYTES, INTERPOLATIONS, TYPE_WIDTHS

_MAX_COUNT = 1 << 31


class _Checker:
    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, field: str, message: str) -> ReadError:
        return ReadError(self.path, message, field=field)

    def index(self, value: Any, size: int, field: str, what: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(
                field, f"must be the index of one of the {size} {what}, got {str(value)[:20]!r}"
            )
        if not 0 <= value < size:
            raise self.fail(
                field,
                f"is {value}, but there are {size} {what} (0-{size - 1})"
                if size
                else f"is {value}, but there are no {what}",
            )
        return value

    def whole(self, value: Any, field: str, low: int = 0, high: int = _MAX_COUNT) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.fail(
                field, f"must be a whole number from {low} to {high}, got {str(value)[:24]!r}"
            )
        return value

    def numbers(self, value: Any, count: int, field: str) -> None:
        if (
            not isinstance(value, list)
            or len(value) != count
            or not all(
                isinstance(v, (int, float))
                and not isinstance(v, bool)
                and math.isfinite(v)
                and abs(v) < 1e30
                for v in value
            )
        ):
            got = f"{len(value)} values" if isinstance(value, list) else type(value).__name__
            if isinstance(value, list) and len(value) == count:
                got = "a value that is not a finite number (or beyond 1e30)"
            raise self.fail(field, f"must be {count} finite numbers, got {got}")


def check_document(gltf: Any, path: Path, buffer_sizes: list[int]) -> None:
    """Raise a ReadError at the first field the reader could not trust."""
    c = _Checker(path)
    nodes = gltf.nodes or []
    if not nodes:
        raise c.fail("nodes", "the document has no nodes")
    _check_nodes(c, nodes)
    views = gltf.bufferViews or []
    for i, view in enumerate(views):
        buffer = c.index(view.buffer, len(buffer_sizes), f"bufferViews[{i}].buffer", "buffers")
        offset = c.whole(view.byteOffset or 0, f"bufferViews[{i}].byteOffset")
        length = c.whole(view.byteLength, f"bufferViews[{i}].byteLength")
        if offset + length > buffer_sizes[buffer]:
            raise c.fail(
                f"bufferViews[{i}]",
                f"reaches byte {offset + length} of buffer "
                f"{buffer}, which holds {buffer_sizes[buffer]}",
            )
        if view.byteStride is not None:
            c.whole(view.byteStride, f"bufferViews[{i}].byteStride", 4, 252)
    for i, acc in enumerate(gltf.accessors or []):
        _check_accessor(c, acc, i, views)
    for i, skin in enumerate(gltf.skins or []):
        joints = skin.joints
        if not isinstance(joints, list) or not joints:
            raise c.fail(f"skins[{i}].joints", "must list at least one joint node")
        for k, j in enumerate(joints):
            c.index(j, len(nodes), f"skins[{i}].joints[{k}]", "nodes")
    for i, anim in enumerate(gltf.animations or []):
        _check_animation(c, anim, i, len(nodes), len(gltf.accessors or []))
    _check_extras(c, gltf.extras)


def _check_nodes(c: _Checker, nodes: list) -> None:
    parent: dict[int, int] = {}
    for i, node in enumerate(nodes):
        children = node.children or []
        if not isinstance(children, list):
            raise c.fail(f"nodes[{i}].children", "must be a list of node indices")
        for k, child in enumerate(children):
            child = c.index(child, len(nodes), f"nodes[{i}].children[{k}]", "nodes")
            if child == i or child in parent:
                raise c.fail(
                    f"nodes[{i}].children",
                    f"node {child} has two parents or is its "
                    f"own child: the node graph must be a forest",
                )
            parent[child] = i
        for attr, count in (("translation", 3), ("rotation", 4), ("scale", 3), ("matrix", 16)):
            value = getattr(node, attr)
            if value is not None:
                c.numbers(value, count, f"nodes[{i}].{attr}")
    for start in range(len(nodes)):  # no cycles: every walk up ends at a root
        seen, n = set(), start
        while n in parent:
            if n in seen:
                raise c.fail(f"nodes[{start}].children", "the node graph has a cycle")
            seen.add(n)
            n = parent[n]


def _check_accessor(c: _Checker, acc: Any, i: int, views: list) -> None:
    if acc.componentType not in COMPONENT_BYTES:
        raise c.fail(
            f"accessors[{i}].componentType",
            f"{str(acc.componentType)[:12]!r} is not a glTF component type",
        )
    if acc.type not in TYPE_WIDTHS:
        raise c.fail(f"accessors[{i}].type", f"{str(acc.type)[:12]!r} is not a glTF type")
    count = c.whole(acc.count, f"accessors[{i}].count", 1)
    if acc.bufferView is None:
        return  # all zeros, by the spec; the reader decides whether zeros can be used
    view = views[c.index(acc.bufferView, len(views), f"accessors[{i}].bufferView", "bufferViews")]
    width = TYPE_WIDTHS[acc.type] * COMPONENT_BYTES[acc.componentType]
    stride = view.byteStride or width
    offset = c.whole(acc.byteOffset or 0, f"accessors[{i}].byteOffset")
    needed = offset + (count - 1) * stride + width
    if needed > (view.byteLength or 0):
        raise c.fail(
            f"accessors[{i}].count",
            f"{count} values need {needed} bytes of "
            f"bufferView {acc.bufferView}, which holds {view.byteLength}",
        )


def _check_animation(c: _Checker, anim: Any, i: int, nodes: int, accessors: int) -> None:
    samplers = anim.samplers or []
    for k, sampler in enumerate(samplers):
        field = f"animations[{i}].samplers[{k}]"
        c.index(sampler.input, accessors, f"{field}.input", "accessors")
        c.index(sampler.output, accessors, f"{field}.output", "accessors")
        if sampler.interpolation not in INTERPOLATIONS:
            raise c.fail(
                f"{field}.interpolation",
                f"{str(sampler.interpolation)[:16]!r} is not LINEAR, STEP or CUBICSPLINE",
            )
    for k, channel in enumerate(anim.channels or []):
        field = f"animations[{i}].channels[{k}]"
        c.index(channel.sampler, len(samplers), f"{field}.sampler", "samplers")
        target = channel.target
        if target is None:
            raise c.fail(f"{field}.target", "a channel needs a target")
        if target.node is not None:
            c.index(target.node, nodes, f"{field}.target.node", "nodes")


def _check_extras(c: _Checker, extras: Any) -> None:
    if not isinstance(extras, dict) or "motionconv" not in extras:
        return
    ours = extras["motionconv"]
    if not isinstance(ours, dict):
        raise c.fail("extras.motionconv", "must be an object")
    fps = ours.get("fps")
    if fps is not None and (
        isinstance(fps, bool)
        or not isinstance(fps, (int, float))
        or not math.isfinite(fps)
        or not 0 < fps <= 10_000
    ):
        raise c.fail(
            "extras.motionconv.fps", f"must be a frame rate (0 to 10000), got {str(fps)[:20]!r}"
        )
    frames = ours.get("frames")
    if frames is not None:
        c.whole(frames, "extras.motionconv.frames")
