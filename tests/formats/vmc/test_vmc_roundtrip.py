"""Issue 30: ``play`` into ``record`` on loopback gives the take back. The Mixamo BVH
(the repository's Mixamo-named walk, and the shared corpus's Mixamo rig when present) and
the ARKit example are put on their humanoids, sent at 30, 60 and 120 fps, recorded, and
every humanoid joint comes back within 1e-5 of the figure's height of where our forward
kinematics puts the humanoid, with the source's frame count and times."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops

from ...support import EXAMPLE, MIXAMO_NAMED, MIXAMO_SHARED, corpus_file, read, require_module
from .loopback import Listening, RecordCommand, humanoid_world

require_module("pythonosc")

from motionconv_vmc.performance import on_humanoid, perform  # noqa: E402
from motionconv_vmc.player import play  # noqa: E402
from motionconv_vmc.recorder import to_motion  # noqa: E402

SECONDS = 1.5  # of each take, so that a dozen real-time plays stay short


def source(name: str) -> motionconv.Motion:
    path = {"mixamo": None, "mixamo-names": MIXAMO_NAMED, "arkit": EXAMPLE}[name]
    motion = read(corpus_file(MIXAMO_SHARED) if path is None else path)
    return motion


def first_seconds(motion: motionconv.Motion, fps: float) -> motionconv.Motion:
    """The take resampled to ``fps``, its first SECONDS."""
    on = ops.resample(motion, fps)
    count = int(round(SECONDS * fps)) + 1
    valid = None if on.valid is None else on.valid[:count]
    return on.replace(
        rotations=on.rotations[:count],
        translations=on.translations[:count],
        times=None,
        valid=valid,
    )


# HumanBodyBones by the source's own joint names, written out here from Mixamo's and
# ARKit's naming (the ARKit spine, whose seven joints carry three humanoid bones, is left
# out: which carries which is the humanoid table's choice).
MIXAMO_JOINT = {
    "Hips": "Hips",
    "Spine": "Spine",
    "Chest": "Spine1",
    "UpperChest": "Spine2",
    "Neck": "Neck",
    "Head": "Head",
}
ARKIT_JOINT = {"Hips": "hips_joint", "Head": "head_joint"}
for _side, _s in (("Left", "left"), ("Right", "right")):
    MIXAMO_JOINT.update(
        {
            f"{_side}Shoulder": f"{_side}Shoulder",
            f"{_side}UpperArm": f"{_side}Arm",
            f"{_side}LowerArm": f"{_side}ForeArm",
            f"{_side}Hand": f"{_side}Hand",
            f"{_side}UpperLeg": f"{_side}UpLeg",
            f"{_side}LowerLeg": f"{_side}Leg",
            f"{_side}Foot": f"{_side}Foot",
            f"{_side}Toes": f"{_side}ToeBase",
        }
    )
    for _finger, _theirs in (
        ("Thumb", "Thumb"),
        ("Index", "Index"),
        ("Middle", "Middle"),
        ("Ring", "Ring"),
        ("Little", "Pinky"),
    ):
        for _k, _part in enumerate(("Proximal", "Intermediate", "Distal"), start=1):
            MIXAMO_JOINT[f"{_side}{_finger}{_part}"] = f"{_side}Hand{_theirs}{_k}"
    ARKIT_JOINT.update(
        {
            f"{_side}UpperArm": f"{_s}_arm_joint",
            f"{_side}LowerArm": f"{_s}_forearm_joint",
            f"{_side}Hand": f"{_s}_hand_joint",
            f"{_side}UpperLeg": f"{_s}_upLeg_joint",
            f"{_side}LowerLeg": f"{_s}_leg_joint",
            f"{_side}Foot": f"{_s}_foot_joint",
            f"{_side}Toes": f"{_s}_toes_joint",
        }
    )


def source_world(motion: motionconv.Motion, bones) -> tuple[list[str], np.ndarray]:
    """The bones of ``bones`` the source has by the tables above, and (F, B, 3) the world
    positions (metres) of the source's joints for them."""
    own = {n.split(":")[-1]: j for j, n in enumerate(motion.skeleton.names)}
    names = [b for b in bones if (MIXAMO_JOINT.get(b) in own or ARKIT_JOINT.get(b) in own)]
    joints = [own.get(MIXAMO_JOINT.get(b), own.get(ARKIT_JOINT.get(b))) for b in names]
    return names, world_metres(motion)[:, joints]


