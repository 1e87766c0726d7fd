"""The retarget's world pose: placing joints from their parents agrees with forward
kinematics, and a step hands on a new pose instead of changing the one it was given."""

from __future__ import annotations

import numpy as np
import pytest

from motionconv.body.pose import WorldPose
from motionconv.model import Motion, Skeleton, ops
from motionconv.model import rotations as rot


def chain() -> Motion:
    """Four joints in a line, each turned about its own axis every frame."""
    skeleton = Skeleton(
        names=("a", "b", "c", "d"),
        parents=np.array([-1, 0, 1, 1]),
        rest_translations=np.array([[0, 1, 0], [0, 0.5, 0], [0.2, 0.3, 0], [-0.1, 0, 0.4]]),
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (4, 1)),
    )
    frames = 5
    rng = np.random.default_rng(0)
    q = rot.normalize(rng.normal(size=(frames, 4, 4)))
    t = np.broadcast_to(skeleton.rest_translations, (frames, 4, 3)).copy()
    return Motion(skeleton=skeleton, fps=30.0, rotations=q, translations=t)


def test_placing_joints_from_their_parents_is_forward_kinematics():
    motion = chain()
    world_pos, world_rot = ops.forward_kinematics(motion)
    posed = WorldPose({j: world_rot[:, j] for j in range(4)}, {0: world_pos[:, 0]})
    placed = posed.placed(motion.skeleton, [1, 2, 3])
    for j in range(4):
        assert np.abs(placed.pos[j] - world_pos[:, j]).max() < 1e-12
    assert set(posed.pos) == {0}  # the pose it came from is as it was


def test_a_pose_is_not_changed_in_place():
    posed = WorldPose({0: rot.identity_quaternions((2,))}, {0: np.zeros((2, 3))})
    with pytest.raises(TypeError):
        posed.rot[0] = rot.identity_quaternions((2,))
    turn = rot.axis_angle_to_quat(np.array([0.0, 1.0, 0.0]), np.array([0.5, 0.5]))
    turned = posed.turned([0], turn).lifted(0.25)
    assert np.array_equal(posed.rot[0], rot.identity_quaternions((2,)))
    assert np.array_equal(posed.pos[0], np.zeros((2, 3)))
    assert np.allclose(turned.pos[0][:, 1], 0.25) and np.allclose(turned.rot[0], turn)
