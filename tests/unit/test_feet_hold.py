"""The hold of one foot (``rig.feet.hold``) on made-up stances, each built here with the
failure it is about: a drag at a stance's edge (held), a slide at speed (let go), a heel-up
pivot about the ball (turns), a heading that wobbles (held), an ankle that jumps for a
frame (held), a sole through the floor (lifted), and the ease after lift-off (no pop).
Every stance: the floor at y = 0, 60 fps, 3 mm of jitter."""

from __future__ import annotations

import numpy as np
import pytest

from motionconv.ground.feet import hold
from motionconv.model.signals import edge_ease, edge_weights, smoothstep

FPS = 60.0
FOOT = 0.15  # m from the ankle to the ball
NOISE = 0.003


def stance(
    seconds: float = 1.5,
    down: tuple[float, float] = (0.3, 1.1),
    still: tuple[float, float] | None = None,
    seed: int = 0,
):
    """A foot swinging in along +X at 2 m/s (8 cm up), standing flat on the floor over
    ``down`` seconds at x = 0 heading +X, swinging on; with the contact the analysis
    found (``still``, default the whole of ``down``). Returns t, ankle, ball, sole and
    the contact mask, the ankle 8 cm above the sole."""
    t = np.arange(int(seconds * FPS)) / FPS
    a, b = down
    x = np.where(t < a, 2.0 * (t - a), np.where(t > b, 2.0 * (t - b), 0.0))
    lift = np.clip(np.maximum(a - t, t - b) / 0.1, 0, 1) * 0.08
    ankle = np.stack([x, 0.08 + lift, np.zeros_like(t)], -1)
    rng = np.random.default_rng(seed)
    ankle = ankle + rng.normal(0, NOISE / 2, ankle.shape) * [1, 0, 1]
    ball = ankle + [FOOT, -0.08, 0.0]
    sole = ball[:, 1].copy()
    s0, s1 = still or down
    contact = (t >= s0) & (t <= s1)
    return t, ankle, ball, sole, contact


def held(ankle, ball, sole, contact):
    return hold.hold_foot(ankle, ball, sole, contact, np.zeros(len(sole), bool), NOISE, FPS)


def test_a_drag_before_lift_off_is_held_to_the_end_of_the_stance():
    t, ankle, ball, sole, _ = stance()
    # the phone's foot slides 5 cm at 0.2 m/s over the stance's last quarter second,
    # still at the height it stands at; the still contact ends where the drag begins
    dragging = (t > 0.85) & (t <= 1.1 - 2 / FPS)  # (the swing's speed shows a frame early)
    slide = np.where(t > 0.85, np.minimum(t - 0.85, 0.25) * 0.2, 0.0)
    slide = np.where(t <= 1.1, slide, 0.05)
    ankle, ball = ankle + slide[:, None] * [0, 0, 1], ball + slide[:, None] * [0, 0, 1]
    contact = (t >= 0.3) & (t <= 0.85)
    found = held(ankle, ball, sole, contact)
    assert found.span[dragging].all()
    placed = ankle + found.move
    assert np.abs(placed[dragging][:, 2] - np.median(ankle[contact, 2])).max() < 0.004
    # the drag was at the speed a swing would never go, so the hold lasted to lift-off:
    # it ends within a couple of frames of it, not at the still core's end
    assert abs(t[found.runs[0][1] - 1] - 1.1) < 3 / FPS


def test_a_slide_at_speed_is_let_go():
    t, ankle, ball, sole, contact = stance(down=(0.3, 1.3), still=(0.3, 0.7))
    # a dance's slide: 30 cm at 1 m/s along the floor from 0.7 s
    slide = np.clip(t - 0.7, 0, 0.3) * 1.0
    ankle, ball = ankle + slide[:, None] * [0, 0, 1], ball + slide[:, None] * [0, 0, 1]
    found = held(ankle, ball, sole, contact)
    assert found.span[contact].all()
    sliding = (t > 0.75) & (t < 1.0)
    assert not found.span[sliding].any()
    eased, _ = hold.eased(found, found.move, FPS)
    # the slide shows as the take has it once the ease (0.1 s) is over
    assert np.abs(eased[(t > 0.7 + hold.BLEND + 2 / FPS) & (t < 1.0)]).max() < 1e-9


