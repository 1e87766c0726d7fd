"""The whole humanoid table (issue 30): beyond the retargeter's 21 body roles, the upper
chest, jaw, eyes and three bones a finger, found by each naming scheme, with Unity's
split of a Mixamo spine (Spine1 the chest, Spine2 the upper chest)."""

from __future__ import annotations

import numpy as np

from motionconv.body.humanoid import HUMANOID_PARENT, HUMANOID_ROLES, humanoid_roles, parent_role
from motionconv.body.schemes import ROLES
from motionconv.model import Skeleton


def chain_skeleton(names_parents: list[tuple[str, str | None]]) -> Skeleton:
    names = [n for n, _ in names_parents]
    parents = np.array([-1 if p is None else names.index(p) for _, p in names_parents])
    rng = np.random.default_rng(0)
    offsets = rng.normal(scale=0.1, size=(len(names), 3))
    offsets[:, 1] -= 0.05  # every bone a little down: none of zero length
    return Skeleton(
        names=tuple(names),
        parents=parents,
        rest_translations=offsets,
        rest_rotations=np.tile([0.0, 0, 0, 1], (len(names), 1)),
    )


def mixamo() -> Skeleton:
    joints = [("mixamorig:Hips", None)]
    up = "mixamorig:Hips"
    for n in ("Spine", "Spine1", "Spine2", "Neck", "Head"):
        joints.append((f"mixamorig:{n}", up))
        up = f"mixamorig:{n}"
    joints += [("mixamorig:LeftEye", "mixamorig:Head"), ("mixamorig:RightEye", "mixamorig:Head")]
    for side in ("Left", "Right"):
        up = "mixamorig:Spine2"
        for n in ("Shoulder", "Arm", "ForeArm", "Hand"):
            joints.append((f"mixamorig:{side}{n}", up))
            up = f"mixamorig:{side}{n}"
        for finger in ("Thumb", "Index", "Middle", "Ring", "Pinky"):
            up = f"mixamorig:{side}Hand"
            for k in (1, 2, 3, 4):  # the fourth is the tip's joint: no role
                joints.append((f"mixamorig:{side}Hand{finger}{k}", up))
                up = f"mixamorig:{side}Hand{finger}{k}"
        up = "mixamorig:Hips"
        for n in ("UpLeg", "Leg", "Foot", "ToeBase", "Toe_End"):
            joints.append((f"mixamorig:{side}{n}", up))
            up = f"mixamorig:{side}{n}"
    return chain_skeleton(joints)


def test_a_mixamo_rig_has_54_humanoid_bones_its_spine_split_as_unity_splits_it():
    sk = mixamo()
    roles = humanoid_roles(sk)
    named = {r: sk.names[j] for r, j in roles.items()}
    assert len(roles) == 54
    assert named["spine"] == "mixamorig:Spine"
    assert named["chest"] == "mixamorig:Spine1"
    assert named["upperChest"] == "mixamorig:Spine2"
    assert named["leftThumbProximal"] == "mixamorig:LeftHandThumb1"
    assert named["rightLittleDistal"] == "mixamorig:RightHandPinky3"
    assert named["leftEye"] == "mixamorig:LeftEye"
    assert list(roles) == [r for r in HUMANOID_ROLES if r in roles]  # parents first


def test_unity_names_and_a_rig_without_fingers():
    joints = [("Hips", None), ("Spine", "Hips"), ("Chest", "Spine"), ("Neck", "Chest")]
    joints += [("Head", "Neck")]
    for side in ("Left", "Right"):
        joints += [
            (f"{side}Shoulder", "Chest"),
            (f"{side}UpperArm", f"{side}Shoulder"),
            (f"{side}LowerArm", f"{side}UpperArm"),
            (f"{side}Hand", f"{side}LowerArm"),
            (f"{side}IndexProximal", f"{side}Hand"),
            (f"{side}UpperLeg", "Hips"),
            (f"{side}LowerLeg", f"{side}UpperLeg"),
            (f"{side}Foot", f"{side}LowerLeg"),
        ]
    sk = chain_skeleton(joints)
    roles = humanoid_roles(sk)
    assert {sk.names[j] for j in roles.values()} == set(sk.names)
    assert "upperChest" not in roles and sk.names[roles["chest"]] == "Chest"
    # with no upper chest, the shoulders and the neck hang from the chest
    assert parent_role("leftShoulder", roles) == "chest" and parent_role("neck", roles) == "chest"
    assert parent_role("leftIndexProximal", roles) == "leftHand"


def test_the_table_keeps_the_retargeters_roles_and_parents_every_bone():
    assert set(ROLES) <= set(HUMANOID_ROLES) and len(HUMANOID_ROLES) == 55
    for role in HUMANOID_ROLES:
        up = HUMANOID_PARENT[role]
        assert up is None or HUMANOID_ROLES.index(up) < HUMANOID_ROLES.index(role)
