"""A capture put on a character that lives in an FBX file (Mixamo's names, namespace and
all, with its skinned mesh), written as FBX: the character's bones, the capture's motion,
as our reader and three.js play it."""

from __future__ import annotations

import numpy as np

import motionconv
from motionconv.commands.main import main

from ...support import (
    EXAMPLE,
    MIXAMO_NAMED,
    bone_angles,
    played_bone_angles,
    read,
    threejs_positions,
)


def character(tmp_path):
    """The MIT-licensed Mixamo-named rig as a Mixamo download names it (``mixamorig:``),
    saved as an FBX character with its mesh."""
    import motionconv

    rig = read(MIXAMO_NAMED)
    names = tuple("mixamorig:" + n for n in rig.skeleton.names)
    meta = {
        k: {"mixamorig:" + n: v for n, v in value.items()} if isinstance(value, dict) else value
        for k, value in rig.meta.items()
    }
    path = tmp_path / "character.fbx"
    motionconv.write(rig.replace(skeleton=rig.skeleton.replace(names=names), meta=meta), path)
    return path


def test_retarget_a_capture_onto_an_fbx_character(tmp_path, capsys):
    rig_file, out = character(tmp_path), tmp_path / "take.fbx"
    assert main(["retarget", str(EXAMPLE), str(rig_file), str(out), "--no-ik"]) == 0  # bones alone
    assert "retarget: 19 of 21 roles mapped" in capsys.readouterr().err
    # the command grounds the capture first (--ground auto), then sets the bones' directions
    take, rig, source = read(out), read(rig_file), motionconv.ground(read(EXAMPLE))[0]
    assert take.skeleton.names == rig.skeleton.names
    assert take.frame_count == source.frame_count and take.fps == source.fps
    assert max(bone_angles(source, take).values()) < 2.0
    names, played, _ = threejs_positions(out, take.fps)
    # three.js drops the namespace's colon from node names (it cannot bind tracks to it)
    by_plain = {n.replace(":", ""): n for n in rig.skeleton.names}
    angles = played_bone_angles(source, rig.skeleton, [by_plain[n] for n in names], played)
    assert len(angles) >= 11 and max(angles.values()) < 2.0, angles
    assert np.isfinite(played).all()
