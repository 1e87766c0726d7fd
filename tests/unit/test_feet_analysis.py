"""The feet's analysis on synthetic arrays: when a foot is still (``stillness``), where the
retarget plants it (``contact``) and how it eases in and out, which point of it grounding
pins (``support``), the rest shape of a foot (``geometry``) and toes bending at the floor
(``toes``). Every bound here is the test's own, set from how the arrays were made."""

from __future__ import annotations

import numpy as np

from motionconv.body.pose import WorldPose, place
from motionconv.ground.feet import contact, stillness, support, toes
from motionconv.ground.feet import geometry as feet
from motionconv.model import Skeleton
from motionconv.model import rotations as rot
from motionconv.model.signals import runs

FPS = 60.0
X = np.array([1.0, 0.0, 0.0])
UP = np.array([0.0, 1.0, 0.0])


def walk_along(speeds: list[tuple[float, float]], fps: float = FPS) -> np.ndarray:
    """(F, 3) a path along +X made of (seconds, m/s) pieces, on the floor."""
    steps = np.concatenate([np.full(round(s * fps), v / fps) for s, v in speeds])
    return np.cumsum(steps)[:, None] * X


def still_frames(foot: stillness.FootStillness) -> np.ndarray:
    return np.flatnonzero(foot.still)


# --- stillness --------------------------------------------------------------------------


# the smoothing mirrors a path at the take's ends, so its first and last few frames read
# slower; they are left out where a test asserts a pace
INSIDE = slice(5, -5)


def test_a_foot_slower_than_the_limit_is_still_and_one_faster_is_not():
    slow = walk_along([(1.0, 0.8 * stillness.STILL.speed)])
    fast = walk_along([(1.0, 1.3 * stillness.STILL.speed)])
    assert stillness.pace_of(slow, slow, FPS, 0.0).still.all()
    assert not stillness.pace_of(fast, fast, FPS, 0.0).still[INSIDE].any()


def test_the_limit_grows_with_the_takes_jitter():
    """A foot creeping at 0.2 m/s is still in a take that jitters by a centimetre (an
    iPhone's), not in one that jitters by a tenth of a millimetre (a studio's)."""
    creep = walk_along([(1.0, 0.2)])
    assert stillness.STILL.limit(0.01) > stillness.STILL.limit(0.0001) > 0.15
    assert stillness.pace_of(creep, creep, FPS, 0.01).still.all()
    assert not stillness.pace_of(creep, creep, FPS, 0.0001).still[INSIDE].any()


def test_the_jitter_is_how_far_a_path_strays_from_itself():
    rng = np.random.default_rng(0)
    path = walk_along([(4.0, 1.0)])
    shaky = path + rng.normal(0.0, 0.01, path.shape)
    assert stillness.jitter(path, FPS) < 1e-6
    assert 0.005 < stillness.jitter(shaky, FPS) < 0.02
    ankles = np.stack([shaky, path + rng.normal(0.0, 0.002, path.shape)], axis=1)
    found = stillness.analyse(ankles, ankles, FPS)
    assert len(found.feet) == 2
    assert 0.002 < found.noise < 0.01  # the median of the two feet's


def test_a_foot_rolling_onto_its_toes_is_still_but_a_heel_rocking_moves_its_ball():
    """The pace is the slower of the ankle's and the ball's: a foot rolling onto its
    toes keeps its ball still, one rocking on its heel its ankle; only the first can be
    held by its ball."""
    frames = round(1.0 * FPS)
    moving = walk_along([(1.0, 0.5)])
    planted = np.zeros((frames, 3))
    onto_toes = stillness.pace_of(moving, planted, FPS, 0.0)
    on_heel = stillness.pace_of(planted, moving, FPS, 0.0)
    assert onto_toes.still.all() and onto_toes.ball_still.all()
    assert on_heel.still.all() and not on_heel.ball_still[INSIDE].any()


