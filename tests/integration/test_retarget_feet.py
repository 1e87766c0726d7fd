"""Feet on the floor: a flat source foot stands flat on the target, planted feet stay
planted, and the legs leave the source's directions only while a foot is planted (or
blending into or out of a plant). Measured here from joint positions alone
(``support.plants``, ``support.flat_frames``), not from the code under test."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops, retarget
from motionconv import rotations as rot
from motionconv.body.roles import match_roles
from motionconv.commands.main import main

from ..support import (
    CMU,
    CORPUS,
    EXAMPLE,
    LEG_CHORDS,
    MIXAMO_NAMED,
    MIXAMO_SHARED,
    ROOT,
    ball_heights_where_flat,
    chord_angles,
    corpus_file,
    feet,
    first_frames,
    flat_frames,
    floor_of,
    near_plants,
    plant_slides,
    plants,
    read,
    rest_pose,
    threejs_positions,
    world_positions,
)

BOXING = CORPUS / "assimp-testmodels" / "Boxing_Toes.bvh"


def reproportioned(skeleton: motionconv.Skeleton, lengths: dict[str, float]) -> motionconv.Skeleton:
    """The skeleton with the offsets of the named joints (both sides) scaled."""
    offsets = skeleton.rest_translations.copy()
    for name, factor in lengths.items():
        for side in ("Left", "Right"):
            offsets[skeleton.index(f"{side}{name}")] *= factor
    return skeleton.replace(rest_translations=offsets)


def foot_pitch(motion: motionconv.Motion, side: str) -> np.ndarray:
    """(F,) degrees the ankle-to-ball line dips below the horizontal."""
    foot = feet(motion)[side]
    d = foot["ball"] - foot["ankle"]
    return np.degrees(np.arctan2(-d[:, 1], np.linalg.norm(d[:, [0, 2]], axis=1)))


def rest_pitch(skeleton: motionconv.Skeleton, side: str) -> float:
    return float(foot_pitch(rest_pose(skeleton), side)[0])


@pytest.mark.parametrize("ik", [True, False])
def test_a_flat_foot_stays_flat_on_a_rig_with_a_higher_ankle_and_a_longer_foot(ik):
    """Boxing_Toes onto a copy whose ankles sit 6 cm higher in a foot 5 cm longer: where
    the source's foot stands flat, the target's does (its pitch is the one it rests
    with), and with IK its ball and toe tip are on the floor."""
    source = first_frames(read(BOXING), 1500)
    sk = source.skeleton
    offsets = sk.rest_translations.copy()
    for side in ("Left", "Right"):
        toes = sk.index(f"{side}Toes")
        offsets[toes] = offsets[toes] + np.array([0.0, -0.06, 0.05])
    rig = sk.replace(rest_translations=offsets)
    assert rest_pitch(rig, "left") > rest_pitch(sk, "left") + 8  # a steeper foot at rest
    out = retarget(source, rig, ik=ik)
    for side in ("left", "right"):
        flat = flat_frames(source, side)
        assert flat.sum() > 100
        tilt_t = foot_pitch(out, side)[flat] - rest_pitch(rig, side)
        tilt_s = foot_pitch(source, side)[flat] - rest_pitch(sk, side)
        off = np.abs(tilt_t - tilt_s)
        assert np.median(off) < 0.5 and np.percentile(off, 95) < 1.0, np.median(off)
    if ik:
        floor = floor_of(out)
        heights = ball_heights_where_flat(source, out)
        assert np.median(np.abs(heights)) < 0.01 and np.percentile(heights, 95) < 0.02
        tips = ops.tip_world_positions(out, *ops.forward_kinematics(out))
        toe_tips = [
            k for k, p in enumerate(sk.tip_parents) if sk.names[p] in ("LeftToes", "RightToes")
        ]
        flat = flat_frames(source, "left")
        left_tip = next(k for k in toe_tips if sk.names[sk.tip_parents[k]] == "LeftToes")
        assert np.median(np.abs(tips[flat, left_tip, 1] - floor)) < 0.01


def with_tilted_rest_feet(motion: motionconv.Motion, degrees: tuple[float, float]):
    """The same take (every joint where it was, every frame) on a skeleton whose rest
    feet are rolled and pitched by ``degrees``: a rest pose that does not stand its feet
    the way the take does, as CMU's does not."""
    sk = motion.skeleton
    roll, pitch = np.radians(degrees)
    offsets, tips = sk.rest_translations.copy(), sk.tip_offsets.copy()
    rotations, translations = motion.rotations.copy(), motion.translations.copy()
    for side in ("Left", "Right"):
        foot, toes = sk.index(f"{side}Ankle"), sk.index(f"{side}Toes")
        ahead = rot.unit(offsets[toes] * np.array([1.0, 0.0, 1.0]))
        across = np.cross(ahead, [0.0, 1.0, 0.0])
        tilt = rot.quat_multiply(
            rot.axis_angle_to_quat(ahead, np.asarray(roll)),
            rot.axis_angle_to_quat(across, np.asarray(pitch)),
        )
        offsets[toes] = rot.quat_apply(tilt, offsets[toes])
        tips[sk.tip_parents == foot] = rot.quat_apply(tilt, tips[sk.tip_parents == foot])
        rotations[:, foot] = rot.quat_multiply(rotations[:, foot], rot.quat_conjugate(tilt))
        rotations[:, toes] = rot.quat_multiply(tilt, rotations[:, toes])
        translations[:, toes] = rot.quat_apply(tilt, translations[:, toes])
    tilted = sk.replace(rest_translations=offsets, tip_offsets=tips)
    return motion.replace(skeleton=tilted, rotations=rotations, translations=translations)


