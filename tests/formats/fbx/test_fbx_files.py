"""Real FBX files no one here wrote (Maya 7.5 and 7.7 binary, Maya HumanIK ASCII, Blender
2.79 and 5.0.1): every bone, the right frame count, the size the file declares, and the
same motion as three.js's FBXLoader plays and as the BVH Blender exported from."""

from __future__ import annotations

import json

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv.commands.main import main

from ...support import CORPUS, ROOT, read, threejs_positions, world_positions

FBX = ROOT / "tests" / "data" / "fbx"
KENNEY = FBX / "maya_kenney_character_7700_binary.fbx"
MAYA = FBX / "maya_character_7500_binary.fbx"
HUMAN_IK = FBX / "maya_human_ik_7400_ascii.fbx"
BLENDER_279 = FBX / "blender_279_bone_radius_7400_binary.fbx"
WALK = FBX / "walk01_blender500.fbx"


# file, LimbNode bones in it (counted in the file by hand), frames, height in metres
# (PROVENANCE and the issue: what Blender shows), version
FILES = [
    (KENNEY, 58, 17, 3.8, 7700),
    (MAYA, 62, 1, 1.6, 7500),
    (HUMAN_IK, 62, 1, None, 7400),
    (BLENDER_279, 5, 1, None, 7400),
    (WALK, 19, 101, 1.57, 7400),
]


@pytest.mark.parametrize("path, bones, frames, height, version", FILES, ids=lambda v: str(v))
def test_real_files_read_with_every_bone_and_frame(path, bones, frames, height, version):
    motion = read(path)
    assert motion.meta["fbx:version"] == version
    assert motion.frame_count == frames
    text = path.read_bytes()
    names = motion.skeleton.names
    limbs = [n for n in names if n.encode() in text]
    assert len(limbs) == len(names) and bones <= len(names) <= bones + 2  # + the Null above
    if height is not None:  # within 10%: not a unit off (x100, x0.01, x2.54)
        assert ops.standing_height(motion.skeleton) == pytest.approx(height, rel=0.1)


@pytest.mark.parametrize("path", [KENNEY, WALK], ids=lambda p: p.name)
def test_the_takes_play_as_threejs_plays_them(path):
    motion = read(path)
    names, played, _ = threejs_positions(path, motion.fps)
    played = played * motion.meta["fbx:unit_scale_factor"] / 100  # three.js: file units
    ours = world_positions(motion)[:, [motion.skeleton.index(n) for n in names]]
    assert len(played) == motion.frame_count
    height = ops.standing_height(motion.skeleton)
    assert np.abs(played - ours).max() <= 1e-3 * height


def test_blenders_export_holds_the_motion_of_the_bvh_it_came_from():
    bvh, fbx = read(CORPUS / "bvh-toolbox" / "walk01.bvh"), read(WALK)
    assert fbx.frame_count == bvh.frame_count and fbx.fps == bvh.fps
    order = [fbx.skeleton.index(n) for n in bvh.skeleton.names]
    # Blender simplifies the keys it bakes: within 5 mm of the BVH's joints
    assert np.abs(world_positions(fbx)[:, order] - world_positions(bvh)).max() < 0.005


def test_a_take_on_a_control_rig_gives_the_rest_pose_and_says_what_was_not_read():
    with pytest.warns(motionconv.MotionConvWarning, match="Character1_Ctrl_.*not read"):
        motion = motionconv.read(HUMAN_IK)
    assert motion.frame_count == 1 and motion.meta["fbx:encoding"] == "ascii"
    assert "Character1_Hips" in motion.skeleton.names


def test_info_lists_the_takes_and_a_take_is_chosen_by_name_or_index(capsys, tmp_path):
    assert main(["info", str(KENNEY), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["meta"]["fbx:takes"] == ["Take 001"] and data["frames"] == 17
    assert read(KENNEY, take="Take 001").frame_count == read(KENNEY, take="0").frame_count == 17
    assert main(["info", str(KENNEY), "-r", "take=Run"]) == 1
    assert "no take 'Run'; the takes are: 0: 'Take 001'" in capsys.readouterr().err


def test_real_files_convert_with_plain_convert(tmp_path, capsys):
    for path in (KENNEY, MAYA, WALK, HUMAN_IK, BLENDER_279):
        out = tmp_path / (path.stem + ".bvh")
        assert main(["convert", str(path), str(out)]) == 0, capsys.readouterr().err
        back = read(out)
        assert back.frame_count == read(path).frame_count


def test_maya_pre_rotations_and_pivots_are_composed(tmp_path):
    # The Maya rig's joints carry their orientation in PreRotation (RotationActive on):
    # every joint stays at its bind-pose position when the Lcl pose is the bind pose.
    motion = read(MAYA)
    _, rest = ops.rest_world(motion.skeleton)
    posed = world_positions(motion)[0]
    assert np.abs(posed - rest).max() < 1e-3 * ops.standing_height(motion.skeleton)