def test_a_ball_rising_off_the_floor_is_not_held_though_it_stays_over_its_spot():
    t = np.arange(round(1.0 * FPS)) / FPS
    rising = np.stack([np.zeros_like(t), 0.5 * t, np.zeros_like(t)], -1)
    foot = stillness.pace_of(rising, rising, FPS, 0.0)
    assert foot.still.all()  # across the floor it does not move
    assert not foot.ball_still[INSIDE].any()


def test_a_leap_in_one_frame_is_a_cut_not_a_still_foot():
    path = np.zeros((60, 3))
    path[30:] += 0.3 * X
    foot = stillness.pace_of(path, path, FPS, 0.0)
    assert foot.cut[29] and foot.cut[30] and not foot.cut[:29].any()
    assert not foot.still[29:31].any()
    assert foot.still[:24].all() and foot.still[36:].all()  # the smoothing's reach aside


def test_masks_are_cleaned_the_same_way_everywhere():
    short_gap = round(0.5 * stillness.STILL.min_gap * FPS)
    short_run = round(0.5 * stillness.STILL.min_run * FPS)
    mask = np.ones(120, dtype=bool)
    mask[40 : 40 + short_gap] = False
    mask[80:] = False
    mask[100 : 100 + short_run] = True
    cleaned = stillness.clean(mask, FPS)
    assert cleaned[:80].all() and not cleaned[80:].any()


# --- the retarget's plants ----------------------------------------------------------------


def step_take(noise: float = 0.0, seed: int = 0):
    """One foot: standing 1 s, a 0.4 s swing 60 cm ahead and 10 cm up, standing 1 s.
    Returns the ball's path, its height above the floor, and the standing frames."""
    t = np.arange(round(2.4 * FPS)) / FPS
    u = np.clip((t - 1.0) / 0.4, 0.0, 1.0)
    ahead = 0.6 * (3 * u**2 - 2 * u**3)
    up = 0.1 * np.sin(np.pi * u)
    ball = np.stack([ahead, up, np.zeros_like(t)], -1)
    ball += np.random.default_rng(seed).normal(0.0, noise, ball.shape)
    return ball, ball[:, 1].copy(), (t < 1.0) | (t >= 1.4)


def plants_of(height: np.ndarray, ball: np.ndarray, noise: float = 0.0) -> contact.Plants:
    foot = stillness.pace_of(ball, ball, FPS, noise)
    return contact.find_plants(height, ball, foot, FPS, noise)


def test_a_foot_is_planted_where_it_stands_and_not_in_its_swing():
    ball, height, standing = step_take()
    found = plants_of(height, ball)
    assert len(found.runs) == 2
    assert not found.mask[~standing].any()
    edge = round(0.1 * FPS)  # the swing's slow start and end are not still for long
    assert found.mask[edge : round(1.0 * FPS) - edge].all()
    assert found.mask[round(1.4 * FPS) + edge :].all()


def test_a_foot_held_above_the_floor_is_not_planted():
    ball, height, _ = step_take()
    raised = contact.HEIGHT + 0.02
    assert not plants_of(height + raised, ball + raised * UP).mask.any()


def test_a_creeping_foot_is_planted_only_near_where_it_stands():
    """A foot creeping 8 cm at 0.1 m/s (slow enough to be still) is held only over the
    frames within DRIFT of its middle, so the plant cannot drag it."""
    ball = walk_along([(0.8, 0.1)])
    found = plants_of(np.zeros(len(ball)), ball)
    assert len(found.runs) == 1
    held = ball[found.mask, 0]
    assert np.abs(held - np.median(held)).max() <= contact.DRIFT + 1e-9
    assert found.mask.sum() < 0.7 * len(ball)