@pytest.mark.parametrize("ik", [True, False])
def test_feet_stand_as_the_take_stands_them_when_the_rest_pose_does_not(ik):
    """Boxing_Toes on a skeleton whose rest feet are rolled 12 and pitched 8 degrees (the
    take unchanged in the world), onto the Mixamo-named rig: the target's feet point
    where they do from the untouched take, not 12 degrees off, and stand on the floor.
    (The untouched rest stands 2 degrees off the take's own flat feet, within what is
    taken as flat, so the two results differ by that.)"""
    source = first_frames(read(BOXING), 1500)
    tilted = with_tilted_rest_feet(source, (12.0, 8.0))
    assert np.abs(world_positions(tilted) - world_positions(source)).max() < 1e-9
    rig = read(MIXAMO_NAMED).skeleton
    want, got = retarget(source, rig, ik=ik), retarget(tilted, rig, ik=ik)
    for side in ("left", "right"):
        flat = flat_frames(source, side)
        assert flat.sum() > 100
        ends = [feet(m)[side] for m in (want, got)]
        d = [e["ball"][flat] - e["ankle"][flat] for e in ends]
        cos = np.sum(rot.unit(d[0]) * rot.unit(d[1]), axis=-1)
        off = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        assert np.median(off) < 3.5, np.median(off)
        rest = [feet(rest_pose(m.skeleton))[side] for m in (source, tilted)]
        r = [e["ball"][0] - e["ankle"][0] for e in rest]
        assert np.degrees(np.arccos(np.dot(rot.unit(r[0]), rot.unit(r[1])))) > 7
    if ik:
        heights = ball_heights_where_flat(source, got)
        assert np.median(np.abs(heights)) < 0.01 and np.percentile(heights, 95) < 0.02


def test_toes_bend_at_the_floor_instead_of_passing_through_it():
    """walk01 (no toes of its own) onto Boxing_Toes' rig (toes): at push-off the longer
    foot would put its toe tips 2 cm into the floor; with IK the toes bend and no point
    of either foot goes below the floor."""
    source, rig = read(MIXAMO_NAMED), read(BOXING).skeleton
    lowest = {}
    for ik in (True, False):
        out = retarget(source, rig, ik=ik)
        both = np.minimum(*(f["lowest"] for f in feet(out).values()))
        lowest[ik] = both.min() - floor_of(out)
    assert lowest[False] < -0.01  # the rigs' feet differ: without IK the toes go through
    assert lowest[True] > -0.005, lowest  # the floor measured is a percentile


def test_a_walk_onto_other_leg_proportions_keeps_each_planted_foot_in_place():
    """walk01 onto its own skeleton with shins 15 % longer and thighs 10 % shorter: the
    target's foot moves less than 5 mm during each of the source's plants."""
    source = read(MIXAMO_NAMED)
    rig = reproportioned(source.skeleton, {"Leg": 0.9, "Foot": 1.15})  # thigh, shin offsets
    out = retarget(source, rig)
    slides = plant_slides(source, out)
    assert len(slides) >= 6
    assert slides.max() < 0.005, slides


