"""Write the neutral model as a skinned, animated glTF 2.0 asset (.glb or .gltf).

Joints are nodes with translation / rotation (never ``matrix``, which cannot be
animated); a skin carries inverse bind matrices from the rest pose; one animation has
LINEAR samplers keyed at exactly k / fps from 0. A rigidly skinned bone mesh sits at the
scene root (Blender builds an armature only when a skin and a mesh are present).

The document is plain JSON (dicts serialised by orjson) and the GLB container is the
spec's 12-byte header plus a JSON and a BIN chunk: building hundreds of accessors as
library objects and serialising them through dataclasses cost more than the rest of the
write. Every buffer is assembled with numpy; pygltflib is only the reader's.
"""

from __future__ import annotations

import base64
import struct
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from motionconv.plugin_api import Motion, bone_mesh, ops, warn
from motionconv.plugin_api import rotations as rot

from .constants import (
    ARRAY_BUFFER,
    BIN_CHUNK,
    ELEMENT_ARRAY_BUFFER,
    FLOAT,
    GLB_MAGIC,
    GLB_VERSION,
    JSON_CHUNK,
    TYPE_OF_WIDTH,
    UINT,
    USHORT,
)

MOVE_TOLERANCE = 1e-7  # metres: translation channels only where a joint really moves


class _Buffer:
    """One binary buffer built from numpy arrays, with a buffer view and accessor each."""

    def __init__(self, doc: dict[str, Any]) -> None:
        self.doc = doc
        self.chunks: list[bytes] = []
        self.size = 0

    def add(
        self,
        data: np.ndarray,
        component: int,
        count_type: int,
        *,
        target: int | None = None,
        minmax: bool = False,
    ) -> int:
        raw = np.ascontiguousarray(data).tobytes()
        pad = (-self.size) % 4
        if pad:
            self.chunks.append(b"\x00" * pad)
            self.size += pad
        view: dict[str, Any] = {"buffer": 0, "byteOffset": self.size, "byteLength": len(raw)}
        if target is not None:
            view["target"] = target
        self.chunks.append(raw)
        self.size += len(raw)
        views = self.doc.setdefault("bufferViews", [])
        views.append(view)
        flat = data.reshape(len(data), -1)
        accessor: dict[str, Any] = {
            "bufferView": len(views) - 1,
            "componentType": component,
            "count": len(data),
            "type": TYPE_OF_WIDTH[flat.shape[1]],
        }
        if minmax:
            cast = float if component == FLOAT else int
            accessor["min"] = [cast(v) for v in flat.min(axis=0)]
            accessor["max"] = [cast(v) for v in flat.max(axis=0)]
        accessors = self.doc.setdefault("accessors", [])
        accessors.append(accessor)
        return len(accessors) - 1

    def blob(self) -> bytes:
        data = b"".join(self.chunks)
        return data + b"\x00" * ((-len(data)) % 4)


def build_document(motion: Motion, *, mesh: bool) -> tuple[dict[str, Any], bytes]:
    """The glTF JSON document (without its buffer's uri) and its binary buffer."""
    sk = motion.skeleton
    frames = motion.frame_count
    doc: dict[str, Any] = {"asset": {"version": "2.0", "generator": "motionconv"}}
    buf = _Buffer(doc)
    count = sk.joint_count
    children: list[list[int]] = [[] for _ in range(count)]
    for j, p in enumerate(sk.parents):
        if p >= 0:
            children[int(p)].append(j)
    rest_t = sk.rest_translations.tolist()
    rest_r = rot.normalize(sk.rest_rotations).tolist()
    nodes: list[dict[str, Any]] = []
    for j in range(count):
        node: dict[str, Any] = {
            "name": sk.names[j],
            "rotation": rest_r[j],
            "translation": rest_t[j],
        }
        if children[j]:
            node["children"] = children[j]
        nodes.append(node)
    doc["nodes"] = nodes
    scene_nodes = [int(r) for r in sk.roots]

    if frames:
        times = (np.arange(frames, dtype=np.float64) / motion.fps).astype(np.float32)
        time_acc = buf.add(times, FLOAT, 1, minmax=True)
        samplers: list[dict[str, Any]] = []
        channels: list[dict[str, Any]] = []
        moves = ops.translation_deviation(motion) > MOVE_TOLERANCE
        scales = motion.scales
        scaled = scales is not None and np.abs(scales - scales[:1]).max(initial=0.0) > 1e-9

        def per_joint(values: np.ndarray) -> np.ndarray:  # (J, F, n) float32: joint-major
            return np.ascontiguousarray(np.swapaxes(values, 0, 1), dtype=np.float32)

        rotations = per_joint(rot.make_quaternions_continuous(motion.rotations, dtype=np.float32))
        translations = per_joint(motion.translations[:, moves])
        scales = per_joint(scales) if scaled else None
        moving = np.cumsum(moves) - 1  # row of a moving joint in ``translations``
        for j in range(count):
            tracks = [("rotation", rotations[j])]
            if moves[j]:
                tracks.append(("translation", translations[moving[j]]))
            if scales is not None:
                tracks.append(("scale", scales[j]))
            for path, values in tracks:
                out = buf.add(values, FLOAT, values.shape[1])
                samplers.append({"input": time_acc, "output": out, "interpolation": "LINEAR"})
                channels.append({"sampler": len(samplers) - 1, "target": {"node": j, "path": path}})
        doc["animations"] = [{"name": "motion", "channels": channels, "samplers": samplers}]

    if mesh:
        _add_skinned_mesh(doc, buf, motion)
        scene_nodes.append(len(nodes) - 1)
    doc["scenes"] = [{"nodes": scene_nodes}]
    doc["scene"] = 0
    doc["extras"] = {"motionconv": {"fps": float(motion.fps), "frames": frames}}
    blob = buf.blob()
    if blob:
        doc["buffers"] = [{"byteLength": len(blob)}]
    return doc, blob