def test_a_pivot_that_splits_a_plant_on_the_same_spot_is_one_plant():
    """The ball swirls once round a 9 mm circle in 0.2 s (faster than a still foot, never
    farther than 1.8 cm from where it stands): two plants on one spot, less than REJOIN
    apart, are held as one."""
    frames = round(1.2 * FPS)
    t = np.arange(frames) / FPS
    turn = 2 * np.pi * np.clip((t - 0.5) / 0.2, 0.0, 1.0)
    ball = 0.009 * np.stack([1 - np.cos(turn), np.zeros_like(t), np.sin(turn)], -1)
    foot = stillness.pace_of(ball, ball, FPS, 0.0)
    assert len(runs(stillness.clean(foot.still, FPS))) == 2
    found = contact.find_plants(np.zeros(frames), ball, foot, FPS, 0.0)
    assert found.runs == [(0, frames)]


def test_a_plant_eases_in_and_out_over_the_blend():
    ball, height, _ = step_take()
    found = plants_of(height, ball)
    (a0, b0), (a1, b1) = found.runs
    blend = contact.BLEND * FPS
    assert (found.weight[found.mask] == 1.0).all()
    after = found.weight[b0 - 1 : b0 + round(blend) + 1]
    assert np.all(np.diff(after[: round(blend)]) < 0) and after[-1] == 0.0
    before = found.weight[a1 - round(blend) - 1 : a1 + 1]
    assert np.all(np.diff(before[1:]) > 0) and before[0] == 0.0
    assert found.weight.max() == 1.0 and found.weight.min() == 0.0
    # each frame eases toward the plant nearest it
    assert found.nearest[b0 + 2] == 0 and found.nearest[a1 - 2] == 1
    assert (found.nearest[found.weight == 0] == -1).all()


def test_keeping_some_plants_drops_the_others_and_their_blends():
    ball, height, _ = step_take()
    found = plants_of(height, ball)
    kept = contact.keep_runs(found, np.array([True, False]), FPS)
    assert kept.runs == found.runs[:1]
    (_, b0), (a1, _) = found.runs
    assert kept.weight[a1:].max() == 0.0 and (kept.weight[:b0] == found.weight[:b0]).all()
    assert contact.keep_runs(found, np.array([True, True]), FPS) is found


def test_the_floor_is_where_still_feet_rest_not_where_a_swing_skims():
    """Two feet resting 5 cm up (the ankle's height in some rig) while a swing skims 2 cm
    lower: the floor is the resting level, not the take's lowest percentile."""
    ball, height, _ = step_take()
    lowest = 0.05 + height
    lowest[height > 0.001] = 0.03
    other = ball + 0.3 * np.array([0.0, 0.0, 1.0])
    balls = np.stack([ball, other], axis=1)
    pair = np.stack([lowest, np.full(len(lowest), 0.05)], axis=1)
    found = stillness.analyse(balls, balls, FPS)
    floor = contact.floor_height(pair, [ball, other], found, FPS)
    assert abs(floor - 0.05) < 1e-6
    assert np.percentile(pair.min(axis=1), 5) < 0.045


# --- which point of a foot grounding pins --------------------------------------------------


def test_a_foot_rolling_onto_its_toes_is_pinned_at_its_ball_a_flat_one_at_its_ankle():
    frames = 30
    still = np.zeros((frames, 3))
    rolling = walk_along([(frames / FPS, 0.3)])
    assert support.pinned_at_ball(rolling, still)
    assert not support.pinned_at_ball(still, rolling)  # rocking on its heel


def test_the_pin_is_chosen_once_per_contact_and_followed_wherever_the_foot_is_moved():
    record = support.FootSupport(
        contact=np.r_[np.ones(10, bool), np.zeros(5, bool), np.ones(10, bool)],
        runs=((0, 10), (15, 25)),
        touch=np.ones(25, bool),
        ball_pinned=(False, True),
    )
    ankle = np.tile([1.0, 0.1, 2.0], (25, 1))
    ball = np.tile([1.2, 0.0, 2.1], (25, 1))
    path = record.pinned_path(ankle, ball)
    assert np.allclose(path[:10], [1.0, 2.0]) and np.allclose(path[15:], [1.2, 2.1])
    assert (path[10:15] == 0).all()
    moved = record.pinned_path(ankle + [0.5, 0.0, 0.0], ball + [0.5, 0.0, 0.0])
    assert np.allclose(moved - path, np.where(record.contact[:, None], [0.5, 0.0], 0.0))


