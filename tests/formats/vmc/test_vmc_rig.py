"""Issue 30: ``play --rig avatar.vrm`` sends the avatar's own bones and rest. A VRM 0.x
avatar (a glTF with the VRM extension's humanoid bones; its bones with rest rotations of
their own and other proportions than the source's) is made here; the Mixamo-named walk is
played onto it and recorded, and every bone comes back where our forward kinematics of the
retarget onto the avatar puts it."""

from __future__ import annotations

import numpy as np

import motionconv
from motionconv import Motion, Skeleton, ops

from ...support import MIXAMO_NAMED, read, require_module
from .loopback import RecordCommand, humanoid_world
from .test_vmc_independent import BONES, FIGURE

require_module("pythonosc")
pygltflib = require_module("pygltflib")

from motionconv_vmc.performance import on_humanoid, perform  # noqa: E402


def avatar(path) -> None:
    """A VRM 0.x avatar at ``path``: FIGURE's bones (Unity's names, mirrored into glTF's
    axes), each with a rest rotation of its own, and the humanoid bones declared."""
    rng = np.random.default_rng(5)
    offsets = np.array([FIGURE[b] for b in BONES]) * [-1.0, 1.0, 1.0] * 1.1
    parents = np.array([-1 if b == "Hips" else BONES.index(_up(b)) for b in BONES])
    turns = rng.normal(scale=0.3, size=(len(BONES), 3))
    half = np.linalg.norm(turns, axis=1, keepdims=True) / 2
    rest = np.concatenate([np.sin(half) * turns / (2 * half), np.cos(half)], axis=1)
    skeleton = Skeleton(
        names=tuple(BONES), parents=parents, rest_translations=offsets, rest_rotations=rest
    )
    pose = Motion(
        skeleton=skeleton,
        fps=30.0,
        rotations=rest[None],
        translations=offsets[None],
        meta={"units": "m"},
    )
    glb = path.with_suffix(".glb")
    motionconv.write(pose, glb, mesh=False)
    gltf = pygltflib.GLTF2().load(str(glb))
    nodes = {n.name: k for k, n in enumerate(gltf.nodes)}
    bones = [{"bone": b[0].lower() + b[1:], "node": nodes[b]} for b in BONES]
    gltf.extensions = {**(gltf.extensions or {}), "VRM": {"humanoid": {"humanBones": bones}}}
    gltf.extensionsUsed = sorted({*(gltf.extensionsUsed or []), "VRM"})
    gltf.save_binary(str(path))


def _up(bone: str) -> str:
    from .loopback import unity_parent

    return unity_parent(bone, BONES)


def test_played_onto_a_vrm_avatar_every_bone_comes_back_where_the_avatar_holds_it(tmp_path, capsys):
    from motionconv.commands.main import main

    vrm = tmp_path / "avatar.vrm"
    avatar(vrm)
    rig = read(vrm)
    assert set(rig.meta["humanoid:bones"]) >= {"hips", "upperChest", "leftIndexProximal"}
    take = tmp_path / "walk.bvh"
    walk = read(MIXAMO_NAMED)
    motionconv.write(
        walk.replace(rotations=walk.rotations[:24], translations=walk.translations[:24]), take
    )
    out = tmp_path / "recorded.glb"
    command = RecordCommand(out)
    with command as url:
        assert main(["play", str(take), url, "--rig", str(vrm)]) == 0
    assert command.code == 0, capsys.readouterr().err
    recorded = read(out)
    humanoid = on_humanoid(read(take), rig)
    sent = perform(humanoid)
    assert sorted(recorded.skeleton.names) == sorted(sent.bones) == sorted(BONES)
    names, ours = humanoid_world(humanoid)
    _, theirs = humanoid_world(recorded, names)
    assert recorded.frame_count == 24
    assert np.abs(theirs - ours).max() < 1e-5 * ops.skeleton_height(humanoid.skeleton)
    # the avatar's own rest: the hips' local rotation sent is the avatar's, not the identity
    assert not np.allclose(sent.rotations[0, 1], [0, 0, 0, 1], atol=1e-3)