def test_a_heel_up_pivot_turns_about_its_ball():
    t, ankle, ball, sole, contact = stance(down=(0.3, 1.3), still=(0.3, 1.3))
    # from 0.7 s the heel rises 4 cm and the foot turns 60 degrees about its ball
    u = np.clip((t - 0.7) / 0.5, 0, 1)
    angle = np.radians(60) * u
    arm = np.stack([-FOOT * np.cos(angle), 0.0 * u, FOOT * np.sin(angle)], -1)
    ankle = np.where((t > 0.7)[:, None] & (t <= 1.3)[:, None], ball + arm + [0, 0.08, 0], ankle)
    ankle[:, 1] += np.where((t > 0.7) & (t <= 1.3), 0.04 * u, 0.0)
    found = held(ankle, ball, sole, contact)
    assert found.span[(t > 0.3) & (t < 1.25)].all()
    up = (t > 1.0) & (t < 1.25)
    assert not found.flat[up].any()
    # the ball stays where it stood, and the foot turns as the take turns it (the
    # heading correction fades out past TURN, to nothing past twice that)
    placed = ankle + found.move
    ball_at = placed[:, [0, 2]] + hold.turned((ball - ankle)[:, [0, 2]], found.yaw)
    assert np.abs(ball_at[up] - ball[up][:, [0, 2]]).max() < 0.008  # 3 mm of jitter
    assert np.abs(found.yaw[(t > 1.1) & (t < 1.25)]).max() < 1e-9


def test_a_wobbling_heading_is_held_and_so_is_the_ankle():
    t, ankle, ball, sole, contact = stance()
    wobble = np.radians(6) * np.sin(2 * np.pi * (t - 0.3) / 0.7) * contact
    # the phone turns the foot about its ball: the ankle swings round it
    arm = np.stack([-FOOT * np.cos(wobble), np.zeros_like(t), FOOT * np.sin(wobble)], -1)
    ankle = ball + arm + [0, 0.08, 0]
    found = held(ankle, ball, sole, contact)
    facing = hold.heading(ankle, ball) + found.yaw
    raw = hold.heading(ankle, ball)
    assert np.degrees(np.ptp(raw[contact])) > 11.5  # the wobble: +-6 degrees
    assert np.degrees(np.ptp(facing[contact])) < 2.5  # the jitter's share is left
    placed = ankle + found.move
    across = placed[contact][:, [0, 2]]
    assert np.linalg.norm(across - np.median(across, axis=0), axis=-1).max() < 1e-9  # still
    assert np.linalg.norm(np.median(across, axis=0)) < 0.005  # where it stands, wobble aside


def test_an_ankle_that_jumps_for_two_frames_is_held_where_it_stands():
    t, ankle, ball, sole, contact = stance()
    k = int(0.7 * FPS)
    jump = np.zeros_like(ankle)
    jump[k : k + 2] = [0.0, 0.0, 0.06]
    found = held(ankle + jump, ball + jump, sole, contact)
    placed = ankle + jump + found.move
    assert found.span[k : k + 2].all()
    assert np.abs(placed[k : k + 2, 2]).max() < 0.004


def test_a_sole_through_the_floor_is_lifted_onto_it():
    _, ankle, ball, sole, contact = stance()
    found = held(ankle, ball, sole - 0.02, contact)
    assert np.allclose(found.move[contact, 1], 0.02 - hold.SINK)
    assert (sole - 0.02 + found.move[:, 1])[contact].min() >= -hold.SINK - 1e-12


def test_the_hold_eases_out_as_the_foot_lifts_without_a_pop():
    t, ankle, ball, sole, contact = stance()
    offset = np.where(t > 0.3, 0.04, 0.0)  # the phone has the foot 4 cm off after landing
    found = held(ankle + offset[:, None] * [0, 0, 1], ball, sole, contact)
    eased, yaw = hold.eased(found, found.move, FPS)
    # the step per frame is the ease's, never the whole 4 cm at once
    width = hold.BLEND * FPS
    assert np.abs(np.diff(eased[:, 2])).max() < 0.04 * 2.0 / width
    after = t > 1.1 + hold.BLEND + 2 / FPS
    assert np.abs(eased[after]).max() == 0.0 and np.abs(yaw[after]).max() == 0.0


def test_the_held_heading_lets_a_real_turn_go_smoothly():
    off = np.radians(np.linspace(-40, 40, 801))
    yaw, near = hold.held_heading(off)
    shown = off + yaw
    turn = np.degrees(hold.TURN)
    inside = np.abs(np.degrees(off)) <= turn
    assert np.abs(shown[inside]).max() < 1e-12 and near[inside].all()
    outside = np.abs(np.degrees(off)) >= 2 * turn
    assert np.abs(yaw[outside]).max() < 1e-12 and not near[outside].any()
    assert np.abs(np.diff(shown)).max() < 3 * np.diff(off).max()  # continuous


