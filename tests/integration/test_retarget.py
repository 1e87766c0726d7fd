"""Retargeting: the source's motion on the target's skeleton.

Synthetic truth first (a copy of the source's own skeleton, with other joint frames and
another rest pose, must give back the very same positions; a scaled copy, the positions
scaled), then real rigs: ARKit captures and corpus BVH onto a Mixamo rig, where every
bone of the role chains must point where the source's points, bones keep the target's
lengths and the feet meet the floor where the source's do.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import motionconv
from motionconv import ops, retarget
from motionconv.body.roles import match_roles

from ..support import (
    CMU,
    CORPUS,
    EXAMPLE,
    MIXAMO_NAMED,
    MIXAMO_SHARED,
    below_hips,
    bone_angles,
    corpus_file,
    first_frames,
    on_skeleton,
    read,
    reshaped,
    reshaped_with_turns,
    rest_pose,
    subtree,
)

# ---- synthetic truth ---------------------------------------------------------------


def sources() -> list[tuple[str, motionconv.Motion]]:
    return [
        ("arkit-capture", read(EXAMPLE, joints="all")),
        ("cmu", first_frames(read(CMU), 400)),
        ("makehuman", read(CORPUS / "makehuman" / "walk1.bvh")),
    ]


@pytest.mark.parametrize("name,motion", sources(), ids=lambda v: v if isinstance(v, str) else "")
def test_copy_with_other_joint_frames_and_an_a_pose_gives_back_the_positions(name, motion):
    """T-pose source onto its own skeleton in an A-pose with random joint frames: every
    joint at and under the hips is where it was, every frame (hip scaling 1)."""
    target = reshaped(motion.skeleton, seed=1, arms_down=40.0)
    arm = match_roles(target).roles["leftLowerArm"]
    assert ops.rest_world(target)[1][arm, 1] < ops.rest_world(motion.skeleton)[1][arm, 1] - 0.05
    out = retarget(motion, target, ik=False)
    assert out.skeleton is target
    keep = below_hips(motion.skeleton)
    want = ops.forward_kinematics(motion)[0][:, keep]
    got = ops.forward_kinematics(out)[0][:, keep]
    assert np.abs(got - want).max() < 1e-9


@pytest.mark.parametrize(
    "name,motion", sources()[:2], ids=lambda v: v if isinstance(v, str) else ""
)
def test_an_a_pose_source_onto_a_t_pose_copy(name, motion):
    """The other way round: the source rests in an A-pose with joint frames of its own
    (its motion unchanged in the world), the target in the original T-pose."""
    a_pose, turns = reshaped_with_turns(motion.skeleton, seed=2, arms_down=35.0)
    source = on_skeleton(motion, a_pose, turns)
    out = retarget(source, motion.skeleton, ik=False)
    keep = below_hips(motion.skeleton)
    want = ops.forward_kinematics(motion)[0][:, keep]
    assert np.abs(ops.forward_kinematics(out)[0][:, keep] - want).max() < 1e-9


@pytest.mark.parametrize("facing", [90.0, 180.0])
def test_a_rig_resting_the_other_way_round_moves_the_sources_way(facing):
    """A rig that rests facing +X (or -Z) is turned to face where the source faces: its
    walk goes where the source's goes."""
    motion = read(EXAMPLE, joints="all")
    target = reshaped(motion.skeleton, seed=6, arms_down=20.0, facing=facing)
    out = retarget(motion, target, ik=False)
    keep = below_hips(motion.skeleton)
    want = ops.forward_kinematics(motion)[0][:, keep]
    assert np.abs(ops.forward_kinematics(out)[0][:, keep] - want).max() < 1e-9


@pytest.mark.parametrize("factor", [2.0, 0.5])
def test_a_scaled_copy_gives_the_positions_scaled(factor):
    motion = read(EXAMPLE, joints="all")
    target = reshaped(motion.skeleton, seed=3, scale=factor)
    out = retarget(motion, target, ik=False)
    keep = below_hips(motion.skeleton)
    want = factor * ops.forward_kinematics(motion)[0][:, keep]
    assert np.abs(ops.forward_kinematics(out)[0][:, keep] - want).max() < 1e-9


def test_the_result_does_not_depend_on_the_sources_joint_frames():
    motion = first_frames(read(CMU), 300)
    rig = read(MIXAMO_NAMED).skeleton
    reframed, turns = reshaped_with_turns(motion.skeleton, seed=4)
    a = ops.forward_kinematics(retarget(motion, rig))[0]
    b = ops.forward_kinematics(retarget(on_skeleton(motion, reframed, turns), rig))[0]
    assert np.abs(a - b).max() < 1e-9


# ---- real rigs ---------------------------------------------------------------------


def rokoko_rig() -> motionconv.Skeleton:
    """A rig with Rokoko Studio's Newton names and its four spine joints, cut from the
    ARKit skeleton and given joint frames of its own (no Rokoko file is in the corpus)."""
    full = read(EXAMPLE, joints="all")
    newton = {
        "hips_joint": "Hips",
        "spine_1_joint": "Spine1",
        "spine_3_joint": "Spine2",
        "spine_5_joint": "Spine3",
        "spine_7_joint": "Spine4",
        "neck_1_joint": "Neck",
        "head_joint": "Head",
    }
    for side, Side in (("left", "Left"), ("right", "Right")):
        newton.update(
            {
                f"{side}_shoulder_1_joint": f"{Side}Shoulder",
                f"{side}_arm_joint": f"{Side}Arm",
                f"{side}_forearm_joint": f"{Side}ForeArm",
                f"{side}_hand_joint": f"{Side}Hand",
                f"{side}_upLeg_joint": f"{Side}Thigh",
                f"{side}_leg_joint": f"{Side}Shin",
                f"{side}_foot_joint": f"{Side}Foot",
                f"{side}_toes_joint": f"{Side}Toe",
            }
        )
    cut = ops.subset(full, list(newton)).skeleton
    renamed = cut.replace(names=tuple(newton[n] for n in cut.names))
    return reshaped(renamed, seed=5)


