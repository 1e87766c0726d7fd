"""The figure an FBX carries by default: a bone mesh bound rigidly to the joints (a Mesh
model, its Geometry, a Skin deformer with a Cluster per joint and its bind matrices, and a
BindPose), so engines import a skeletal mesh and viewers show a body."""

from __future__ import annotations

import numpy as np

from motionconv.plugin_api import Motion, bone_mesh, ops
from motionconv.plugin_api import rotations as rot

from ..codec.tree import Long, Node
from .builder import Builder, add_properties70


def add_figure(doc: Builder, motion: Motion, models: list[int], scale: float) -> None:
    """A bone mesh bound rigidly to the joints in the rest pose."""
    sk = motion.skeleton
    rest_rot, rest_pos = ops.rest_world(sk)
    vertices, faces, owners = bone_mesh(sk, (rest_rot, rest_pos))
    mesh_model, mesh_node = doc.add("Model", "figure", "Model", "Mesh")
    mesh_node.add("Version", 232)
    add_properties70(
        mesh_node,
        ("InheritType", "enum", "", "", 1),
        ("DefaultAttributeIndex", "int", "Integer", "", 0),
        ("Lcl Translation", "Lcl Translation", "", "A", 0.0, 0.0, 0.0),
        ("Lcl Rotation", "Lcl Rotation", "", "A", 0.0, 0.0, 0.0),
        ("Lcl Scaling", "Lcl Scaling", "", "A", 1.0, 1.0, 1.0),
    )
    mesh_node.add("Shading", True)
    mesh_node.add("Culling", "CullingOff")
    doc.connect(mesh_model, 0)
    geometry, geo = doc.add("Geometry", "figure", "Geometry", "Mesh")
    geo.add("Vertices", np.ascontiguousarray(vertices * scale, dtype=np.float64).reshape(-1))
    polygons = faces.astype(np.int32).copy()
    polygons[:, -1] = -polygons[:, -1] - 1  # a polygon's last index is written as -(i + 1)
    geo.add("PolygonVertexIndex", polygons.reshape(-1))
    geo.add("GeometryVersion", 124)
    doc.connect(geometry, mesh_model)
    skin, skin_node = doc.add("Deformer", "figure", "Deformer", "Skin")
    skin_node.add("Version", 101)
    skin_node.add("Link_DeformAcuracy", 50.0)
    doc.connect(skin, geometry)
    pose, pose_node = doc.add("Pose", "figure", "Pose", "BindPose")
    pose_node.add("Type", "BindPose")
    pose_node.add("Version", 100)
    pose_node.add("NbPoseNodes", len(models) + 1)
    _pose_node(pose_node, mesh_model, np.eye(4))
    for j, model in enumerate(models):
        world = np.eye(4)
        world[:3, :3] = rot.quat_to_matrix(rest_rot[j])
        world[:3, 3] = rest_pos[j] * scale
        _pose_node(pose_node, model, world)
        bound = np.flatnonzero(owners == j)
        if not bound.size:
            continue
        cluster, node = doc.add("Deformer", sk.names[j], "SubDeformer", "Cluster")
        node.add("Version", 100)
        node.add("UserData", "", "")
        node.add("Indexes", bound.astype(np.int32))
        node.add("Weights", np.ones(bound.size))
        node.add("Transform", _column_major(np.linalg.inv(world)))
        node.add("TransformLink", _column_major(world))
        doc.connect(cluster, skin)
        doc.connect(model, cluster)


def _pose_node(pose: Node, model: int, world: np.ndarray) -> None:
    entry = pose.add("PoseNode")
    entry.add("Node", Long(model))
    entry.add("Matrix", _column_major(world))


def _column_major(m: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(m.T, dtype=np.float64).reshape(-1)
