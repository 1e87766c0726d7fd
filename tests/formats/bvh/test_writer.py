"""The BVH writer: rebasing, rotation orders, position channels, units, precision, fps."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motionconv
from motionconv import Motion, MotionConvWarning, Skeleton, ops
from motionconv.model.rotations import identity_quaternions

from ...support import assert_same_positions, corpus_file, roundtrip, world_positions


def posed_motion(frames=50, rest_rotations=True, fps=30.0) -> Motion:
    """A 5-joint motion whose rest orientations are not identity (like ARKit's)."""
    t = np.linspace(0, 1, frames)
    rest_r = (
        Rotation.random(5, random_state=4).as_quat()
        if rest_rotations
        else identity_quaternions((5,))
    )
    sk = Skeleton(
        names=("hips", "spine", "head", "arm", "hand"),
        parents=np.array([-1, 0, 1, 1, 3]),
        rest_translations=np.array(
            [[0, 1, 0], [0, 0.3, 0], [0, 0.4, 0], [0.2, 0.3, 0], [0.3, 0, 0]], dtype=float
        ),
        rest_rotations=rest_r,
    )
    angles = np.stack(
        [np.sin(2 * np.pi * t * (k + 1)) * (k + 1) for k in range(15)], axis=1
    ).reshape(frames, 5, 3)
    q = Rotation.from_euler("xyz", angles.reshape(-1, 3)).as_quat().reshape(frames, 5, 4)
    trans = np.broadcast_to(sk.rest_translations, (frames, 5, 3)).copy()
    trans[:, 0, 0] = np.linspace(0, 2, frames)
    return Motion(skeleton=sk, fps=fps, rotations=q, translations=trans)


def test_non_identity_rest_is_rebased_and_positions_survive(tmp_path):
    motion = posed_motion()
    back = roundtrip(motion, tmp_path / "p.bvh", precision=9)
    assert ops.has_identity_rest(back.skeleton)
    assert_same_positions(motion, back, rel=1e-8)


def test_default_precision_keeps_positions_to_a_tenth_of_a_micrometre(tmp_path):
    motion = posed_motion()
    back = roundtrip(motion, tmp_path / "p.bvh")
    err = np.abs(world_positions(back) - world_positions(motion)).max()
    assert err < 1e-7  # metres: 8 decimals of a metre and of a degree
    six = roundtrip(motion, tmp_path / "p6.bvh", precision=6)
    assert np.abs(world_positions(six) - world_positions(motion)).max() < 5e-6


@pytest.mark.parametrize("order", ["XYZ", "ZXY", "ZYX", "YXZ", "XZY", "YZX"])
def test_rotation_order_option(tmp_path, order):
    motion = posed_motion()
    back = roundtrip(motion, tmp_path / "o.bvh", rotation_order=order, precision=9)
    channels = f"{order[0]}rotation {order[1]}rotation {order[2]}rotation"
    text = (tmp_path / "o.bvh").read_text()
    assert text.count(channels) == 5
    assert_same_positions(motion, back)


def test_default_order_is_xyz_for_non_bvh_sources(tmp_path):
    roundtrip(posed_motion(), tmp_path / "d.bvh")
    assert (tmp_path / "d.bvh").read_text().count("Xrotation Yrotation Zrotation") == 5


def test_source_per_joint_orders_are_kept(tmp_path, corpus):
    src = corpus_file("secondlife-opencollar/tilde-00_trailing_text.bvh")
    motion = motionconv.read(src)
    back = roundtrip(motion, tmp_path / "mixed.bvh")
    assert back.meta["bvh:channels"] == motion.meta["bvh:channels"]


def test_positions_root_warns_when_a_joint_translation_is_lost(tmp_path):
    motion = posed_motion(rest_rotations=False)
    trans = motion.translations.copy()
    trans[:, 4, 0] += np.linspace(0, 0.1, motion.frame_count)  # the hand slides
    motion = motion.replace(translations=trans)
    back = roundtrip(motion, tmp_path / "moving.bvh", positions="moving", precision=9)
    assert_same_positions(motion, back)
    assert back.meta["bvh:channels"]["hand"][:3] == ["Xposition", "Yposition", "Zposition"]
    assert back.meta["bvh:channels"]["spine"] == ["Xrotation", "Yrotation", "Zrotation"]
    with pytest.warns(MotionConvWarning, match="positions=root"):
        motionconv.write(motion, tmp_path / "root.bvh", positions="root")


def test_every_leaf_gets_an_end_site(tmp_path):
    motion = posed_motion()
    text = (motionconv.write(motion, tmp_path / "e.bvh") or tmp_path / "e.bvh").read_text()
    assert text.count("End Site") == 2  # head and hand are the leaves


def test_units_option_writes_centimetres(tmp_path):
    motion = posed_motion(rest_rotations=False)
    motionconv.write(motion, tmp_path / "cm.bvh", units="cm")
    text = (tmp_path / "cm.bvh").read_text()
    assert "OFFSET 0.000000 30.000000 0.000000" in text  # 6 decimals in centimetres
    back = motionconv.read(tmp_path / "cm.bvh", units="cm")
    assert_same_positions(motion, back, rel=1e-5)


def test_source_units_are_the_default(tmp_path, corpus):
    motion = motionconv.read(corpus / "bvh-toolbox" / "walk01.bvh")
    motionconv.write(motion, tmp_path / "w.bvh")
    text = (tmp_path / "w.bvh").read_text()
    assert "OFFSET 0.000000 0.000000 0.000000" in text  # the root: its channels hold it
    assert "OFFSET -10.781300 -3.445210 -0.550249" in text  # centimetres, as the source


def test_precision_option(tmp_path):
    motion = posed_motion()
    motionconv.write(motion, tmp_path / "p3.bvh", precision=3)
    data = (tmp_path / "p3.bvh").read_text().split("Frame Time:")[1].split("\n")[1]
    assert all(re.fullmatch(r"-?\d+\.\d{3}", v) for v in data.split())


@pytest.mark.parametrize(
    "fps", [24.0, 25.0, 30.0, 60.0, 120.0, 30000 / 1001, 24000 / 1001, 47.3, 59.94, 1000.0]
)
def test_frame_rate_survives_exactly(tmp_path, fps):
    back = roundtrip(posed_motion(frames=3, fps=fps), tmp_path / "f.bvh")
    assert back.fps == fps


@pytest.mark.parametrize("block", [None, 50])  # one block; blocks of 50 / 9 = 5 frames
def test_euler_channels_never_jump_a_full_turn(tmp_path, monkeypatch, block):
    if block is not None:  # continuity must carry across the writer's blocks of frames
        monkeypatch.setattr("motionconv_bvh.writer._VALUES_PER_BLOCK", block)
        monkeypatch.setattr("motionconv_bvh.writer._MIN_FRAMES_PER_BLOCK", 1)
    frames = 400
    t = np.linspace(0, 1, frames)
    sk = Skeleton(
        names=("root", "tip"),
        parents=np.array([-1, 0]),
        rest_translations=np.array([[0, 1, 0], [0, 0.5, 0]], dtype=float),
        rest_rotations=identity_quaternions((2,)),
    )
    # Spins three turns about Y while tipping through gimbal lock (past 90 degrees about X).
    angles = np.stack([6 * np.pi * t, np.pi * 0.55 * np.sin(2 * np.pi * t), 0 * t], axis=1)
    q = Rotation.from_euler("YXZ", angles).as_quat()
    motion = Motion(
        skeleton=sk,
        fps=60,
        rotations=np.stack([q, q], axis=1),
        translations=np.broadcast_to(sk.rest_translations, (frames, 2, 3)),
    )
    path = tmp_path / "spin.bvh"
    back = roundtrip(motion, path, rotation_order="YXZ", precision=9)
    data = np.loadtxt(path.read_text().split("Frame Time:")[1].split("\n", 1)[1].splitlines())
    rotation_columns = data[:, 3:]
    assert np.abs(np.diff(rotation_columns, axis=0)).max() < 10
    assert_same_positions(motion, back, rel=1e-7)


def test_scales_are_reported_not_silently_dropped(tmp_path):
    motion = posed_motion()
    motion = motion.replace(scales=np.full((motion.frame_count, 5, 3), 2.0))
    with pytest.warns(MotionConvWarning, match="scale"):
        motionconv.write(motion, tmp_path / "s.bvh")


def test_partial_layout_that_cannot_hold_the_motion_is_extended(tmp_path, corpus):
    motion = motionconv.read(corpus / "synthetic-quirks" / "one_dof_joint.bvh")
    joint = next(n for n, lay in motion.meta["bvh:channels"].items() if lay == ["Xrotation"])
    j = motion.skeleton.index(joint)
    rots = motion.rotations.copy()
    rots[:, j] = Rotation.from_euler("y", [[20], [30]], degrees=True).as_quat()
    motion = motion.replace(rotations=rots)
    with pytest.warns(MotionConvWarning, match="rotates about more axes"):
        back = roundtrip(motion, tmp_path / "wide.bvh", keep_partial_rotations=True)
    assert len(back.meta["bvh:channels"][joint]) == 3
    np.testing.assert_allclose(world_positions(back), world_positions(motion), atol=1e-6)


def test_partial_rotation_lists_become_three_axes_for_blender_unless_kept(tmp_path, corpus):
    motion = motionconv.read(corpus / "synthetic-quirks" / "one_dof_joint.bvh")
    joint = next(n for n, lay in motion.meta["bvh:channels"].items() if lay == ["Xrotation"])
    with pytest.warns(MotionConvWarning, match="Blender's importer cannot read fewer"):
        full = roundtrip(motion, tmp_path / "full.bvh")
    assert full.meta["bvh:channels"][joint] == ["Xrotation", "Yrotation", "Zrotation"]
    kept = roundtrip(motion, tmp_path / "kept.bvh", keep_partial_rotations=True)
    assert kept.meta["bvh:channels"][joint] == ["Xrotation"]
    for back in (full, kept):
        np.testing.assert_allclose(world_positions(back), world_positions(motion), atol=1e-9)