def world_metres(motion: motionconv.Motion) -> np.ndarray:
    """World positions (F, J, 3): the model is in metres, whatever its file's unit."""
    return ops.forward_kinematics(motion)[0]


@pytest.mark.parametrize("fps", [30.0, 60.0, 120.0])
@pytest.mark.parametrize("name", ["mixamo", "mixamo-names", "arkit"])
def test_a_take_played_and_recorded_comes_back(name, fps):
    take = first_seconds(source(name), fps)
    humanoid = on_humanoid(take)
    sent = perform(humanoid)
    with Listening() as listening:
        report = play(sent, listening.address)
    assert report.frames == take.frame_count
    recording = listening.recording
    assert recording.frame_count == take.frame_count, recording.skipped()
    assert not recording.skipped()
    back = to_motion(recording, listening.address)
    assert back.fps == fps and back.frame_count == take.frame_count
    assert np.allclose(back.frame_times(), take.frame_times(), atol=1e-6)
    # every humanoid bone, by name, where our forward kinematics puts the humanoid
    assert back.skeleton.names == sent.bones
    roles = motionconv.plugin_api.humanoid_roles(humanoid.skeleton, humanoid.meta)
    ours = world_metres(humanoid)[:, list(roles.values())]
    height = ops.skeleton_height(humanoid.skeleton)
    assert np.abs(world_metres(back) - ours).max() < 1e-5 * height
    # and where the source's own joints are: the humanoid is the source's, as it is
    names, theirs = source_world(take, back.skeleton.names)
    got = world_metres(back)[:, [back.skeleton.index(n) for n in names]]
    assert len(names) >= 12
    assert np.abs(got - theirs).max() < 1e-4 * height
    if name.startswith("mixamo"):
        # fingers, toes and eyes travel too where the rig has them: every bone of
        # test_freebvh but its head top; walk01's 19 joints are all humanoid bones
        assert len(sent.bones) == {"mixamo": 54, "mixamo-names": 19}[name]


def test_the_command_line_records_what_it_plays(tmp_path, capsys):
    """``motionconv play`` into ``motionconv record``: the BVH written has the humanoid's
    frames, bones and positions."""
    from motionconv.commands.main import main

    out, take = tmp_path / "recorded.bvh", tmp_path / "take.bvh"
    motionconv.write(first_seconds(read(MIXAMO_NAMED), 30.0), take)
    command = RecordCommand(out)
    with command as url:
        assert main(["play", str(take), url]) == 0
    assert command.code == 0
    said = capsys.readouterr().err
    assert "listening" in said and "frames received" in said and "sent 46 frames" in said
    recorded = read(out)
    assert recorded.frame_count == 46 and recorded.fps == 30.0
    humanoid = on_humanoid(read(take))
    names, ours = humanoid_world(humanoid)
    _, theirs = humanoid_world(recorded, names)
    assert np.abs(theirs - ours).max() < 1e-4  # BVH text keeps 6 decimals
    # the source's own joints, at the receiver: no IK moved the feet (issue 35)
    source = read(take)
    names, truth = source_world(source, names)
    _, shown = humanoid_world(recorded, names)
    height = ops.skeleton_height(source.skeleton)
    assert len(names) == 19 and np.abs(shown - truth).max() < 1e-4 * height
    # VMC sends no end sites, and the BVH invents none: the figure is no taller than sent
    assert ops.skeleton_height(recorded.skeleton) <= ops.skeleton_height(humanoid.skeleton) + 1e-9