def mixamo_rigs() -> list[tuple[str, object]]:
    return [
        ("mixamo", lambda: read(corpus_file(MIXAMO_SHARED)).skeleton),
        ("mixamo-names", lambda: read(MIXAMO_NAMED).skeleton),
    ]


def real_sources() -> list[tuple[str, object]]:
    return [
        ("arkit-tracked", lambda: read(EXAMPLE)),
        ("arkit-all", lambda: read(EXAMPLE, joints="all")),
        ("cmu", lambda: first_frames(read(CMU), 1200)),
        ("mixamo", lambda: read(corpus_file(MIXAMO_SHARED))),
        ("rokoko", lambda: retarget(read(EXAMPLE, joints="all"), rokoko_rig())),
        ("motcap-take", motcap_take),
    ]


def motcap_take() -> motionconv.Motion:
    """A Blender Motion Capture app take (joint positions only, rotations solved)."""
    import tempfile

    from motionconv_arkit.synthetic import Performance
    from motionconv_arkit.synthetic_takes import write_motcap

    with tempfile.TemporaryDirectory(prefix="motionconv-retarget-") as folder:
        path = Path(folder) / "take.json"
        write_motcap(path, Performance(seed=3, hinges=True), 4.0, version="1.3")
        return read(path)


def lowest_foot_point(motion: motionconv.Motion) -> np.ndarray:
    """(F,) the height of the lowest joint or end site of the feet (foot and toes)."""
    roles = match_roles(motion.skeleton).roles
    sk = motion.skeleton
    legs = subtree(sk, roles["leftFoot"]) | subtree(sk, roles["rightFoot"])
    pos, wrot = ops.forward_kinematics(motion)
    tips = ops.tip_world_positions(motion, pos, wrot)[:, legs[sk.tip_parents]]
    return np.concatenate([pos[:, legs, 1], tips[..., 1]], axis=1).min(axis=1)


def leg_ratio(source: motionconv.Skeleton, target: motionconv.Skeleton) -> float:
    """Target over source: thigh + shin + the ankle's height in the rest pose (measured
    here independently of the code under test)."""

    def length(sk):
        roles = match_roles(sk).roles
        _, p = ops.rest_world(sk)
        total = []
        for side in ("left", "right"):
            up, low, foot = (roles[f"{side}{r}"] for r in ("UpperLeg", "LowerLeg", "Foot"))
            m = rest_pose(sk)
            under = subtree(sk, foot)
            pos, wrot = ops.forward_kinematics(m)
            tips = ops.tip_world_positions(m, pos, wrot)[0, under[sk.tip_parents], 1]
            sole = min(p[under, 1].min(), tips.min() if tips.size else np.inf)
            total.append(
                np.linalg.norm(p[low] - p[up])
                + np.linalg.norm(p[foot] - p[low])
                + p[foot, 1]
                - sole
            )
        return float(np.mean(total))

    return length(target) / length(source)


@pytest.mark.parametrize(
    "rig_name,rig",
    mixamo_rigs() + [("rokoko", rokoko_rig)],
    ids=lambda v: v if isinstance(v, str) else "",
)
@pytest.mark.parametrize(
    "src_name,src", real_sources(), ids=lambda v: v if isinstance(v, str) else ""
)
def test_real_rigs(src_name, src, rig_name, rig):
    source, target = src(), rig()
    out = retarget(source, target, ik=False)
    assert out.skeleton is target and out.frame_count == source.frame_count
    # every bone of the role chains points where the source's does, every frame
    angles = bone_angles(source, out)
    assert len(angles) >= 12, angles
    assert max(angles.values()) < 2.0, angles
    # bone lengths are the target's, every frame
    pos = ops.forward_kinematics(out)[0]
    child = np.flatnonzero(target.parents >= 0)
    hips = match_roles(target).roles["hips"]
    child = child[child != hips]
    lengths = np.linalg.norm(pos[:, child] - pos[:, target.parents[child]], axis=-1)
    rest = np.linalg.norm(target.rest_translations[child], axis=-1)
    assert np.abs(lengths - rest).max() < 1e-9
    # without IK, the lowest foot over the take is the source's, scaled by the legs' ratio
    scale = leg_ratio(source.skeleton, target)
    low_s, low_t = lowest_foot_point(source), lowest_foot_point(out)
    assert abs(low_t.min() - scale * low_s.min()) < 0.01


def test_any_reshaped_copy_gives_back_the_positions_scaled():
    """Property: whatever joint frames, arm pose, facing and size a copy of the skeleton
    rests in, the motion comes back exactly, scaled by the size."""
    motion = first_frames(read(CMU), 60)
    keep = below_hips(motion.skeleton)
    want = ops.forward_kinematics(motion)[0][:, keep]

    @settings(max_examples=25, deadline=None)
    @given(
        seed=st.integers(0, 2**16),
        arms=st.floats(-60, 60),
        facing=st.floats(-180, 180),
        scale=st.floats(0.2, 5.0),
    )
    def check(seed, arms, facing, scale):
        target = reshaped(motion.skeleton, seed, arms_down=arms, scale=scale, facing=facing)
        got = ops.forward_kinematics(retarget(motion, target, ik=False))[0][:, keep]
        assert np.abs(got - scale * want).max() < 1e-8 * max(scale, 1.0)

    check()