def with_jitter(motion: motionconv.Motion, metres: float, degrees: float, seed: int = 1):
    """The take with an iPhone's noise: the root jumps by ``metres`` and every joint turns
    by ``degrees`` (standard deviations), independently on every frame."""
    rng = np.random.default_rng(seed)
    translations = motion.translations.copy()
    translations[:, 0] += rng.normal(scale=metres, size=(motion.frame_count, 3))
    turn = rng.normal(scale=np.radians(degrees), size=(*motion.rotations.shape[:2], 3))
    wobble = rot.axis_angle_to_quat(rot.unit(turn), np.linalg.norm(turn, axis=-1))
    return motion.replace(
        rotations=rot.quat_multiply(motion.rotations, wobble), translations=translations
    )


def test_a_jittery_walk_keeps_its_feet_planted():
    """walk01 with a centimetre of jitter on the root and 0.3 degree on every joint (an
    iPhone take's noise) onto Boxing_Toes' rig: the plants of the clean walk are found
    and kept, each sliding less than 2 cm, and the legs stay within 15 degrees."""
    clean = read(MIXAMO_NAMED)
    noisy = with_jitter(clean, 0.01, 0.3)
    out = retarget(noisy, read(BOXING).skeleton)
    slides = plant_slides(clean, out)
    assert len(slides) >= 6 and slides.max() < 0.02, slides
    assert out.meta["retarget:feet"]["plants"] >= 6
    angles = chord_angles(noisy, out)
    legs = [a for name, a in angles.items() if name.split("->")[0] in LEG_CHORDS]
    assert len(legs) == 4 and max(a.max() for a in legs) < 15.0


def leg_length(skeleton: motionconv.Skeleton) -> float:
    """Thigh plus shin of the left leg, at rest."""
    roles = match_roles(skeleton).roles
    p = ops.rest_world(skeleton)[1]
    hip, knee, ankle = (p[roles[f"left{r}"]] for r in ("UpperLeg", "LowerLeg", "Foot"))
    return float(np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee))


def test_a_rig_whose_feet_are_ankles_alone_moves_them_as_the_source_does():
    """walk01's rig as Blender writes its FBX: no toe bones and no end sites, so a foot is
    its ankle alone. The sole is taken to lie below the ankle as the source's does:
    Boxing_Toes onto it strays with each planted ankle no more than the source's ankle
    does (scaled, up on the balls of its feet and back), within 1 cm, and keeps its legs
    within 15 degrees of the source's."""
    rig = read(ROOT / "tests" / "data" / "fbx" / "walk01_blender500.fbx")
    sk = rig.skeleton
    assert not any("Toe" in n for n in sk.names) and sk.tip_parents.size == 0
    source = first_frames(read(BOXING), 1500)
    out = retarget(source, rig)
    assert out.meta["retarget:feet"]["plants"] >= 20
    scale = leg_length(sk) / leg_length(source.skeleton)
    extra = []  # how much farther the target's ankle strays in a plant than the source's
    for side in ("left", "right"):
        a_s, a_t = feet(source)[side]["ankle"], feet(out)[side]["ankle"]
        for run in plants(source, side):
            mid = (run.start + run.stop) // 2
            strays = [
                np.linalg.norm((a[run] - a[mid])[:, [0, 2]], axis=1).max() for a in (a_s, a_t)
            ]
            extra.append(strays[1] - scale * strays[0])
    assert len(extra) >= 20 and np.percentile(extra, 95) < 0.01, np.round(extra, 3)
    angles = chord_angles(source, out)
    legs = [a for name, a in angles.items() if name.split("->")[0] in LEG_CHORDS]
    assert len(legs) == 4 and max(a.max() for a in legs) < 15.0


def sources() -> list[tuple[str, object]]:
    return [
        ("boxing", lambda: first_frames(read(BOXING), 1500)),
        ("cmu", lambda: first_frames(read(CMU), 1500)),
        ("mixamo-names", lambda: read(MIXAMO_NAMED)),
        ("mixamo", lambda: read(corpus_file(MIXAMO_SHARED))),
        ("arkit", lambda: read(EXAMPLE)),
    ]


# What each source must give the checks below, so that none passes on nothing: plants
# (slides measured), frames with a flat foot on the floor, and frames away from any plant
# (where the legs are held to the source's). Boxing, the Mixamo takes and the example
# capture (a walk that plants each foot for 60% of its stride) have no frame away from a
# plant.
MUST_HAVE = {
    "boxing": (30, 1000, 0),
    "cmu": (16, 100, 200),
    "mixamo-names": (9, 30, 0),
    "mixamo": (5, 60, 0),
    "arkit": (6, 90, 0),
}


