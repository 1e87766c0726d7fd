"""Real one-camera files (issue 41): ASAP's video SMPL takes and VideoPose3D's cxk.bvh
(video2bvh: Z-up, millimetres, no Head joint, hips that never move), converted to BVH with
``--ground monocular`` beside ``--ground off``, read back and measured with the tests' own
helpers: the feet on the floor and still, the hips no shakier than studio mocap, the legs
turned less than 15 degrees at any frame (cxk's feet drift apart by up to 30 cm while both
are planted: holding them fully would bend its legs 20 degrees, so they give a little) and
the upper body not at all."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv.body.roles import match_roles
from motionconv.commands.main import main
from motionconv.model import rotations as rot

from ..monocular import stance_runs_of
from ..support import ROOT, feet, world_positions

DATA = ROOT / "tests" / "data" / "monocular"
FILES = sorted(p.name for p in DATA.glob("*.npz")) + ["cxk.bvh"]
# The measure's stances are any slow feet no more than 5 cm apart in height: Kobe's jump
# (both feet slow at its top) and the ASAP walk's floating right foot (slow, 5-7 cm up,
# never the lower foot, in the file as in ours) count as stances well off the floor.
OFF_THE_FLOOR = {"video_Kobe_level1_amass.npz": 0.13, "video_walk_level1_filter_amass.npz": 0.07}


@pytest.fixture(scope="module")
def converted(tmp_path_factory) -> dict[str, tuple[motionconv.Motion, motionconv.Motion]]:
    out_dir = tmp_path_factory.mktemp("monocular")
    pairs = {}
    for name in FILES:
        off, on = out_dir / f"{name}.off.bvh", out_dir / f"{name}.on.bvh"
        assert main(["convert", str(DATA / name), str(off), "--ground", "off", "-q"]) == 0
        assert main(["convert", str(DATA / name), str(on), "--ground", "monocular", "-q"]) == 0
        pairs[name] = (motionconv.read(off), motionconv.read(on))
    return pairs


def _still_slides(motion: motionconv.Motion) -> np.ndarray:
    """Per stance, the slide of the foot's still point (ankle or ball, the one that moves
    less): the largest distance across the floor between two of its positions."""
    both, slides = feet(motion), []
    for side, found in stance_runs_of(motion).items():
        for a, b in found:
            extents = []
            for point in ("ankle", "ball"):
                across = both[side][point][a:b][:, [0, 2]]
                extents.append(np.linalg.norm(across[:, None] - across[None], axis=-1).max())
            slides.append(min(extents))
    return np.array(slides)


def _contacts(motion: motionconv.Motion) -> np.ndarray:
    both = feet(motion)
    return np.concatenate(
        [both[s]["lowest"][a:b] for s, found in stance_runs_of(motion).items() for a, b in found]
    )


def _accel_p99(motion: motionconv.Motion) -> float:
    take = motionconv.ops.resample(motion, 24.0)
    hips = world_positions(take)[:, 0, [0, 2]]
    return float(np.percentile(np.linalg.norm(np.diff(hips, 2, axis=0), axis=-1) * 576, 99))


@pytest.mark.parametrize("name", FILES)
def test_a_one_camera_file_stands_on_the_floor_with_still_feet(converted, name):
    raw, out = converted[name]
    heights = _contacts(out)
    assert abs(np.median(heights)) < 0.015
    assert np.percentile(heights, 5) > -0.015
    assert np.percentile(heights, 95) < OFF_THE_FLOOR.get(name, 0.03)
    slides = _still_slides(out)
    assert np.percentile(slides, 95) < 0.025, np.round(slides, 3)
    assert np.percentile(slides, 95) < np.percentile(_still_slides(raw), 95)


@pytest.mark.parametrize("name", FILES)
def test_its_hips_are_smooth_and_its_body_keeps_its_pose(converted, name):
    raw, out = converted[name]
    assert _accel_p99(out) <= max(15.0, _accel_p99(raw))
    roles = match_roles(out.skeleton).roles
    legs = set()
    for side in ("left", "right"):
        legs |= set(
            np.flatnonzero(motionconv.ops.subtree_mask(out.skeleton, [roles[f"{side}UpperLeg"]]))
        )
    hips = roles["hips"]
    above = [j for j in range(out.skeleton.joint_count) if j not in legs and j != hips]
    ours, our_rot = motionconv.ops.forward_kinematics(out)
    theirs, their_rot = motionconv.ops.forward_kinematics(raw)

    def in_hips(pos, rots):
        inverse = rot.quat_conjugate(rots[:, hips])[:, None]
        return rot.quat_apply(inverse, pos[:, above] - pos[:, hips : hips + 1])

    assert np.abs(in_hips(ours, our_rot) - in_hips(theirs, their_rot)).max() < 0.001
    for side in ("left", "right"):
        for a, b in (("UpperLeg", "LowerLeg"), ("LowerLeg", "Foot")):
            j, k = roles[f"{side}{a}"], roles[f"{side}{b}"]
            u, v = ours[:, k] - ours[:, j], theirs[:, k] - theirs[:, j]
            cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
            assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 15.0


def test_cxk_is_read_upright_in_metres():
    with pytest.warns(motionconv.MotionConvWarning, match=r"stands along \+Z"):
        motion = motionconv.read(DATA / "cxk.bvh")
    pos = world_positions(motion)
    height = np.median(pos[..., 1].max(axis=1) - pos[..., 1].min(axis=1))
    assert 1.2 < height < 1.8  # a person (its head is the neck's End Site: a little short)
    roles = match_roles(motion.skeleton).roles
    assert (pos[:, roles["neck"], 1] > pos[:, roles["leftFoot"], 1] + 0.8).all()


def test_smpl_feet_end_at_the_toe_tip_along_the_floor(tmp_path):
    """An SMPL take's BVH: each foot's End Site lies ahead of the ball at its own height
    in the rest pose (before, it repeated the ankle-to-ball bone and sat 6 cm under it)."""
    out = tmp_path / "walk.bvh"
    assert main(["convert", str(DATA / FILES[-2]), str(out), "--ground", "off", "-q"]) == 0
    motion = motionconv.read(out)
    sk = motion.skeleton
    rest_rot, rest_pos = motionconv.ops.rest_world(sk)
    for side in "LR":
        ankle, ball = sk.index(f"{side}_Ankle"), sk.index(f"{side}_Foot")
        (tip,) = np.flatnonzero(sk.tip_parents == ball)
        end = rest_pos[ball] + rot.quat_apply(rest_rot[ball], sk.tip_offsets[tip])
        ahead = (rest_pos[ball] - rest_pos[ankle]) * [1, 0, 1]
        assert abs(end[1] - rest_pos[ball][1]) < 0.001
        assert np.dot(end - rest_pos[ball], ahead) > 0
        assert 0.02 < np.linalg.norm(end - rest_pos[ball]) < 0.08
