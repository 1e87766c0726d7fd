"""The neutral model's validation and the operations, against independent formulas."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from motionconv import ModelError, Motion, Skeleton, ops
from motionconv import rotations as rot

RNG = np.random.default_rng(3)


def chain_skeleton(rest_rotations: bool = True) -> Skeleton:
    """root -> a -> b (leaf with a tip), root -> c: a small branching skeleton."""
    rest_r = (
        Rotation.random(4, random_state=1).as_quat()
        if rest_rotations
        else rot.identity_quaternions((4,))
    )
    return Skeleton(
        names=("root", "a", "b", "c"),
        parents=np.array([-1, 0, 1, 0]),
        rest_translations=np.array(
            [[0, 1, 0], [0, 0.5, 0], [0.3, 0, 0], [-0.2, 0, 0.1]], dtype=float
        ),
        rest_rotations=rest_r,
        tip_parents=np.array([2]),
        tip_offsets=np.array([[0.1, 0.0, 0.0]]),
    )


def random_motion(frames: int = 40, rest_rotations: bool = True) -> Motion:
    sk = chain_skeleton(rest_rotations)
    q = Rotation.random(frames * 4, random_state=2).as_quat().reshape(frames, 4, 4)
    t = np.broadcast_to(sk.rest_translations, (frames, 4, 3)).copy()
    t[:, 0] += RNG.normal(size=(frames, 3))
    return Motion(skeleton=sk, fps=30, rotations=q, translations=t)


def homogeneous_fk(motion: Motion) -> np.ndarray:
    """World positions by chaining 4x4 matrices with scipy: an independent FK."""
    sk = motion.skeleton
    out = np.zeros((motion.frame_count, sk.joint_count, 3))
    for f in range(motion.frame_count):
        world = []
        for j in range(sk.joint_count):
            m = np.eye(4)
            m[:3, :3] = Rotation.from_quat(motion.rotations[f, j]).as_matrix()
            m[:3, 3] = motion.translations[f, j]
            if sk.parents[j] >= 0:
                m = world[sk.parents[j]] @ m
            world.append(m)
            out[f, j] = m[:3, 3]
    return out


def test_forward_kinematics_matches_matrix_chain():
    motion = random_motion()
    pos, wrot = ops.forward_kinematics(motion)
    np.testing.assert_allclose(pos, homogeneous_fk(motion), atol=1e-12)
    assert wrot.shape == (motion.frame_count, 4, 4)


def test_rebase_rest_keeps_world_positions_and_makes_rest_identity():
    motion = random_motion()
    rebased = ops.rebase_rest(motion)
    assert ops.has_identity_rest(rebased.skeleton)
    np.testing.assert_allclose(
        ops.forward_kinematics(rebased)[0], ops.forward_kinematics(motion)[0], atol=1e-12
    )
    # Tips keep their world positions too.
    for m in (motion, rebased):
        p, r = ops.forward_kinematics(m)
        m.meta["tips"] = ops.tip_world_positions(m, p, r)
    np.testing.assert_allclose(rebased.meta["tips"], motion.meta["tips"], atol=1e-12)
    # The rebased rest translations are the differences of rest world positions.
    _, rest_pos = ops.rest_world(motion.skeleton)
    parents = motion.skeleton.parents
    expected = rest_pos - np.where(parents[:, None] >= 0, rest_pos[np.maximum(parents, 0)], 0)
    np.testing.assert_allclose(rebased.skeleton.rest_translations, expected, atol=1e-12)


def test_subset_keeps_kept_joints_world_positions():
    motion = random_motion()
    sub = ops.subset(motion, ["root", "b", "c"])
    assert sub.skeleton.names == ("root", "b", "c")
    assert list(sub.skeleton.parents) == [-1, 0, 0]
    full = ops.forward_kinematics(motion)[0]
    np.testing.assert_allclose(ops.forward_kinematics(sub)[0], full[:, [0, 2, 3]], atol=1e-12)


def test_subset_gives_dropped_leaves_an_end_site_along_the_chain():
    motion = random_motion(rest_rotations=False)
    sub = ops.subset(motion, ["root", "a", "c"])
    a = sub.skeleton.index("a")
    assert a in sub.skeleton.tip_parents
    tip = sub.skeleton.tip_offsets[list(sub.skeleton.tip_parents).index(a)]
    # b sits at (0.3, 0, 0) from a and b's own tip 0.1 further: the farthest point.
    np.testing.assert_allclose(tip, [0.4, 0, 0], atol=1e-12)


def test_scale_units_scales_world_positions():
    motion = random_motion()
    np.testing.assert_allclose(
        ops.forward_kinematics(ops.scale_units(motion, 100))[0],
        100 * ops.forward_kinematics(motion)[0],
        atol=1e-9,
    )


def test_up_axis_conversion_maps_positions_and_round_trips():
    motion = random_motion(rest_rotations=False)
    z_up = ops.convert_up_axis(motion, "Y", "Z")
    p = ops.forward_kinematics(motion)[0]
    pz = ops.forward_kinematics(z_up)[0]
    # Y-up (x, y, z) is Z-up (x, -z, y).
    np.testing.assert_allclose(pz, np.stack([p[..., 0], -p[..., 2], p[..., 1]], -1), atol=1e-12)
    assert ops.has_identity_rest(z_up.skeleton)
    back = ops.convert_up_axis(z_up, "Z", "Y")
    np.testing.assert_allclose(ops.forward_kinematics(back)[0], p, atol=1e-12)


def test_resample_slerps_and_lerps_onto_exact_grid():
    motion = random_motion(frames=10)
    times = np.cumsum(RNG.uniform(0.02, 0.05, size=10))
    motion = motion.replace(times=times)
    out = ops.resample(motion, 60)
    grid = times[0] + np.arange(out.frame_count) / 60
    assert grid[-1] <= times[-1] + 1e-9 and grid[-1] + 1 / 60 > times[-1]
    for j in range(4):
        expected = Slerp(times, Rotation.from_quat(motion.rotations[:, j]))(grid).as_quat()
        dots = np.abs(np.sum(expected * out.rotations[:, j], axis=1))
        assert dots.min() > 1 - 1e-10
        for axis in range(3):
            np.testing.assert_allclose(
                out.translations[:, j, axis],
                np.interp(grid, times, motion.translations[:, j, axis]),
                atol=1e-12,
            )
    assert out.fps == 60 and out.times is None


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(parents=np.array([-1, 2, 0, 0])), "parent"),
        (dict(names=("root", "a", "a", "c")), "more than once"),
        (dict(rest_translations=np.zeros((3, 3))), "rest pose"),
        (dict(rest_rotations=np.tile([0, 0, 0, 2.0], (4, 1))), "unit quaternion"),
        (dict(rest_translations=np.full((4, 3), np.nan)), "non-finite"),
    ],
)
def test_skeleton_validation(change, message):
    sk = chain_skeleton()
    fields = dict(
        names=sk.names,
        parents=sk.parents,
        rest_translations=sk.rest_translations,
        rest_rotations=sk.rest_rotations,
    )
    fields.update(change)
    with pytest.raises(ModelError, match=message):
        Skeleton(**fields)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(fps=0), "fps"),
        (dict(fps=None), "fps"),
        (dict(rotations=np.zeros((5, 4, 4))), "unit quaternion"),
        (dict(translations=np.zeros((4, 4, 3))), "translations must be"),
        (dict(times=np.zeros(5)), "increase"),
        (dict(valid=np.ones((5, 3), dtype=bool)), "valid"),
    ],
)
def test_motion_validation(change, message):
    sk = chain_skeleton()
    fields = dict(
        skeleton=sk,
        fps=30,
        rotations=np.tile(rot.identity_quaternions(), (5, 4, 1)),
        translations=np.zeros((5, 4, 3)),
    )
    fields.update(change)
    with pytest.raises(ModelError, match=message):
        Motion(**fields)


def test_motion_nan_is_rejected_with_its_index():
    motion = random_motion(frames=3)
    t = motion.translations.copy()
    t[2, 1, 0] = np.nan
    with pytest.raises(ModelError, match=r"\(2, 1, 0\)"):
        motion.replace(translations=t)


def test_motion_finite_check_survives_an_overflowing_sum():
    motion = random_motion(frames=3)
    t = motion.translations.copy()
    t[:] = 1e308  # finite values whose sum overflows
    assert np.all(motion.replace(translations=t).translations == 1e308)
    t[1, 2, 2] = np.inf
    with pytest.raises(ModelError, match=r"\(1, 2, 2\)"):
        motion.replace(translations=t)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(fps=-1), "fps"),
        (dict(translations=np.zeros((4, 4, 3))), "translations must be"),
        (dict(translations=np.full((5, 4, 3), np.nan)), "non-finite"),
        (dict(rotations=np.zeros((5, 3, 4))), "rotations must be"),
    ],
)
def test_with_unit_rotations_checks_all_but_the_rotation_values(change, message):
    sk = chain_skeleton()
    fields = dict(
        skeleton=sk,
        fps=30,
        rotations=np.tile(rot.identity_quaternions(), (5, 4, 1)),
        translations=np.zeros((5, 4, 3)),
    )
    assert Motion.with_unit_rotations(**fields).frame_count == 5
    fields.update(change)
    with pytest.raises(ModelError, match=message):
        Motion.with_unit_rotations(**fields)


def test_with_unit_rotations_fills_defaults_and_rejects_unknown_fields():
    sk = chain_skeleton()
    fields = dict(
        skeleton=sk,
        fps=30,
        rotations=np.tile(rot.identity_quaternions(), (2, 4, 1)),
        translations=np.zeros((2, 4, 3)),
    )
    motion = Motion.with_unit_rotations(**fields, meta={"a": 1})
    assert motion.scales is None and motion.times is None and motion.meta == {"a": 1}
    with pytest.raises(TypeError, match="bogus"):
        Motion.with_unit_rotations(**fields, bogus=1)
    with pytest.raises(TypeError, match="fps"):
        Motion.with_unit_rotations(
            skeleton=sk, rotations=fields["rotations"], translations=fields["translations"]
        )


def test_subset_of_a_motion_read_from_bvh_keeps_its_channel_layouts(corpus, tmp_path):
    import motionconv

    motion = motionconv.read(corpus / "bvh-toolbox" / "walk01.bvh")
    legs = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot"]
    part = ops.subset(motion, legs)
    assert list(part.meta["bvh:channels"]) == legs
    motionconv.write(part, tmp_path / "legs.bvh")
    back = motionconv.read(tmp_path / "legs.bvh", units="cm")  # as written: the source unit
    assert back.skeleton.names == tuple(legs)
    full = ops.forward_kinematics(motion)[0][:, [motion.skeleton.index(n) for n in legs]]
    assert np.abs(ops.forward_kinematics(back)[0] - full).max() < 1e-6
