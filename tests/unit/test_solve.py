"""Rotations solved from joint positions: recorded joints come back, twists never flip."""

from __future__ import annotations

import numpy as np
import pytest

from motionconv import ops
from motionconv import rotations as rot
from motionconv.model import Skeleton
from motionconv.model.solve import CLEARLY_BENT_DEGREES, solve_rotations
from motionconv_arkit.skeleton import builtin
from motionconv_arkit.synthetic import Performance

# The joints a positions-only iPhone recorder stores (and the root, at the model origin).
RECORDED = [0, 3, 4, 8, 9, 18, 19, 20, 21, 22, 47, 51, 63, 64, 65, 66]


def model_positions(perf: Performance, times: np.ndarray) -> np.ndarray:
    return perf.model(times)[1]


def solved_positions(skeleton: Skeleton, local: np.ndarray, root_pos: np.ndarray) -> np.ndarray:
    trans = np.broadcast_to(skeleton.rest_translations, (*local.shape[:2], 3)).copy()
    trans[:, 0] = root_pos
    return ops.compose_world(skeleton.parents, local, trans)[1]


def test_every_recorded_joint_lands_on_its_position():
    perf = Performance(seed=3, hips_still=True)
    sk = builtin().skeleton()
    times = perf.start + np.arange(600) / 60
    truth = model_positions(perf, times)
    positions = np.full_like(truth, np.nan)
    positions[:, RECORDED] = truth[:, RECORDED]
    local = solve_rotations(sk, positions, RECORDED, rot.identity_quaternions((len(times),)))
    got = solved_positions(sk, local, truth[:, 0])
    err = np.linalg.norm(got[:, RECORDED] - truth[:, RECORDED], axis=-1)
    assert err.max() < 1e-9, f"{err.max():.3g} m"


def test_joints_nothing_determines_keep_their_rest_rotation():
    perf = Performance(seed=4, hips_still=True)
    sk = builtin().skeleton()
    times = perf.start + np.arange(50) / 60
    positions = model_positions(perf, times)
    local = solve_rotations(sk, positions, RECORDED)
    for name in ("left_hand_joint", "right_foot_joint", "head_joint", "left_handIndex_1_joint"):
        j = sk.index(name)
        assert np.allclose(np.abs(np.sum(local[:, j] * sk.rest_rotations[j], axis=-1)), 1.0)


def _leg() -> Skeleton:
    """Hips (root), thigh, shin, foot: bones along -Y, the knee's rest bend 10 degrees."""
    knee_rest = rot.axis_angle_to_quat(np.array([1.0, 0, 0]), np.radians(-10.0))
    return Skeleton(
        names=("hips", "thigh", "shin", "foot"),
        parents=np.array([-1, 0, 1, 2]),
        rest_translations=np.array(
            [[0, 1, 0], [0.1, 0, 0], [0, -0.45, 0], [0, -0.42, 0]], dtype=float
        ),
        rest_rotations=np.stack(
            [
                rot.identity_quaternions(),
                rot.identity_quaternions(),
                knee_rest,
                rot.identity_quaternions(),
            ]
        ),
    )


def _leg_motion(frames: int) -> tuple[np.ndarray, np.ndarray]:
    """True local rotations: the thigh swings forward and sideways, the knee bends, goes
    straight, over-straightens by 4 degrees, bends again and ends straight."""
    s = np.linspace(0.0, 1.0, frames)
    knee = np.radians(
        -15.0 * (1 + np.cos(3 * np.pi * s)) + 4.0 * np.exp(-(((s - 1 / 3) / 0.03) ** 2))
    )
    thigh = rot.quat_multiply(
        rot.axis_angle_to_quat(np.array([1.0, 0, 0]), np.radians(40 * np.sin(2 * np.pi * s))),
        rot.axis_angle_to_quat(np.array([0, 0, 1.0]), np.radians(15 * np.sin(np.pi * s))),
    )
    local = np.tile(rot.identity_quaternions(), (frames, 4, 1))
    local[:, 1] = thigh
    local[:, 2] = rot.axis_angle_to_quat(np.array([1.0, 0, 0]), knee)
    return local, knee


@pytest.mark.parametrize("frames", [400])
def test_a_knee_that_straightens_and_over_straightens_never_spins(frames):
    sk = _leg()
    true_local, knee = _leg_motion(frames)
    assert (knee > 0).any() and (np.abs(knee) < np.radians(0.5)).any()  # the cases exist
    trans = np.broadcast_to(sk.rest_translations, (frames, 4, 3))
    true_rot, true_pos = ops.compose_world(sk.parents, true_local, trans)
    local = solve_rotations(sk, true_pos, [0, 2, 3])
    world_rot, world_pos = ops.compose_world(sk.parents, local, trans)
    assert np.abs(world_pos - true_pos).max() < 1e-9
    # While the knee is clearly bent its plane gives the thigh's and shin's twist exactly;
    # while it is straight the twist is held (positions cannot tell it), never flipped.
    bent = np.abs(knee) > np.radians(CLEARLY_BENT_DEGREES)
    for j in (1, 2):
        err = np.degrees(rot.quat_angle(world_rot[:, j], true_rot[:, j]))
        assert err[bent].max() < 0.01, f"{sk.names[j]}: {err[bent].max():.3f} degrees off"
        assert err.max() < 3.0, f"{sk.names[j]}: {err.max():.3f} degrees off"
        step = np.degrees(rot.quat_angle(world_rot[1:, j], world_rot[:-1, j]))
        true_step = np.degrees(rot.quat_angle(true_rot[1:, j], true_rot[:-1, j]))
        assert step.max() < true_step.max() + 0.5


def test_a_straight_limb_with_noise_holds_its_twist():
    sk = _leg()
    frames = 300
    local = np.tile(rot.identity_quaternions(), (frames, 4, 1))  # straight leg, still thigh
    local[:, 2] = rot.identity_quaternions()
    local[:100, 2] = rot.axis_angle_to_quat(np.array([1.0, 0, 0]), np.radians(-30.0))
    trans = np.broadcast_to(sk.rest_translations, (frames, 4, 3))
    _, pos = ops.compose_world(sk.parents, local, trans)
    noisy = pos + np.random.default_rng(0).normal(scale=2e-5, size=pos.shape)
    noisy[:, 0] = pos[:, 0]
    world_rot, _ = ops.compose_world(sk.parents, solve_rotations(sk, noisy, [0, 2, 3]), trans)
    step = np.degrees(rot.quat_angle(world_rot[101:, 1], world_rot[100:-1, 1]))
    assert step.max() < 0.5  # noise on a straight leg does not turn the thigh about itself
