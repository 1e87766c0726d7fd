"""Write the neutral model as a skinned, animated glTF 2.0 asset (.glb or .gltf).

Joints are nodes with translation / rotation (never ``matrix``, which cannot be
animated); a skin carries inverse bind matrices from the rest pose; one animation has
LINEAR samplers keyed at exactly k / fps from 0. A rigidly skinned bone mesh sits at the
scene root (Blender builds an armature only when a skin and a mesh are present). The
document model is pygltflib's; every buffer is assembled with numpy.
"""

from __future__ import annotations

import base64
import os
from pathlib import Path

import numpy as np

from motionconv import ops
from motionconv import rotations as rot
from motionconv.errors import WriteError, warn
from motionconv.model import Motion

FLOAT, USHORT, UINT = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
_TYPES = {1: "SCALAR", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
MOVE_TOLERANCE = 1e-7  # metres: translation channels only where a joint really moves


class _Buffer:
    """One binary buffer built from numpy arrays, with a buffer view and accessor each."""

    def __init__(self, gltf) -> None:
        self.gltf = gltf
        self.chunks: list[bytes] = []
        self.size = 0

    def add(self, data: np.ndarray, component: int, count_type: int, *, target: int | None = None,
            minmax: bool = False) -> int:
        import pygltflib as g

        raw = np.ascontiguousarray(data).tobytes()
        pad = (-self.size) % 4
        if pad:
            self.chunks.append(b"\x00" * pad)
            self.size += pad
        view = g.BufferView(buffer=0, byteOffset=self.size, byteLength=len(raw), target=target)
        self.chunks.append(raw)
        self.size += len(raw)
        self.gltf.bufferViews.append(view)
        flat = data.reshape(len(data), -1)
        accessor = g.Accessor(bufferView=len(self.gltf.bufferViews) - 1, componentType=component,
                              count=len(data), type=_TYPES[flat.shape[1]])
        if minmax:
            accessor.min = [float(v) for v in flat.min(axis=0)]
            accessor.max = [float(v) for v in flat.max(axis=0)]
            if component != FLOAT:
                accessor.min = [int(v) for v in accessor.min]
                accessor.max = [int(v) for v in accessor.max]
        self.gltf.accessors.append(accessor)
        return len(self.gltf.accessors) - 1

    def blob(self) -> bytes:
        data = b"".join(self.chunks)
        return data + b"\x00" * ((-len(data)) % 4)


def build_document(motion: Motion, *, mesh: bool):
    """A pygltflib document and its binary buffer for ``motion``."""
    import pygltflib as g

    sk = motion.skeleton
    frames = motion.frame_count
    gltf = g.GLTF2(asset=g.Asset(version="2.0", generator="motionconv"))
    buf = _Buffer(gltf)
    count = sk.joint_count
    children: list[list[int]] = [[] for _ in range(count)]
    for j, p in enumerate(sk.parents):
        if p >= 0:
            children[int(p)].append(j)
    for j in range(count):
        node = g.Node(name=sk.names[j],
                      translation=[float(v) for v in sk.rest_translations[j]],
                      rotation=[float(v) for v in rot.normalize(sk.rest_rotations[j])])
        if children[j]:
            node.children = children[j]
        gltf.nodes.append(node)
    scene_nodes = list(sk.roots)

    if frames:
        times = (np.arange(frames, dtype=np.float64) / motion.fps).astype(np.float32)
        time_acc = buf.add(times, FLOAT, 1, minmax=True)
        animation = g.Animation(name="motion", channels=[], samplers=[])
        rotations = rot.make_quaternions_continuous(rot.normalize(motion.rotations))
        moves = ops.translation_deviation(motion) > MOVE_TOLERANCE
        scales = motion.scales
        scaled = scales is not None and np.abs(scales - scales[:1]).max(initial=0.0) > 1e-9
        for j in range(count):
            tracks = [("rotation", rotations[:, j].astype(np.float32))]
            if moves[j]:
                tracks.append(("translation", motion.translations[:, j].astype(np.float32)))
            if scaled:
                tracks.append(("scale", scales[:, j].astype(np.float32)))
            for path, values in tracks:
                out = buf.add(values, FLOAT, values.shape[1])
                animation.samplers.append(g.AnimationSampler(input=time_acc, output=out,
                                                             interpolation="LINEAR"))
                animation.channels.append(g.AnimationChannel(
                    sampler=len(animation.samplers) - 1,
                    target=g.AnimationChannelTarget(node=j, path=path)))
        gltf.animations.append(animation)

    if mesh:
        _add_skinned_mesh(gltf, buf, motion)
        scene_nodes.append(len(gltf.nodes) - 1)
    gltf.scenes.append(g.Scene(nodes=scene_nodes))
    gltf.scene = 0
    gltf.extras = {"motionconv": {"fps": float(motion.fps), "frames": frames}}
    gltf.buffers.append(g.Buffer(byteLength=0))
    blob = buf.blob()
    gltf.buffers[0].byteLength = len(blob)
    return gltf, blob


def _add_skinned_mesh(gltf, buf: _Buffer, motion: Motion) -> None:
    import pygltflib as g

    from motionconv.bones import bone_mesh

    sk = motion.skeleton
    vertices, faces, owners = bone_mesh(sk)
    rest_r, rest_p = ops.rest_world(sk)
    inverse = np.linalg.inv(rot.transform_matrices(rest_r, rest_p))
    inverse_bind = np.swapaxes(inverse, -1, -2).reshape(-1, 16)  # column-major
    ibm = buf.add(inverse_bind.astype(np.float32), FLOAT, 16)
    gltf.skins.append(g.Skin(name="skeleton", joints=list(range(sk.joint_count)),
                             inverseBindMatrices=ibm, skeleton=sk.roots[0]
                             if len(sk.roots) == 1 else None))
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
    gltf.materials.append(g.Material(name="bones", pbrMetallicRoughness=g.PbrMetallicRoughness(
        baseColorFactor=[0.8, 0.55, 0.2, 1.0], metallicFactor=0.0, roughnessFactor=0.8)))
    gltf.meshes.append(g.Mesh(name="bones", primitives=[g.Primitive(
        attributes=g.Attributes(POSITION=position, JOINTS_0=joints_acc, WEIGHTS_0=weights_acc),
        indices=index_acc, material=0)]))
    gltf.nodes.append(g.Node(name="bones", mesh=0, skin=0))


def write_gltf(motion: Motion, path: Path, *, target: Path | None = None, embed: bool = False,
               mesh: bool = True) -> None:
    """Write ``motion`` to ``path`` (.glb, or .gltf with a .bin beside it unless embed)."""
    path = Path(path)
    target = Path(target) if target is not None else path
    suffix = target.suffix.lower()
    if suffix not in (".glb", ".gltf"):
        raise WriteError(target, "glTF output must end in .glb or .gltf")
    if motion.frame_count == 0:
        warn("the motion has no frames; writing the skeleton without an animation", target)
    gltf, blob = build_document(motion, mesh=mesh)
    if suffix == ".glb":
        gltf.set_binary_blob(blob)
        gltf.save_binary(str(path))
        return
    if embed:
        gltf.buffers[0].uri = "data:application/octet-stream;base64," + \
            base64.b64encode(blob).decode("ascii")
        gltf.save_json(str(path))
        return
    bin_path = target.with_suffix(".bin")
    gltf.buffers[0].uri = bin_path.name
    tmp_bin = bin_path.with_name(f".{bin_path.name}.{os.getpid()}.tmp")
    try:
        tmp_bin.write_bytes(blob)
        gltf.save_json(str(path))
        os.replace(tmp_bin, bin_path)
    finally:
        if tmp_bin.exists():
            tmp_bin.unlink()