def test_grounding_pins_a_heel_up_foot_by_its_ball():
    """Two feet standing 1 s: the left flat, the right rolling its heel up (the ankle
    moving 6 cm ahead, the ball still). The right is pinned at its ball."""
    frames = round(1.0 * FPS)
    t = np.arange(frames) / FPS
    left = np.tile([0.0, 0.08, -0.1], (frames, 1))
    right_ball = np.tile([0.15, 0.02, 0.1], (frames, 1))
    right_ankle = np.stack([0.06 * t, 0.08 + 0.05 * t, np.full_like(t, 0.1)], -1)
    ankles = np.stack([left, right_ankle], axis=1)
    balls = np.stack([left + [0.15, -0.06, 0.0], right_ball], axis=1)
    lowest = np.stack([np.zeros(frames), np.zeros(frames)], axis=1)
    found = support.find_support(lowest, ankles, balls, FPS)
    assert [f.ball_pinned for f in found.feet] == [(False,), (True,)]


# --- a rig's foot ---------------------------------------------------------------------------


def foot_rig(ankle_height: float = 0.12, length: float = 1.0) -> Skeleton:
    """A foot joint with toes 12 cm ahead and 6 cm down, and an end site 5 cm past them."""
    return Skeleton(
        names=("foot", "toes"),
        parents=np.array([-1, 0]),
        rest_translations=np.array([[0.0, ankle_height, 0.0], [0.0, -0.06, 0.12 * length]]),
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)),
        tip_parents=np.array([1]),
        tip_offsets=np.array([[0.0, 0.0, 0.05 * length]]),
    )


def test_a_foot_points_toward_its_farthest_point_across_the_floor():
    assert np.allclose(feet.forward(foot_rig(), 0), [0.0, 0.0, 1.0])
    down = foot_rig().replace(
        rest_translations=np.array([[0.0, 0.1, 0.0], [0.0, -0.08, 0.0]]),
        tip_offsets=np.array([[0.0, -0.02, 0.0]]),
    )
    assert feet.forward(down, 0) is None  # nothing ahead of the ankle


def test_the_turn_between_two_headings_is_about_the_vertical():
    turn = feet.yaw_between(X, np.array([0.0, 0.0, 1.0]))
    assert np.allclose(rot.quat_apply(turn, X), [0.0, 0.0, 1.0])
    assert np.allclose(rot.quat_apply(turn, UP), UP)
    back = feet.yaw_between(np.array([0.0, 0.0, 1.0]), X)
    assert np.allclose(rot.quat_apply(back, [0.0, 0.0, 1.0]), X)


def test_a_scaled_copy_of_a_foot_has_its_shape_and_a_longer_one_does_not():
    small = foot_rig()
    big = small.replace(
        rest_translations=small.rest_translations * 1.5, tip_offsets=small.tip_offsets * 1.5
    )
    # the ankle 6 cm above its lowest point; the tip 17 cm ahead of it, 6 cm down
    assert np.allclose(feet.shape(small, 0), [0.06, 0.17, 0.06])
    assert feet.same_shape(small, 0, big, 0, 1.5)
    assert not feet.same_shape(small, 0, foot_rig(length=1.3), 0, 1.0)


