"""The feet layer's grounding pieces on made-up arrays (issue 29's groundwork): two-bone IK
reaches its goal with the knee in its plane; contacts are found on a made-up gait whose
root floats and bobs, and a raised foot held still is not one; a jump is flight; the dead
band leaves a studio take's centimetre alone."""

from __future__ import annotations

import numpy as np

from motionconv.ground import leg_ik
from motionconv.ground.feet import support

FPS = 60.0


def test_ik_reaches_the_goal_with_the_knee_in_its_plane():
    rng = np.random.default_rng(0)
    frames = 200
    hip = rng.normal(size=(frames, 3))
    knee = hip + np.array([0.0, -0.45, 0.08]) + rng.normal(scale=0.02, size=(frames, 3))
    ankle = knee + np.array([0.0, -0.42, -0.05])
    goal = 0.85 * ankle + 0.15 * hip + rng.normal(scale=0.03, size=(frames, 3))  # in reach
    turns = leg_ik.reach(hip, knee, ankle, goal)
    assert np.abs(turns.ankle - goal).max() < 1e-9  # every goal within reach is met
    thigh = np.linalg.norm(knee - hip, axis=-1)
    assert np.allclose(np.linalg.norm(turns.knee - hip, axis=-1), thigh)
    # the knee stays in the leg's plane (hip, knee, ankle), turned to hold the goal
    u = (goal - hip) / np.linalg.norm(goal - hip, axis=-1, keepdims=True)
    normal = np.cross(knee - hip, ankle - knee)
    normal -= np.sum(normal * u, axis=-1, keepdims=True) * u
    assert np.abs(np.sum(normal * (turns.knee - hip), axis=-1)).max() < 1e-9
    # and bends the way it bent: the same side of the hip-goal line as before
    before = np.sum(np.cross(u, knee - hip) * normal, axis=-1)
    after = np.sum(np.cross(u, turns.knee - hip) * normal, axis=-1)
    assert np.all(np.sign(before) == np.sign(after))
    # and the turns carry the bones there
    from motionconv.model import rotations as rot

    moved_knee = hip + rot.quat_apply(turns.thigh, knee - hip)
    assert np.abs(moved_knee - turns.knee).max() < 1e-9
    moved_ankle = turns.knee + rot.quat_apply(turns.shin, rot.quat_apply(turns.thigh, ankle - knee))
    assert np.abs(moved_ankle - turns.ankle).max() < 1e-9


def test_a_goal_out_of_reach_is_met_as_far_as_the_leg_goes():
    hip = np.zeros((1, 3))
    knee = np.array([[0.0, -0.4, 0.05]])
    ankle = np.array([[0.0, -0.8, 0.0]])
    turns = leg_ik.reach(hip, knee, ankle, np.array([[0.0, -2.0, 0.0]]))
    length = np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee)
    assert np.linalg.norm(turns.ankle) == np.float64(leg_ik.REACH * length)


