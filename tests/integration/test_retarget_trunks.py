"""Trunks with joints of no length: CMU's LowerBack sits on its Hips and its Neck on its
Spine1, ARKit's spine_1 on its hips. The chord from one role joint to the next is the
same wherever such joints sit, and they never set a bone's direction."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops, retarget
from motionconv import rotations as rot

from ..support import (
    CMU,
    EXAMPLE,
    MIXAMO_NAMED,
    MIXAMO_SHARED,
    corpus_file,
    first_frames,
    read,
    rest_pose,
    world_positions,
)


def angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, -1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def chord(motion: motionconv.Motion, positions: np.ndarray, a: str, b: str) -> np.ndarray:
    """(F, 3) from joint ``a`` to joint ``b``, found by name (any namespace)."""
    bare = [n.rsplit(":", 1)[-1] for n in motion.skeleton.names]
    return positions[:, bare.index(b)] - positions[:, bare.index(a)]


# The trunk's chords by the joints' names in each rig: CMU's LowerBack and Neck have no
# length, so its chords start at the joints after them.
CMU_TRUNK = [("Hips", "Spine"), ("Spine", "Spine1"), ("Spine1", "Neck1")]
RIGS = {
    "mixamo": (MIXAMO_SHARED, [("Hips", "Spine"), ("Spine", "Spine2"), ("Spine2", "Neck")]),
    "mixamo-names": (None, [("Hips", "Spine"), ("Spine", "Spine1"), ("Spine1", "Neck")]),
}


@pytest.mark.parametrize("rig_name", list(RIGS))
def test_cmu_trunk_chords_land_on_a_mixamo_rig(rig_name):
    """Onto Mixamo, hips to spine, spine to chest and chest to neck point where CMU's
    do on every frame (they were 31 degrees off when the zero-length joints set them)."""
    path, names = RIGS[rig_name]
    rig = read(corpus_file(path) if path else MIXAMO_NAMED)
    source = first_frames(read(CMU), 1200)
    out = retarget(source, rig)
    ps, pt = world_positions(source), world_positions(out)
    for (sa, sb), (ta, tb) in zip(CMU_TRUNK, names, strict=True):
        off = angle(chord(source, ps, sa, sb), chord(out, pt, ta, tb))
        assert off.max() < 2.0, (sa, sb, off.max())


def with_joint_between(
    motion: motionconv.Motion, parent: str, child: str, name: str, turn: np.ndarray
) -> motionconv.Motion:
    """``motion`` with a joint of no length inserted between ``parent`` and ``child``,
    resting (and staying) turned by ``turn`` from its parent: every joint's world
    position and rotation is unchanged."""
    sk = motion.skeleton
    p, c = sk.index(parent), sk.index(child)
    assert sk.parents[c] == p
    order = list(range(p + 1)) + [-1] + list(range(p + 1, sk.joint_count))
    new_of = {old: i for i, old in enumerate(order) if old >= 0}
    new_of[-1] = -1
    parents = np.array([new_of[int(sk.parents[o])] if o >= 0 else p for o in order])
    parents[new_of[c]] = p + 1
    names = tuple(sk.names[o] if o >= 0 else name for o in order)
    keep = [o for o in order if o >= 0]

    def spread(values, new_value):
        shape = values.shape[:-2] + (len(order), values.shape[-1])
        out = np.empty(shape)
        out[..., [new_of[o] for o in keep], :] = values[..., keep, :]
        out[..., p + 1, :] = new_value
        return out

    inv = rot.quat_conjugate(turn)
    rest_r = spread(sk.rest_rotations, turn)
    rest_t = spread(sk.rest_translations, np.zeros(3))
    rest_r[new_of[c]] = rot.quat_multiply(inv, sk.rest_rotations[c])
    rest_t[new_of[c]] = rot.quat_apply(inv, sk.rest_translations[c])
    skeleton = sk.replace(
        names=names,
        parents=parents,
        rest_rotations=rest_r,
        rest_translations=rest_t,
        tip_parents=np.array([new_of[int(t)] for t in sk.tip_parents], dtype=np.int64),
    )
    rotations = spread(motion.rotations, turn)
    translations = spread(motion.translations, np.zeros(3))
    rotations[:, new_of[c]] = rot.quat_multiply(inv, motion.rotations[:, c])
    translations[:, new_of[c]] = rot.quat_apply(inv, motion.translations[:, c])
    valid = None
    if motion.valid is not None:
        valid = np.insert(motion.valid, p + 1, motion.valid[:, p], axis=1)
    return motion.replace(
        skeleton=skeleton, rotations=rotations, translations=translations, valid=valid
    )


def random_turn(seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=4)
    return q / np.linalg.norm(q)


@pytest.mark.parametrize(
    "make",
    [lambda: first_frames(read(CMU), 300), lambda: read(EXAMPLE, joints="all")],
    ids=["cmu", "arkit"],
)
def test_zero_length_joints_in_the_target_trunk_change_nothing(make):
    """A rig with a joint of no length at the pelvis (Hips to Spine) and one at the neck
    (chest to Neck), each resting turned its own way, moves every joint it shares with
    the rig without them exactly as that rig does."""
    source = make()
    rig = rest_pose(read(MIXAMO_NAMED).skeleton)
    padded = with_joint_between(rig, "Hips", "Spine", "Pelvis", random_turn(1))
    padded = with_joint_between(padded, "Spine1", "Neck", "NeckBase", random_turn(2))
    plain = retarget(source, rig.skeleton)
    more = retarget(source, padded.skeleton)
    ours = [more.skeleton.index(n) for n in plain.skeleton.names]
    err = np.abs(world_positions(more)[:, ours] - world_positions(plain)).max()
    assert err < 1e-9


@pytest.mark.parametrize(
    "make",
    [lambda: read(MIXAMO_NAMED), lambda: read(EXAMPLE, joints="all")],
    ids=["mixamo-names", "arkit"],
)
def test_zero_length_joints_in_the_source_trunk_change_nothing(make):
    """The same joints inserted into the source (its motion unchanged in the world) give
    the same result on a rig with Mixamo's names and on a CMU rig."""
    source = make()
    names = source.skeleton.names
    spine, neck = ("Spine", "Neck") if "Spine" in names else ("spine_1_joint", "neck_1_joint")
    chest = source.skeleton.names[source.skeleton.parents[source.skeleton.index(neck)]]
    hips = source.skeleton.names[source.skeleton.parents[source.skeleton.index(spine)]]
    padded = with_joint_between(source, hips, spine, "Pelvis", random_turn(3))
    padded = with_joint_between(padded, chest, neck, "NeckBase", random_turn(4))
    assert (
        np.abs(
            world_positions(padded)[:, [padded.skeleton.index(n) for n in names]]
            - world_positions(source)
        ).max()
        < 1e-9
    )
    for rig in (read(MIXAMO_NAMED).skeleton, read(CMU).skeleton):
        a, b = retarget(source, rig), retarget(padded, rig)
        assert np.abs(world_positions(a) - world_positions(b)).max() < 1e-9


def test_roles_move_off_joints_that_sit_on_their_parent_role():
    """CMU's spine and neck roles are the joints after LowerBack and Neck; ARKit's spine
    is spine_2 (spine_1 sits on the hips). What the retarget report counts is unchanged."""
    from motionconv.body.roles import match_roles

    cmu = match_roles(read(CMU).skeleton)
    sk = read(CMU).skeleton
    assert sk.names[cmu.roles["spine"]] == "Spine"
    assert sk.names[cmu.roles["neck"]] == "Neck1"
    arkit = read(EXAMPLE).skeleton
    assert arkit.names[match_roles(arkit).roles["spine"]] == "spine_2_joint"
    _, rest = ops.rest_world(sk)
    assert np.linalg.norm(rest[sk.index("LowerBack")] - rest[sk.index("Hips")]) == 0.0