def test_despiking_takes_out_a_two_frame_jump_and_keeps_smooth_motion():
    t = np.arange(100) / FPS  # a foot creeping and dragging as it stands: under 0.3 m/s
    smooth = np.stack([0.05 * np.sin(3 * t), 0.01 * t, 0.2 * t], -1)
    assert np.abs(hold.despiked(smooth) - smooth).max() < 3e-4
    spiked = smooth.copy()
    spiked[40:42] += 0.07
    assert np.abs(hold.despiked(spiked) - smooth).max() < 0.01  # of 7 cm


# ---- the easing helpers in model.signals ----------------------------------------------


def test_smoothstep_is_flat_at_both_ends():
    u = np.linspace(-0.5, 1.5, 201)
    s = smoothstep(u)
    assert s.min() == 0.0 and s.max() == 1.0
    assert smoothstep(np.array([0.5]))[0] == pytest.approx(0.5)
    assert np.diff(s)[np.abs(u[:-1] - 0.0) < 0.02].max() < 1e-3  # no slope at 0


def test_edge_weights_fall_from_the_runs_over_their_width():
    mask = np.zeros(30, dtype=bool)
    mask[10:15] = True
    weight, nearest = edge_weights(mask, 4)
    # nothing from ``width`` frames out, rising strictly to the run
    assert (weight[mask] == 1).all() and weight[:7].max() == 0 and weight[18:].max() == 0
    assert np.all(np.diff(weight[6:11]) > 0) and np.all(np.diff(weight[14:19]) < 0)
    assert nearest[7] == 10 and nearest[17] == 14
    assert (edge_weights(np.zeros(5, bool), 3)[1] == -1).all()


def test_edge_ease_carries_the_edge_value_out_and_nothing_else():
    mask = np.zeros(20, dtype=bool)
    mask[5:10] = True
    values = np.arange(20, dtype=float)[:, None] * [1.0, -1.0]
    out = edge_ease(values, mask, 3)
    assert np.array_equal(out[mask], values[mask])
    assert np.allclose(out[3] / out[3, 0], [1, -1]) and 0 < out[3, 0] < 5  # eased edge 5
    assert 0 < out[11, 0] < 9 and out[15:].max() == 0 and out[:1].max() == 0


# ---- a standing foot whose ankle bobs (a Kinect's): held flat throughout ----------------


def _standing_foot(seconds: float, bob: float, roll: float, fps: float = 30.0):
    """A foot standing still for ``seconds``: its ball on the floor at z = 0.13, its ankle
    bobbing ``bob`` m up and down (an estimator's wobble) and, over the middle third,
    moving ``roll`` m forward across the floor as a heel rising about the ball does."""
    frames = int(seconds * fps)
    t = np.arange(frames) / fps
    ankle = np.zeros((frames, 3))
    ankle[:, 1] = 0.07 + 0.5 * bob * (1 - np.cos(2 * np.pi * 0.8 * t))
    middle = np.clip((t - seconds / 3) / (seconds / 3), 0.0, 1.0)
    ankle[:, 2] = roll * np.sin(np.pi * middle) ** 2
    ball = np.tile([0.0, 0.0, 0.13], (frames, 1))
    sole = np.zeros(frames)
    contact = np.ones(frames, dtype=bool)
    return ankle, ball, sole, contact, np.zeros(frames, dtype=bool)


def test_a_standing_foot_whose_ankle_only_bobs_is_held_flat():
    """7 cm of vertical wobble over a still foot is not a heel rising: the ankle is held on
    its spot for the whole stance (held by the ball, it slid 3.5 cm on a Kinect take)."""
    held = hold.hold_foot(*_standing_foot(3.0, bob=0.07, roll=0.005), noise=0.001, fps=30.0)
    assert held.span.all() and held.flat.all()
    assert np.abs(held.move[:, [0, 2]]).max() < 0.01  # the ankle kept where it stands


def test_a_standing_foot_that_rolls_onto_its_ball_is_held_by_the_ball():
    """The same stance with the heel truly up (the ankle rolling 4 cm over the ball) is
    held by its ball while it is up."""
    held = hold.hold_foot(*_standing_foot(3.0, bob=0.07, roll=0.04), noise=0.001, fps=30.0)
    assert held.span.all() and not held.flat.all()