def gait(seconds: float = 6.0, float_by: float = 0.2, bob: float = 0.05, seed: int = 0, fps=FPS):
    """Two feet walking at 1.2 m/s: each planted 60% of a 1.1 s stride, swinging 8 cm up,
    the whole figure floating ``float_by`` and bobbing ``bob`` metres, with 5 mm jitter;
    ``fps`` frames a second."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fps)) / fps
    stride, stance = 1.1, 0.6
    lowest, ankles = [], []
    planted = []
    for k, phase in enumerate((0.0, 0.5)):
        p = ((t / stride) + phase) % 1.0
        step = np.floor((t / stride) + phase)
        on = p < stance
        swing = np.clip((p - stance) / (1 - stance), 0, 1)
        x = 1.2 * stride * (step + np.where(on, 0.0, swing))
        y = np.where(on, 0.0, 0.08 * np.sin(np.pi * swing))
        ankles.append(np.stack([x, y + 0.08, np.full_like(t, 0.1 * (2 * k - 1))], -1))
        lowest.append(y)
        planted.append(on)
    offset = float_by + bob * np.sin(2 * np.pi * 0.4 * t) + rng.normal(0, 0.005, len(t))
    lowest = np.stack(lowest, 1) + offset[:, None]
    ankles = np.stack(ankles, 1) + offset[:, None, None] * np.array([0, 1, 0])
    ankles = ankles + rng.normal(0, 0.003, ankles.shape)
    balls = ankles + np.array([0.0, -0.06, 0.0]) + np.array([0.15, 0.0, 0.0])
    return lowest, ankles, balls, np.stack(planted, 1), offset


def test_contacts_are_found_on_a_floating_bobbing_gait():
    lowest, ankles, balls, planted, _ = gait()
    found = support.find_support(lowest, ankles, balls, FPS)
    for k in range(2):
        got = found.feet[k].contact
        inner = planted[:, k] & np.roll(planted[:, k], 8) & np.roll(planted[:, k], -8)
        assert got[inner].mean() > 0.95  # the middle of every stance is a contact
        assert not np.any(got & ~planted[:, k])  # a swinging foot never is
    assert found.count >= 8


def test_a_raised_foot_held_still_is_not_a_contact():
    lowest, ankles, balls, _, _ = gait()
    ankles[:, 1] = ankles[0, 1] + np.array([0.0, 0.3, 0.0])  # the right foot held up, still
    balls[:, 1] = ankles[:, 1] + np.array([0.15, -0.06, 0.0])
    lowest[:, 1] = lowest[:, 0].max() + 0.25
    found = support.find_support(lowest, ankles, balls, FPS)
    assert not found.feet[1].contact.any()


def test_the_floor_goes_under_the_contacts_and_a_jump_keeps_its_height():
    lowest, ankles, balls, planted, offset = gait(seconds=6.0)
    t = np.arange(len(lowest)) / FPS
    hop = np.where(np.abs(t - 3.0) < 0.2, 0.25 * (1 - ((t - 3.0) / 0.2) ** 2), 0.0)
    lowest = lowest + hop[:, None]
    ankles = ankles + hop[:, None, None] * np.array([0, 1, 0])
    found = support.find_support(lowest, ankles, balls, FPS)
    assert found.flight[np.abs(t - 3.0) < 0.1].all()
    lift = support.lift(lowest, found, FPS)
    # at contacts the floating, bobbing soles come to the floor (within the dead band)
    contact = found.any_contact
    soles = np.where(found.contacts.T, lowest + lift[:, None], np.nan)
    assert np.nanmedian(np.abs(soles[contact])) <= support.DEAD_BAND + 0.002
    # the hop stays: the lowest foot at the apex is still about 25 cm up
    apex = np.argmin(np.abs(t - 3.0))
    assert abs((lowest.min(1) + lift)[apex] - 0.25) < 0.05


def test_the_dead_band_leaves_a_studio_take_alone():
    rng = np.random.default_rng(3)
    lowest, ankles, balls, _, _ = gait(float_by=0.0, bob=0.0)
    lowest = lowest - (lowest - lowest.round(6)) + rng.uniform(-0.005, 0.005, lowest.shape)
    found = support.find_support(lowest, ankles, balls, FPS)
    assert np.abs(support.lift(lowest, found, FPS, floor=None)).max() < 0.005


def wandering(seconds: float = 12.0, amplitude: float = 0.025):
    """The made-up gait, its whole figure also wandering across the floor: a slow sway of
    ``amplitude`` metres at 0.15 Hz along both axes. Returns the gait and the sway (F, 2)."""
    lowest, ankles, balls, planted, offset = gait(seconds=seconds)
    t = np.arange(len(lowest)) / FPS
    sway = amplitude * np.stack(
        [np.sin(2 * np.pi * 0.15 * t), np.cos(2 * np.pi * 0.15 * t + 1.0)], -1
    )
    across = np.stack([sway[:, 0], np.zeros(len(t)), sway[:, 1]], -1)[:, None]
    return lowest, ankles + across, balls + across, planted, sway


def test_the_jitter_is_taken_out_at_contacts_without_a_step():
    """The root's 5 mm jitter up and down cancels at contacts (the soles on the floor to
    within a millimetre), and where one foot's contact starts beside the other's (their
    soles at heights 2 cm apart) the correction does not jump."""
    lowest, ankles, balls, planted, offset = gait()
    lowest = lowest.copy()
    lowest[:, 1] += 0.02  # the right sole rests 2 cm higher: a change of feet must not pop
    found = support.find_support(lowest, ankles, balls, FPS)
    lift = support.lift(lowest, found, FPS)
    single = found.contacts.T.sum(1) == 1
    sole = np.where(found.contacts.T, lowest + lift[:, None], np.nan)
    assert np.nanpercentile(np.abs(np.nanmin(sole[single], 1)), 95) < 0.012
    jitter = offset - support.smooth(offset, 0.05 * FPS)
    shook = lift - support.smooth(lift, 0.05 * FPS)
    contact = found.any_contact
    # the jitter is followed exactly where a foot is planted ...
    assert np.corrcoef(jitter[contact], -shook[contact])[0, 1] > 0.95
    # ... and the correction never jumps by more than the jitter itself does
    assert np.abs(np.diff(lift)).max() < np.abs(np.diff(offset)).max() + 0.002


def test_a_sliding_lower_foot_still_holds_the_figure_up():
    """Feet that slide on the floor at 0.5 m/s (pushing off, pivoting) are not contacts
    (they are not still), but they touch: the height follows a dip there."""
    lowest, ankles, balls, planted, _ = gait()
    t = np.arange(len(lowest)) / FPS
    slide = np.abs(t - 3.0) < 0.3
    sliding = 0.5 * (t - 2.7) * slide
    ankles = ankles.copy()
    ankles[slide] += sliding[slide, None, None] * np.array([1.0, 0, 0])
    balls = balls.copy()
    balls[slide] += sliding[slide, None, None] * np.array([1.0, 0, 0])
    dip = np.where(slide, -0.15 * np.sin(np.pi * (t - 2.7) / 0.6), 0.0)
    lowest = lowest + dip[:, None]
    found = support.find_support(lowest, ankles, balls, FPS)
    middle = np.abs(t - 3.0) < 0.15
    assert not found.any_contact[middle].any()  # sliding: not planted
    lift = support.lift(lowest, found, FPS)
    assert np.abs((lowest.min(1) + lift)[middle]).max() < 0.03  # yet the dip is undone


def test_a_foot_still_as_the_take_begins_is_planted_from_its_first_frame():
    """A jolt of the root on the take's first frame (a tracker settling) does not read as
    the feet moving: the gait's first stance is a contact from frame 0 (a still foot's
    speed is measured with its path mirrored at the take's ends, where holding the first
    sample would weigh the jolt as half the window)."""
    lowest, ankles, balls, planted, _ = gait()
    jolt = np.zeros((len(ankles), 1, 3))
    jolt[0, 0, 0] = 0.03  # 3 cm across, the first frame only
    found = support.find_support(lowest, ankles + jolt, balls + jolt, FPS)
    assert planted[:5, 0].all() and found.feet[0].contact[:5].all()


def test_a_cut_in_the_take_is_not_a_still_foot():
    """CMU's files open on a reference pose, 15 cm from the first real frame, at 120 fps:
    the feet leap there in one frame, which smoothing would hide; those frames are not
    contacts, the stance right after is."""
    fps = 120.0
    lowest, ankles, balls, planted, _ = gait(fps=fps)
    cut = np.zeros((len(ankles), 1, 3))
    cut[0, :, 2] = 0.15
    found = support.find_support(lowest, ankles + cut, balls + cut, fps)
    assert planted[:30, 0].all()
    assert not found.feet[0].contact[0]
    assert found.feet[0].contact[round(0.1 * fps) : 30].all()  # within a tenth of a second


def test_a_dip_in_mid_air_never_puts_a_foot_through_the_floor():
    """No contact sees a tracking dip while both feet are off the floor (a jump 40 cm
    ahead): its height is interpolated between take-off and landing. But a dip deep
    enough to put a foot through the floor is shown by that: the figure is lifted to
    within BELOW_FLOOR of it there, and nowhere else."""
    t = np.arange(int(4.0 * FPS)) / FPS
    rng = np.random.default_rng(0)
    tau = np.clip(t - 2.0, 0.0, 0.4)
    air = (t > 2.0) & (t < 2.4)
    up = np.where(air, 2.0 * tau * (0.4 - tau) / 0.04 * 0.1, 0.0)  # 20 cm at the apex
    dip = np.where(np.abs(t - 2.2) < 0.08, 0.3 * np.cos(np.pi * (t - 2.2) / 0.16), 0.0)
    floated = 0.2 + rng.normal(0, 0.003, len(t)) - dip
    lowest = np.stack([up, up], 1) + floated[:, None]
    ahead = 0.4 * tau / 0.4
    ankles = np.stack(
        [np.stack([ahead, up + 0.08, np.full_like(t, side)], -1) for side in (-0.1, 0.1)], 1
    ) + floated[:, None, None] * np.array([0, 1, 0])
    balls = ankles + np.array([0.15, -0.06, 0.0])
    found = support.find_support(lowest, ankles, balls, FPS)
    mid_air = np.abs(t - 2.2) < 0.1
    assert not found.any_contact[mid_air].any()
    height = support.lift(lowest, found, FPS)
    assert (lowest.min(1) + height)[mid_air].min() < -0.05  # interpolated, a foot goes under
    lifted = support.above_floor(height, lowest, found.noise, FPS)
    # no deeper than 1.5 cm and three times the jitter the take was made with (3 mm), a
    # bound of the test's own, not the code's estimate of the jitter
    assert (lowest.min(1) + lifted).min() >= -(0.015 + 3 * 0.003)
    assert np.abs(lifted - height)[np.abs(t - 2.2) > 0.2].max() == 0.0  # nowhere else
