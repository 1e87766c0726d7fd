"""Issue 30, played without ``--rig``: a receiver's avatar stands in a T-pose when it is
sent no rotation (VRM 0.x normalized bones: arms straight out to the sides, legs straight
down), so what it shows is each received rotation applied to that T-pose. A source that
rests in an A-pose, or a T-pose that is not quite one, must still have its arms and legs
shown where it holds them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motionconv import ops
from motionconv.plugin_api import humanoid_roles

from ...support import (
    MIXAMO_NAMED,
    first_frames,
    on_skeleton,
    read,
    require_module,
    reshaped_with_turns,
)
from .loopback import unity_parent, unity_to_model

require_module("pythonosc")

from motionconv_vmc.performance import on_humanoid, perform  # noqa: E402

# The limb bones a T-pose holds straight, by the HumanBodyBones names VMC sends: (bone, the
# bone it points at, which way it points in the T-pose).
LIMBS = [
    (f"{side}{bone}", f"{side}{toward}", way)
    for side in ("Left", "Right")
    for bone, toward, way in (
        ("UpperArm", "LowerArm", "out"),
        ("LowerArm", "Hand", "out"),
        ("UpperLeg", "LowerLeg", "down"),
        ("LowerLeg", "Foot", "down"),
    )
]


def t_pose_avatar_shows(sent, left: np.ndarray) -> dict[str, np.ndarray]:
    """Per limb bone (F, 3), the way it points on a T-pose avatar given the received local
    rotations: each bone's world rotation chained down its humanoid parents (the spec's
    hierarchy, the model's axes), applied to the way the bone points at rest."""
    bones = list(sent.bones)
    _, local = unity_to_model(sent.positions, sent.rotations)
    world: dict[str, Rotation] = {}
    for k, bone in enumerate(bones):
        up = unity_parent(bone, bones)
        r = Rotation.from_quat(local[:, k])
        world[bone] = r if up is None else world[up] * r
    down = np.array([0.0, -1.0, 0.0])
    return {
        bone: world[bone].apply(down if way == "down" else left if "Left" in bone else -left)
        for bone, _, way in LIMBS
    }


def angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, axis=-1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.mark.parametrize("arms_down", [0.0, 40.0])
def test_a_t_pose_avatar_shows_the_sources_arms_and_legs_whatever_its_rest(arms_down):
    take = first_frames(read(MIXAMO_NAMED), 40)
    # the same world motion on a skeleton resting with its arms lowered (an A-pose) and
    # joint frames of its own
    rest, turns = reshaped_with_turns(take.skeleton, seed=3, arms_down=arms_down)
    source = on_skeleton(take, rest, turns)
    roles = humanoid_roles(source.skeleton, source.meta)
    at_rest = ops.rest_world(source.skeleton)[1]
    left = at_rest[roles["leftUpperLeg"]] - at_rest[roles["rightUpperLeg"]]
    left[1] = 0.0
    left /= np.linalg.norm(left)  # the avatar faces the way the source rests facing
    shown = t_pose_avatar_shows(perform(on_humanoid(source)), left)
    world = ops.forward_kinematics(source)[0]
    for bone, toward, _way in LIMBS:
        role, end = (name[0].lower() + name[1:] for name in (bone, toward))
        held = world[:, roles[end]] - world[:, roles[role]]
        off = angles(shown[bone], held).max()
        # arms and legs alike, as the source holds them (no planted-foot IK moves the
        # source's own humanoid: it moved the legs by up to 4 degrees); before the rest
        # was straightened, walk01's own slightly bent knees showed 8-10 degrees off, its
        # arms 3-6, and the A-pose's arms 40
        assert off < 0.5, (bone, off)
