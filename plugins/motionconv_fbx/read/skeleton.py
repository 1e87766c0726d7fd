"""Which FBX models make the skeleton, in what order, and their static transforms.

The skeleton is every Model of type LimbNode (or Root), with the models that carry them
(a Blender or Mixamo ``Armature`` Null, a scene root): meshes, cameras, lights and
materials are not joints. Parents come before their children, in file order.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionconv.plugin_api import ReadError

from ..facts import ORDERS, rotation_order
from .scene import FbxObject, Scene, as_vector
from .transforms import NodeChannels

JOINT_TYPES = ("LimbNode", "Root")


def model_parent(scene: Scene, model: FbxObject) -> FbxObject | None:
    """The Model ``model`` hangs from (None at the scene's root)."""
    for obj, prop in scene.targets(model.id, "Model"):
        if prop is None:
            return obj
    return None


def skeleton_models(scene: Scene) -> tuple[list[FbxObject], np.ndarray]:
    """The skeleton's models, parents first, and each one's parent index (-1: a root)."""
    models = scene.of_kind("Model")
    joints = [m for m in models if m.subclass in JOINT_TYPES]
    if not joints:
        kinds = sorted({m.subclass or "?" for m in models})
        raise ReadError(
            scene.path,
            f"no skeleton: no Model is a LimbNode (models here: {', '.join(kinds) or 'none'})",
            field="Objects",
        )
    keep: set[int] = set()
    for joint in joints:
        seen: set[int] = set()
        node: FbxObject | None = joint
        while node is not None and node.id not in keep:
            if node.id in seen:
                raise ReadError(
                    scene.path,
                    f"the models' connections form a cycle through {node.name!r}",
                    field="Connections",
                )
            seen.add(node.id)
            keep.add(node.id)
            node = model_parent(scene, node)
    ordered: list[FbxObject] = []
    index: dict[int, int] = {}
    parents: list[int] = []
    kept = [m for m in models if m.id in keep]  # file order
    children: dict[int | None, list[FbxObject]] = {}
    for m in kept:
        up = model_parent(scene, m)
        children.setdefault(up.id if up is not None else None, []).append(m)
    stack = list(reversed(children.get(None, [])))
    while stack:
        m = stack.pop()
        up = model_parent(scene, m)
        index[m.id] = len(ordered)
        ordered.append(m)
        parents.append(index[up.id] if up is not None else -1)
        stack.extend(reversed(children.get(m.id, [])))
    if len(ordered) < len(kept):  # models no chain leads down to from the scene's root
        lost = next(m for m in kept if m.id not in index)
        raise ReadError(
            scene.path,
            f"the models' connections form a cycle through {lost.name!r}",
            field="Connections",
        )
    return ordered, np.array(parents, dtype=np.int64)


def static_channels(model: FbxObject, path: Path) -> NodeChannels:
    """A model's transform inputs from its properties (the Definitions template's where
    it has none). Pre- and post-rotation and the rotation order count only when
    RotationActive is set, as in the FBX SDK."""
    inherit = model.enum("InheritType", 0)
    if inherit is None:
        raise ReadError(path, "InheritType is not a whole number", field=f"Model {model.id}")
    active = bool(model.prop("RotationActive", 0))
    order = ORDERS.index(rotation_order(model.prop("RotationOrder", 0))) if active else 0
    zero = (0.0, 0.0, 0.0)
    return NodeChannels(
        translation=as_vector(model.prop("Lcl Translation"), zero)[None],
        rotation=as_vector(model.prop("Lcl Rotation"), zero)[None],
        scaling=as_vector(model.prop("Lcl Scaling"), (1.0, 1.0, 1.0))[None],
        pre_rotation=as_vector(model.prop("PreRotation"), zero) if active else np.zeros(3),
        post_rotation=as_vector(model.prop("PostRotation"), zero) if active else np.zeros(3),
        rotation_offset=as_vector(model.prop("RotationOffset"), zero),
        rotation_pivot=as_vector(model.prop("RotationPivot"), zero),
        scaling_offset=as_vector(model.prop("ScalingOffset"), zero),
        scaling_pivot=as_vector(model.prop("ScalingPivot"), zero),
        order=order,
        inherit=inherit,
    )


def bind_pose(scene: Scene) -> dict[int, np.ndarray]:
    """Model id -> its world matrix (4, 4, column vectors) in the first BindPose."""
    poses = scene.of_kind("Pose", "BindPose")
    out: dict[int, np.ndarray] = {}
    for pose in poses[:1]:
        for entry in pose.node.all("PoseNode"):
            node_id, matrix = entry.value("Node"), entry.value("Matrix")
            if not isinstance(node_id, int) or not isinstance(matrix, np.ndarray):
                continue
            if matrix.size != 16 or not np.all(np.isfinite(matrix)):
                raise ReadError(
                    scene.path,
                    f"a bind pose matrix of {matrix.size} numbers, or not finite",
                    field=f"Pose {pose.name!r}",
                )
            out[node_id] = matrix.reshape(4, 4).T  # stored column by column
    return out
