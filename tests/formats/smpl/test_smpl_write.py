"""Issue 36: research motion out. CMU 01_01 and the ARKit example written as HumanML3D
joints ((F, 22, 3), 20 fps, Y up, floor at y = 0, first pelvis at the origin facing +Z)
and as an AMASS SMPL-H ``.npz`` whose poses, put through a forward kinematics written
here, point every matched bone within 2 degrees of the source's."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv.body.roles import match_roles

from ...support import (
    CMU,
    EXAMPLE,
    MIXAMO_SHARED,
    ROOT,
    corpus_file,
    first_frames,
    read,
    world_positions,
)
from .test_smpl import Z_TO_Y, axis_angle_matrices

SOURCES = {"cmu": lambda: first_frames(read(CMU), 600), "arkit example": lambda: read(EXAMPLE)}
# Bones by the roles at their two ends, in the SMPL joints that carry them.
BONES = {
    ("leftUpperLeg", "leftLowerLeg"): ("L_Hip", "L_Knee"),
    ("leftLowerLeg", "leftFoot"): ("L_Knee", "L_Ankle"),
    ("rightUpperLeg", "rightLowerLeg"): ("R_Hip", "R_Knee"),
    ("rightLowerLeg", "rightFoot"): ("R_Knee", "R_Ankle"),
    ("leftUpperArm", "leftLowerArm"): ("L_Shoulder", "L_Elbow"),
    ("leftLowerArm", "leftHand"): ("L_Elbow", "L_Wrist"),
    ("rightUpperArm", "rightLowerArm"): ("R_Shoulder", "R_Elbow"),
    ("rightLowerArm", "rightHand"): ("R_Elbow", "R_Wrist"),
}
# SMPL's 22 body joints and their parents, and the neutral offsets (EDGE's table),
# written out here for a forward kinematics of our own
NAMES = (
    "Pelvis L_Hip R_Hip Spine1 L_Knee R_Knee Spine2 L_Ankle R_Ankle Spine3 L_Foot R_Foot Neck "
    "L_Collar R_Collar Head L_Shoulder R_Shoulder L_Elbow R_Elbow L_Wrist R_Wrist"
).split()
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]


def directions(points: np.ndarray, a: int, b: int) -> np.ndarray:
    d = points[:, b] - points[:, a]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def degrees(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.sum(u * v, axis=-1), -1.0, 1.0)))


def source_bones(source: motionconv.Motion, fps: float | None) -> dict:
    """Each matched bone's world direction in the source, at ``fps``."""
    if fps is not None:
        source = ops.resample(source, fps)
    roles = match_roles(source.skeleton).roles
    pos = world_positions(source)
    return {k: directions(pos, roles[k[0]], roles[k[1]]) for k in BONES}


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_joints_write_is_humanml3d_shaped_and_keeps_the_bones(tmp_path, name):
    source = SOURCES[name]()
    out = tmp_path / "take.npy"
    motionconv.write(source, out)
    joints = np.load(out, allow_pickle=False)  # our own file: no pickle in it
    frames = int(np.floor(source.duration * 20 + 1e-9)) + 1
    assert joints.shape == (frames, 22, 3) and joints.dtype == np.float32
    assert abs(joints[..., 1].min()) < 1e-6  # the floor at y = 0
    # in metres: the neutral body stands 1.4-2.0 m tall, its pelvis 0.8-1.1 m up
    assert 1.4 < np.median(np.ptp(joints[..., 1], axis=1)) < 2.0
    assert 0.8 < np.median(joints[:, 0, 1]) < 1.1
    assert np.abs(joints[0, 0, [0, 2]]).max() < 1e-6  # first pelvis at x = z = 0
    first = joints[0]
    across = (first[2] - first[1]) + (first[17] - first[16])  # right less left
    forward = np.cross([0.0, 1.0, 0.0], across)
    assert degrees(forward / np.linalg.norm(forward), np.array([0.0, 0.0, 1.0])) < 1.0
    # bone directions: the source's, turned as the first frame was turned to face +Z
    theirs = source_bones(source, 20.0)
    head = NAMES.index("Head")
    assert (joints[:, head, 1] > joints[:, 0, 1]).all()  # Y up
    turn = _yaw_between(theirs, joints)
    for key, (a, b) in BONES.items():
        ours = directions(joints.astype(np.float64), NAMES.index(a), NAMES.index(b))
        assert np.percentile(degrees(ours, theirs[key] @ turn.T), 99) < 2.0, key


