"""Write a motion as binary FBX 7.4: LimbNode models in the source's hierarchy and names,
their rest pose in the Lcl transforms (no pre-rotations: Unity, Unreal and Maya import it
as a clean bind pose), one AnimationStack and layer named after the take with a curve per
animated channel and one key per frame at the exact frame times, and by default a skinned
bone mesh (Geometry, Skin, Clusters, BindPose) so engines import a skeletal mesh.

The file is Y up, right-handed, in centimetres (FBX's own unit, UnitScaleFactor 1) or
metres (``units=m``, UnitScaleFactor 100).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionconv.plugin_api import Motion, WriteError, ops
from motionconv.plugin_api import rotations as rot

from ..codec.binary_encode import encode
from ..codec.tree import Long
from ..facts import (
    AXIS,
    CUSTOM_TIME_MODE,
    DROP_FRAME_MODES,
    LINEAR,
    ORDERS,
    TICKS_PER_SECOND,
    TIME_MODES,
)
from .builder import Builder, add_properties70, global_settings
from .figure import add_figure

MOVE_TOLERANCE = 1e-7  # metres: translation curves only where a joint really moves
TURN_TOLERANCE = 1e-9  # quaternion distance: rotation curves only where a joint turns
# KeyAttrFlags: linear interpolation; the tangent weights' default (1/3, as two int16).
LINEAR_KEYS = np.array([LINEAR], dtype=np.int32)
KEY_DATA = np.array(
    [0.0, 0.0, np.frombuffer(bytes.fromhex("050d050d"), "<f4")[0], 0.0], dtype=np.float32
)


def write_fbx(motion: Motion, out, *, units: str, mesh: bool) -> None:
    """Write ``motion`` to ``out.path`` (options validated by the option table)."""
    scale = 100.0 if units == "cm" else 1.0  # file units per metre
    names = motion.skeleton.names
    for n in names:
        if "\x00" in n:
            raise WriteError(out.target, f"joint name {n!r} cannot be written to FBX")
    orders = _orders(motion)
    take = Path(out.target).stem or "Take 001"
    ticks = _key_times(motion)
    span = (0, int(ticks[-1]) if len(ticks) else 0)
    doc = Builder()
    layer = _animation_stack(doc, take, span)
    models = _skeleton(doc, motion, orders, scale)
    _animation(doc, layer, motion, models, orders, scale, ticks)
    if mesh:
        add_figure(doc, motion, models, scale)
    settings = global_settings(1.0 if units == "cm" else 100.0, *_time_mode(motion.fps), span)
    Path(out.path).write_bytes(encode(doc.nodes(settings, take, span)))


def _orders(motion: Motion) -> list[int]:
    """Each joint's FBX RotationOrder: the source's Euler order where it has one (meta
    ``rotation_orders``, axes as in the product R = R_a R_b R_c), else XYZ."""
    given = motion.meta.get("rotation_orders")
    given = given if isinstance(given, dict) else {}
    out = []
    for name in motion.skeleton.names:
        product = str(given.get(name, "ZYX")).upper()
        applied = product[::-1]  # FBX names the axis applied first first
        out.append(ORDERS.index(applied) if applied in ORDERS else 0)
    return out


def _euler_degrees(q: np.ndarray, order: int, continuous: bool = False) -> np.ndarray:
    """FBX Euler angles (degrees, by axis X, Y, Z) of quaternions in ``order``.

    ``continuous``: along the first axis (frames), each frame takes the solution nearest
    the previous one. That rule works on the angles in the product's order (its middle
    angle is the one that folds at gimbal lock), so it runs before they are put by axis.
    """
    product = ORDERS[order][::-1]
    angles = rot.quat_to_euler(q, product)
    if continuous:
        angles = rot.make_euler_continuous(angles)
    by_axis = np.empty_like(angles)
    for k, axis in enumerate(product):
        by_axis[..., AXIS[axis]] = angles[..., k]
    return np.degrees(by_axis)


def _skeleton(doc: Builder, motion: Motion, orders: list[int], scale: float) -> list[int]:
    sk = motion.skeleton
    models = []
    height = max(ops.skeleton_height(sk), 1e-6) * scale
    for j, name in enumerate(sk.names):
        attr, attr_node = doc.add("NodeAttribute", name, "NodeAttribute", "LimbNode")
        add_properties70(attr_node, ("Size", "double", "Number", "", 0.01 * height))
        attr_node.add("TypeFlags", "Skeleton")
        model, node = doc.add("Model", name, "Model", "LimbNode")
        node.add("Version", 232)
        rest_r = _euler_degrees(sk.rest_rotations[j : j + 1], orders[j])[0]
        rest_t = sk.rest_translations[j] * scale
        entries = [
            ("RotationActive", "bool", "", "", 1),
            ("InheritType", "enum", "", "", 1),
            ("ScalingMax", "Vector3D", "Vector", "", 0.0, 0.0, 0.0),
            ("DefaultAttributeIndex", "int", "Integer", "", 0),
            ("Lcl Translation", "Lcl Translation", "", "A", *map(float, rest_t)),
            ("Lcl Rotation", "Lcl Rotation", "", "A", *map(float, rest_r)),
            ("Lcl Scaling", "Lcl Scaling", "", "A", 1.0, 1.0, 1.0),
        ]
        if orders[j]:
            entries.insert(0, ("RotationOrder", "enum", "", "", orders[j]))
        add_properties70(node, *entries)
        node.add("Shading", True)
        node.add("Culling", "CullingOff")
        doc.connect(attr, model)
        parent = int(sk.parents[j])
        doc.connect(model, models[parent] if parent >= 0 else 0)
        models.append(model)
    return models


def _key_times(motion: Motion) -> np.ndarray:
    """Ticks of every frame: k / fps, exact for the common rates."""
    k = np.arange(motion.frame_count, dtype=np.int64)
    per_frame = TICKS_PER_SECOND / motion.fps
    if abs(per_frame - round(per_frame)) < 1e-6:
        return k * int(round(per_frame))
    return np.round(k * per_frame).astype(np.int64)


def _time_mode(fps: float) -> tuple[int, float]:
    for mode, rate in TIME_MODES.items():
        if mode not in DROP_FRAME_MODES and abs(rate - fps) < 1e-9 * fps:
            return mode, fps
    return CUSTOM_TIME_MODE, fps  # custom: CustomFrameRate says it


def _animation_stack(doc: Builder, take: str, span: tuple[int, int]) -> int:
    stack, node = doc.add("AnimationStack", take, "AnimStack", "")
    add_properties70(
        node,
        ("LocalStart", "KTime", "Time", "", Long(span[0])),
        ("LocalStop", "KTime", "Time", "", Long(span[1])),
        ("ReferenceStart", "KTime", "Time", "", Long(span[0])),
        ("ReferenceStop", "KTime", "Time", "", Long(span[1])),
    )
    # An empty nested list (a null record): the FBX SDK drops a layer without one, and
    # with it the whole take.
    layer, _ = doc.add("AnimationLayer", "BaseLayer", "AnimLayer", "", block=True)
    doc.connect(layer, stack)
    return layer


def _animation(doc, layer, motion, models, orders, scale, ticks) -> None:
    """A curve node, and a curve per component, for every channel that differs from the
    rest pose in some frame: one key per frame where it moves, one key where it holds."""
    if motion.frame_count == 0:
        return
    sk = motion.skeleton
    moves = ops.translation_deviation(motion) > MOVE_TOLERANCE
    rest_q = sk.rest_rotations[None]
    turns = 1.0 - np.abs(np.sum(motion.rotations * rest_q, axis=-1))  # (F, J)
    for j, model in enumerate(models):
        channels = []
        if turns[:, j].max() > TURN_TOLERANCE:
            q = rot.make_quaternions_continuous(motion.rotations[:, j])
            channels.append(("R", "Lcl Rotation", _euler_degrees(q, orders[j], continuous=True)))
        offset = motion.translations[:, j] - sk.rest_translations[j]
        if moves[j] or np.abs(offset).max() > MOVE_TOLERANCE:
            channels.append(("T", "Lcl Translation", motion.translations[:, j] * scale))
        for short, prop, values in channels:
            _curve_node(doc, layer, model, short, prop, values, ticks)


def _curve_node(doc, layer, model, short, prop, values, ticks) -> None:
    node_id, node = doc.add("AnimationCurveNode", short, "AnimCurveNode", "")
    add_properties70(
        node, *[(f"d|{a}", "Number", "", "A", float(values[0, i])) for i, a in enumerate("XYZ")]
    )
    doc.connect(node_id, layer)
    doc.connect(node_id, model, prop)
    for i, axis in enumerate("XYZ"):
        component = values[:, i]
        held = np.ptp(component) <= 1e-12 * max(1.0, float(np.abs(component).max()))
        keys = ticks[:1] if held else ticks
        data = component[:1] if held else component
        curve, c = doc.add("AnimationCurve", "", "AnimCurve", "")
        c.add("Default", float(component[0]))
        c.add("KeyVer", 4008)
        c.add("KeyTime", np.ascontiguousarray(keys, dtype=np.int64))
        c.add("KeyValueFloat", np.ascontiguousarray(data, dtype=np.float32))
        c.add("KeyAttrFlags", LINEAR_KEYS)
        c.add("KeyAttrDataFloat", KEY_DATA)
        c.add("KeyAttrRefCount", np.array([len(keys)], dtype=np.int32))
        doc.connect(curve, node_id, f"d|{axis}")