def test_a_foots_points_move_with_its_joints_and_its_ball_is_the_toes():
    rig = foot_rig()
    turn = rot.axis_angle_to_quat(X, np.array([0.0, 0.4]))
    posed = WorldPose({0: turn, 1: turn}, {0: np.tile([0.0, 0.12, 0.0], (2, 1))})
    posed = posed.placed(rig, [1])
    points = feet.foot_points(rig, 0, 1, {0, 1})
    assert points.ball == 1 and points.anchors.tolist() == [0, 1, 1]
    placed = feet.place(points, posed)
    tip = posed.pos[1] + rot.quat_apply(turn, [0.0, 0.0, 0.05])
    assert np.allclose(placed[:, 0], posed.pos[0]) and np.allclose(placed[:, 2], tip)
    assert np.allclose(placed[0], [[0.0, 0.12, 0.0], [0.0, 0.06, 0.12], [0.0, 0.06, 0.17]])
    without = feet.foot_points(rig, 0, None, {0})
    assert without.ball == 2 and without.anchors.tolist() == [0, 0, 0]  # the tip, on the foot


# --- toes at the floor ------------------------------------------------------------------------


def toe_tip(rig: Skeleton, posed: WorldPose) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) the toes joint and (F, 3) the end site past it, in ``posed``."""
    base = place(rig, 1, posed.rot[0], posed.pos[0])
    return base, base + rot.quat_apply(posed.rot[1], rig.tip_offsets[0])


def test_toes_bend_up_just_enough_to_stay_on_the_floor_and_never_past_level():
    """The foot pitched toe-down by 0, 0.3, 0.5 and 0.7 rad: the tip is above the floor,
    above it, 1.4 cm below it, and the toes joint itself 3 mm below it. The toes bend only
    in the last two: the tip onto the floor, then (the joint under it) level, no further."""
    rig = foot_rig()
    pitch = rot.axis_angle_to_quat(X, np.array([0.0, 0.3, 0.5, 0.7]))
    posed = WorldPose({0: pitch}, {0: np.tile([0.0, 0.12, 0.0], (4, 1))})
    before_base, before_tip = toe_tip(rig, posed.with_rotations({1: pitch}))
    assert before_tip[1, 1] > 0 and before_tip[2, 1] < -0.01 and before_base[3, 1] < 0
    bent = toes.keep_above(rig, 0, 1, 0.0, posed)
    base, tip = toe_tip(rig, bent)
    assert np.allclose(base, before_base)  # the toes joint stays where the foot puts it
    assert np.allclose(tip[:2], before_tip[:2]) and np.allclose(bent.rot[1][:2], pitch[:2])
    assert abs(tip[2, 1]) < 1e-9  # on the floor, not above it
    assert abs(tip[3, 1] - base[3, 1]) < 1e-9  # level, not bent up past it
    assert np.allclose(np.linalg.norm(tip - base, axis=1), 0.05)
    assert (tip[:, 1] >= np.minimum(base[:, 1], 0.0) - 1e-9).all()


def test_a_foot_grounding_left_in_the_air_is_not_planted():
    """A foot standing still 4.5 cm up in a take that jitters by a centimetre: read
    afresh, that is within the jitter of the floor and planted; but grounding has taken
    the jitter out and did not hold it, so it hovers, and the retarget leaves it so. The
    frames grounding held are planted, as far as they are on the floor."""
    frames = round(1.0 * FPS)
    ball = np.zeros((frames, 3))
    height = np.full(frames, 0.045)
    foot = stillness.pace_of(ball, ball, FPS, 0.01)
    assert contact.find_plants(height, ball, foot, FPS, 0.01).mask.all()
    nowhere = np.zeros(frames, dtype=bool)
    assert not contact.find_plants(height, ball, foot, FPS, 0.01, held=nowhere).mask.any()
    held = np.arange(frames) < 40
    on_floor = contact.find_plants(np.zeros(frames), ball, foot, FPS, 0.01, held=held)
    assert on_floor.runs == [(0, 40)]
    assert contact.held_floor(np.stack([height, height - 0.045], 1), [nowhere, held]) == 0.0