def _yaw_between(theirs: dict, joints: np.ndarray) -> np.ndarray:
    """The turn about +Y that takes the source's first-frame thigh-and-arm directions onto
    the written ones (one fit over all bones of frame 0)."""
    ours = np.stack(
        [
            directions(joints.astype(np.float64), NAMES.index(a), NAMES.index(b))[0]
            for a, b in BONES.values()
        ]
    )
    src = np.stack([theirs[k][0] for k in BONES])
    angle = np.arctan2(
        np.sum(src[:, 2] * ours[:, 0] - src[:, 0] * ours[:, 2]),
        np.sum(src[:, 0] * ours[:, 0] + src[:, 2] * ours[:, 2]),
    )
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def smpl_forward_kinematics(poses: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """(F, 22, 3) joints of SMPL-H poses (F, 156) and trans, with the neutral offsets: the
    body model's own kinematics (rest frames on the world axes), Z up as the file is."""
    from motionconv_smpl.skeletons import BODY_OFFSETS, PELVIS_REST

    frames = len(poses)
    m = axis_angle_matrices(poses.reshape(frames, -1, 3)[:, :22])
    world_r = [m[:, 0]]
    world_p = [np.asarray(PELVIS_REST) + trans]
    for j in range(1, 22):
        p = PARENTS[j]
        world_p.append(world_p[p] + np.einsum("fij,j->fi", world_r[p], BODY_OFFSETS[j]))
        world_r.append(world_r[p] @ m[:, j])
    return np.stack(world_p, axis=1)


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_smpl_write_is_amass_shaped_and_its_poses_keep_the_bones(tmp_path, name):
    source = SOURCES[name]()
    out = tmp_path / "take.npz"
    motionconv.write(source, out)
    with np.load(out, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    frames = source.frame_count
    assert data["poses"].shape == (frames, 156) and data["trans"].shape == (frames, 3)
    assert str(data["gender"]) == "neutral" and str(data["surface_model_type"]) == "smplh"
    assert float(data["mocap_framerate"]) == pytest.approx(source.fps)
    assert (data["betas"] == 0).all()
    joints_z = smpl_forward_kinematics(data["poses"], data["trans"])
    assert (joints_z[:, NAMES.index("Head"), 2] > joints_z[:, 0, 2]).all()  # Z up
    # in metres: the pelvis 0.8-1.1 m above the feet, as the neutral body stands
    feet = joints_z[:, [NAMES.index("L_Ankle"), NAMES.index("R_Ankle")], 2].min(axis=1)
    assert 0.7 < np.median(joints_z[:, 0, 2] - feet) < 1.1
    joints = joints_z @ Z_TO_Y.T
    theirs = source_bones(source, None)
    for key, (a, b) in BONES.items():
        ours = directions(joints, NAMES.index(a), NAMES.index(b))
        assert np.percentile(degrees(ours, theirs[key]), 99) < 2.0, key


RIGS = {
    "mixamo": lambda: read(corpus_file(MIXAMO_SHARED)).skeleton,
    "kenney fbx (mixamo names)": lambda: (
        read(ROOT / "tests" / "data" / "fbx" / "maya_kenney_character_7700_binary.fbx").skeleton
    ),
}


@pytest.mark.parametrize("rig_name", sorted(RIGS))
def test_an_amass_take_retargets_onto_a_mixamo_character(tmp_path, rig_name):
    """CMU 01_01 as an AMASS file (our smpl write), read back and put on the Mixamo
    character: every role chord within 2 degrees of the AMASS take's by bone directions,
    and with the planted-foot IK its planted feet stand on the floor."""
    from ...support import LEG_CHORDS, chord_angles, feet, floor_of, plants

    amass = tmp_path / "cmu.npz"
    motionconv.write(first_frames(read(CMU), 1200), amass)
    source = read(amass)
    rig = RIGS[rig_name]()
    angles = chord_angles(source, motionconv.retarget(source, rig, ik=False))
    assert len(angles) >= 10 and max(a.max() for a in angles.values()) < 2.0
    planted = motionconv.retarget(source, rig)
    legs = [a for k, a in chord_angles(source, planted).items() if k.split("->")[0] in LEG_CHORDS]
    assert len(legs) == 4 and max(a.max() for a in legs) < 15.0

    # where the AMASS take's foot is planted, the character's foot is on its floor
    floor = floor_of(planted)
    lows = np.concatenate(
        [
            feet(planted)[side]["lowest"][run] - floor
            for side in ("left", "right")
            for run in plants(source, side)
        ]
    )
    assert len(lows) > 100 and np.median(np.abs(lows)) < 0.01


def test_the_line_after_a_write_says_what_was_written(tmp_path, capsys):
    """A research write retargets onto its own skeleton: the report and the last line
    describe that (22 joints; 240 frames at 120 fps are 1.99 s, 40 frames at 20 fps), not
    the source (31 joints at 120 fps)."""
    from motionconv.commands.main import main

    source = tmp_path / "cmu.bvh"
    motionconv.write(first_frames(read(CMU), 240), source)
    assert main(["convert", str(source), str(tmp_path / "take.npy")]) == 0
    said = capsys.readouterr().err.strip().splitlines()
    assert said[-1].endswith("22 joints, 40 frames at 20 fps"), said
    assert any("target names: SMPL" in line for line in said)