def _add_skinned_mesh(doc: dict[str, Any], buf: _Buffer, motion: Motion) -> None:
    sk = motion.skeleton
    rest_r, rest_p = ops.rest_world(sk)
    vertices, faces, owners = bone_mesh(sk, (rest_r, rest_p))
    inverse = np.linalg.inv(rot.transform_matrices(rest_r, rest_p))
    inverse_bind = np.swapaxes(inverse, -1, -2).reshape(-1, 16)  # column-major
    ibm = buf.add(inverse_bind.astype(np.float32), FLOAT, 16)
    skin: dict[str, Any] = {
        "name": "skeleton",
        "joints": list(range(sk.joint_count)),
        "inverseBindMatrices": ibm,
    }
    if len(sk.roots) == 1:
        skin["skeleton"] = int(sk.roots[0])
    doc["skins"] = [skin]
    position = buf.add(vertices.astype(np.float32), FLOAT, 3, target=ARRAY_BUFFER, minmax=True)
    joints = np.zeros((len(owners), 4), dtype=np.uint16)
    joints[:, 0] = owners
    weights = np.zeros((len(owners), 4), dtype=np.float32)
    weights[:, 0] = 1.0
    joints_acc = buf.add(joints, USHORT, 4, target=ARRAY_BUFFER)
    weights_acc = buf.add(weights, FLOAT, 4, target=ARRAY_BUFFER)
    index_type = USHORT if len(vertices) < 65535 else UINT
    indices = faces.astype(np.uint16 if index_type == USHORT else np.uint32).reshape(-1, 1)
    index_acc = buf.add(indices, index_type, 1, target=ELEMENT_ARRAY_BUFFER)
    doc["materials"] = [
        {
            "name": "bones",
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.8, 0.55, 0.2, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.8,
            },
        }
    ]
    doc["meshes"] = [
        {
            "name": "bones",
            "primitives": [
                {
                    "attributes": {
                        "POSITION": position,
                        "JOINTS_0": joints_acc,
                        "WEIGHTS_0": weights_acc,
                    },
                    "indices": index_acc,
                    "material": 0,
                }
            ],
        }
    ]
    doc["nodes"].append({"name": "bones", "mesh": 0, "skin": 0})


def glb_bytes(doc: dict[str, Any], blob: bytes) -> bytes:
    """The binary container: header, JSON chunk (space padded), BIN chunk (zero padded)."""
    text = orjson.dumps(doc)
    text += b" " * ((-len(text)) % 4)
    parts = [struct.pack("<II", len(text), JSON_CHUNK), text]
    if blob:
        parts += [struct.pack("<II", len(blob), BIN_CHUNK), blob]
    body = b"".join(parts)
    return struct.pack("<III", GLB_MAGIC, GLB_VERSION, 12 + len(body)) + body


def write_gltf(motion: Motion, out, *, embed: bool, mesh: bool) -> None:
    """Write ``motion`` to ``out`` (motionconv's Output): .glb, or .gltf with a .bin beside
    it unless ``embed`` (the registry has checked the extension)."""
    path, target = out.path, out.target
    suffix = target.suffix.lower()
    if motion.frame_count == 0:
        warn("the motion has no frames; writing the skeleton without an animation", target)
    doc, blob = build_document(motion, mesh=mesh)
    if suffix == ".glb":
        Path(path).write_bytes(glb_bytes(doc, blob))
        return
    if embed or not blob:
        if blob:
            doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(
                blob
            ).decode("ascii")
        Path(path).write_bytes(orjson.dumps(doc, option=orjson.OPT_INDENT_2))
        return
    bin_name = target.with_suffix(".bin").name
    doc["buffers"][0]["uri"] = bin_name
    out.sidecar(bin_name).write_bytes(blob)  # renamed beside the .gltf with it
    Path(path).write_bytes(orjson.dumps(doc, option=orjson.OPT_INDENT_2))