def rigs() -> list[tuple[str, object]]:
    return [
        ("mixamo", lambda: read(corpus_file(MIXAMO_SHARED)).skeleton),
        ("mixamo-names", lambda: read(MIXAMO_NAMED).skeleton),
    ]


# The numbers: legs within 2 degrees of the source's away from plants, the ball
# of a flat foot within 1 cm of the floor (median; 2 cm at the 95th percentile) and no
# plant sliding more than 2 cm.
LEGS_OUTSIDE = 2.0  # degrees
SLIDE_MAX = 0.02  # m: no plant slides farther
BALL_MEDIAN, BALL_P95 = 0.01, 0.02  # m


@pytest.mark.parametrize("rig_name,rig", rigs(), ids=lambda v: v if isinstance(v, str) else "")
@pytest.mark.parametrize("src_name,src", sources(), ids=lambda v: v if isinstance(v, str) else "")
def test_real_sources_onto_mixamo_rigs(src_name, src, rig_name, rig):
    """Role chords exact, legs near the source's, planted feet in place, flat feet on the
    floor: the corpus's CMU, Biovision, Mixamo and ARKit takes onto two Mixamo rigs."""
    source, target = src(), rig()
    out = retarget(source, target)
    angles = chord_angles(source, out)
    assert len(angles) >= 10, sorted(angles)
    near = near_plants(source)
    need_plants, need_flat, need_free = MUST_HAVE[src_name]
    assert (~near).sum() >= need_free
    for name, angle in angles.items():
        if name.split("->")[0] in LEG_CHORDS:
            assert angle[~near].max(initial=0) < LEGS_OUTSIDE, (name, angle[~near].max())
            assert angle[near].max(initial=0) < 15.0, (name, angle[near].max())
        else:
            assert angle.max() < 2.0, (name, angle.max())
    slides = plant_slides(source, out)
    assert len(slides) >= need_plants
    assert slides.max(initial=0) < SLIDE_MAX, slides
    heights = ball_heights_where_flat(source, out)
    assert len(heights) >= need_flat
    if need_flat:
        assert np.median(np.abs(heights)) < BALL_MEDIAN and np.percentile(heights, 95) < BALL_P95
    report = out.meta["retarget:report"]
    assert "feet:" in report


def test_the_report_counts_the_plants_and_no_ik_gives_bone_directions(tmp_path, capsys):
    out = tmp_path / "on_rig.bvh"
    plain = tmp_path / "plain.bvh"
    assert main(["retarget", str(BOXING), str(MIXAMO_NAMED), str(out)]) == 0
    line = capsys.readouterr().err + capsys.readouterr().out
    kept = [w for w in line.split(";") if "feet:" in w]
    assert kept and "plant(s) kept" in kept[0] and "degrees" in kept[0], line
    assert main(["-q", "retarget", str(BOXING), str(MIXAMO_NAMED), str(plain), "--no-ik"]) == 0
    want = retarget(read(BOXING), read(MIXAMO_NAMED), ik=False)
    got = read(plain)
    assert np.abs(world_positions(got) - world_positions(want)).max() < 1e-4
    same = tmp_path / "same.bvh"
    assert main(["-q", "retarget", str(BOXING), str(MIXAMO_NAMED), str(same), "-w", "ik=off"]) == 0
    assert same.read_bytes() == plain.read_bytes()
    assert main(["-q", "convert", str(BOXING), str(same), "-w", "ik=off", "--force"]) == 1


def test_three_js_plays_the_planted_feet_where_we_put_them(tmp_path):
    """The web's player shows the feet (and every joint) where our forward kinematics
    puts them, planted frames included."""
    source = first_frames(read(BOXING), 400)
    out = tmp_path / "planted.bvh"
    motionconv.write(source, out, rig=str(MIXAMO_NAMED))
    ours = read(out)
    unit = ops.UNIT_METRES[ours.meta["units"]]
    names, got, _ = threejs_positions(out, fps=ours.fps)
    order = [names.index(n) for n in ours.skeleton.names]
    height = ops.skeleton_height(ours.skeleton)
    frames = min(len(got), ours.frame_count)
    err = np.abs(got[:frames][:, order] * unit - world_positions(ours)[:frames]).max()
    assert err < 1e-4 * height
    assert any(plants(source, side) for side in ("left", "right"))
