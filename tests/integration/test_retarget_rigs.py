"""The rigs people own, by their naming schemes: each is recognised (every role found) and
driven (the role chains point where the source's do), including rigs with a root under
the hips, twist bones, split limbs and more or fewer spine joints than the source.

The rigs are built here from the vendors' published joint names (typed in, not taken from
the code under test), placed on the ARKit skeleton's rest pose, with joint frames of their
own.
"""

from __future__ import annotations

import numpy as np
import pytest

from motionconv import Skeleton, ops, retarget
from motionconv import rotations as rot
from motionconv.body.roles import match_roles
from motionconv.body.schemes import ROLES

from ..support import EXAMPLE, bone_angles, read, reshaped

BASE = read(EXAMPLE, joints="all")
_R0, _P0 = ops.rest_world(BASE.skeleton)


def at(joint: str, to: str | None = None, t: float = 0.0) -> np.ndarray:
    """A rest position on the ARKit skeleton: a joint, or ``t`` of the way to another."""
    p = _P0[BASE.skeleton.index(joint)]
    return p if to is None else p + t * (_P0[BASE.skeleton.index(to)] - p)


def parents_first(joints: list[tuple[str, str | None, np.ndarray]]) -> list:
    """The joints reordered so every parent comes before its children."""
    order, placed = [], set()
    while len(order) < len(joints):
        for j in joints:
            if j[0] not in placed and (j[1] is None or j[1] in placed):
                order.append(j)
                placed.add(j[0])
    return order


def build(joints: list[tuple[str, str | None, np.ndarray]], seed: int) -> Skeleton:
    """A skeleton from (name, parent name, rest world position), given joint frames."""
    names = [n for n, _, _ in joints]
    parents = np.array([names.index(p) if p else -1 for _, p, _ in joints])
    world = np.array([pos for _, _, pos in joints], dtype=np.float64)
    local = world - np.where(parents[:, None] >= 0, world[np.maximum(parents, 0)], 0.0)
    plain = Skeleton(
        names=tuple(names),
        parents=parents,
        rest_translations=local,
        rest_rotations=rot.identity_quaternions((len(names),)),
    )
    return reshaped(plain, seed=seed)


def humanoid_rig(
    hips: str,
    spine: list[str],
    neck: list[str],
    head: str,
    side: dict[str, str],
    seed: int,
    extras: list[tuple[str, str, np.ndarray]] = (),
    root: str | None = None,
) -> Skeleton:
    """Hips, a spine of any length (the last joint the chest), a neck of any length, the
    head, and both sides' limbs, named by ``side`` templates ({S}: L/R, {Side}: Left/Right,
    {s}: l/r, {side}: left/right)."""
    fill = {
        "left": {"S": "L", "Side": "Left", "s": "l", "side": "left"},
        "right": {"S": "R", "Side": "Right", "s": "r", "side": "right"},
    }
    joints = []
    if root:
        joints.append((root, None, at("hips_joint") * [1, 0, 1]))
    joints.append((hips, root, at("hips_joint")))
    up = hips
    for k, name in enumerate(spine):  # spread from spine_1 to spine_7
        joints.append((name, up, at("spine_1_joint", "spine_7_joint", k / max(len(spine) - 1, 1))))
        up = name
    chest = up
    for k, name in enumerate(neck):
        joints.append((name, up, at("neck_1_joint", "head_joint", k / len(neck))))
        up = name
    joints.append((head, up, at("head_joint")))
    for s in ("left", "right"):
        n = {part: template.format(**fill[s]) for part, template in side.items()}
        joints += [
            (n["shoulder"], chest, at(f"{s}_shoulder_1_joint")),
            (n["upper_arm"], n["shoulder"], at(f"{s}_arm_joint")),
            (n["forearm"], n["upper_arm"], at(f"{s}_forearm_joint")),
            (n["hand"], n["forearm"], at(f"{s}_hand_joint")),
            (n["thigh"], hips, at(f"{s}_upLeg_joint")),
            (n["shin"], n["thigh"], at(f"{s}_leg_joint")),
            (n["foot"], n["shin"], at(f"{s}_foot_joint")),
        ]
        if "toes" in n:
            joints.append((n["toes"], n["foot"], at(f"{s}_toes_joint")))
    for name, parent, pos in extras:
        joints.append((name, parent, pos))
    return build(parents_first(joints), seed)


MIXAMO_SIDE = {
    "shoulder": "mixamorig:{Side}Shoulder",
    "upper_arm": "mixamorig:{Side}Arm",
    "forearm": "mixamorig:{Side}ForeArm",
    "hand": "mixamorig:{Side}Hand",
    "thigh": "mixamorig:{Side}UpLeg",
    "shin": "mixamorig:{Side}Leg",
    "foot": "mixamorig:{Side}Foot",
    "toes": "mixamorig:{Side}ToeBase",
}

RIGS = {
    "Mixamo": lambda: humanoid_rig(
        "mixamorig:Hips",
        ["mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Spine2"],
        ["mixamorig:Neck"],
        "mixamorig:Head",
        MIXAMO_SIDE,
        seed=11,
    ),
    "CMU": lambda: humanoid_rig(  # the ASF/AMC names
        "root",
        ["lowerback", "upperback", "thorax"],
        ["lowerneck", "upperneck"],
        "head",
        {
            "shoulder": "{s}clavicle",
            "upper_arm": "{s}humerus",
            "forearm": "{s}radius",
            "hand": "{s}wrist",
            "thigh": "{s}femur",
            "shin": "{s}tibia",
            "foot": "{s}foot",
            "toes": "{s}toes",
        },
        seed=12,
    ),
    "MakeHuman": lambda: humanoid_rig(  # the default skeleton
        "root",
        ["spine05", "spine04", "spine03", "spine02", "spine01"],
        ["neck01", "neck02", "neck03"],
        "head",
        {
            "shoulder": "clavicle.{S}",
            "upper_arm": "upperarm01.{S}",
            "forearm": "lowerarm01.{S}",
            "hand": "wrist.{S}",
            "thigh": "upperleg01.{S}",
            "shin": "lowerleg01.{S}",
            "foot": "foot.{S}",
            "toes": "toe1-1.{S}",
        },
        seed=13,
    ),
    "Rokoko": lambda: humanoid_rig(
        "Hips",
        ["Spine1", "Spine2", "Spine3", "Spine4"],
        ["Neck"],
        "Head",
        {
            "shoulder": "{Side}Shoulder",
            "upper_arm": "{Side}Arm",
            "forearm": "{Side}ForeArm",
            "hand": "{Side}Hand",
            "thigh": "{Side}Thigh",
            "shin": "{Side}Shin",
            "foot": "{Side}Foot",
            "toes": "{Side}Toe",
        },
        seed=14,
    ),
    "Xsens": lambda: humanoid_rig(
        "Pelvis",
        ["L5", "L3", "T12", "T8"],
        ["Neck"],
        "Head",
        {
            "shoulder": "{Side}Shoulder",
            "upper_arm": "{Side}UpperArm",
            "forearm": "{Side}ForeArm",
            "hand": "{Side}Hand",
            "thigh": "{Side}UpperLeg",
            "shin": "{Side}LowerLeg",
            "foot": "{Side}Foot",
            "toes": "{Side}Toe",
        },
        seed=15,
    ),
    "Perception Neuron": lambda: humanoid_rig(
        "Hips",
        ["Spine", "Spine1", "Spine2", "Spine3"],
        ["Neck", "Neck1"],
        "Head",
        {
            "shoulder": "{Side}Shoulder",
            "upper_arm": "{Side}Arm",
            "forearm": "{Side}ForeArm",
            "hand": "{Side}Hand",
            "thigh": "{Side}UpLeg",
            "shin": "{Side}Leg",
            "foot": "{Side}Foot",
        },
        seed=16,
    ),
    "VRM": lambda: humanoid_rig(  # VRoid Studio's node names
        "J_Bip_C_Hips",
        ["J_Bip_C_Spine", "J_Bip_C_Chest", "J_Bip_C_UpperChest"],
        ["J_Bip_C_Neck"],
        "J_Bip_C_Head",
        {
            "shoulder": "J_Bip_{S}_Shoulder",
            "upper_arm": "J_Bip_{S}_UpperArm",
            "forearm": "J_Bip_{S}_LowerArm",
            "hand": "J_Bip_{S}_Hand",
            "thigh": "J_Bip_{S}_UpperLeg",
            "shin": "J_Bip_{S}_LowerLeg",
            "foot": "J_Bip_{S}_Foot",
            "toes": "J_Bip_{S}_ToeBase",
        },
        seed=17,
    ),
    "VRM humanoid names": lambda: humanoid_rig(
        "hips",
        ["spine", "chest", "upperChest"],
        ["neck"],
        "head",
        {
            "shoulder": "{side}Shoulder",
            "upper_arm": "{side}UpperArm",
            "forearm": "{side}LowerArm",
            "hand": "{side}Hand",
            "thigh": "{side}UpperLeg",
            "shin": "{side}LowerLeg",
            "foot": "{side}Foot",
            "toes": "{side}Toes",
        },
        seed=18,
    ),
    "Unreal": lambda: humanoid_rig(  # UE5's mannequin: a root on the floor, twist bones
        "pelvis",
        ["spine_01", "spine_02", "spine_03", "spine_04", "spine_05"],
        ["neck_01", "neck_02"],
        "head",
        {
            "shoulder": "clavicle_{s}",
            "upper_arm": "upperarm_{s}",
            "forearm": "lowerarm_{s}",
            "hand": "hand_{s}",
            "thigh": "thigh_{s}",
            "shin": "calf_{s}",
            "foot": "foot_{s}",
            "toes": "ball_{s}",
        },
        seed=19,
        root="root",
        extras=[
            (f"{name}_{s}", f"{parent}_{s}", at(f"{side}_{a}", f"{side}_{b}", t))
            for s, side in (("l", "left"), ("r", "right"))
            for name, parent, a, b, t in (
                ("upperarm_twist_01", "upperarm", "arm_joint", "forearm_joint", 0.3),
                ("lowerarm_twist_01", "lowerarm", "forearm_joint", "hand_joint", 0.7),
                ("thigh_twist_01", "thigh", "upLeg_joint", "leg_joint", 0.3),
            )
        ]
        + [("ik_foot_root", "root", at("hips_joint") * [1, 0, 1])],
    ),
    "Rigify": lambda: _rigify(),
}


def _rigify() -> Skeleton:
    """A generated Rigify rig's deform bones: the limbs split in two (``.001``), the
    hips bone called ``spine``."""
    rig = humanoid_rig(
        "DEF-spine",
        ["DEF-spine.001", "DEF-spine.002", "DEF-spine.003"],
        ["DEF-spine.004", "DEF-spine.005"],
        "DEF-spine.006",
        {
            "shoulder": "DEF-shoulder.{S}",
            "upper_arm": "DEF-upper_arm.{S}",
            "forearm": "DEF-forearm.{S}",
            "hand": "DEF-hand.{S}",
            "thigh": "DEF-thigh.{S}",
            "shin": "DEF-shin.{S}",
            "foot": "DEF-foot.{S}",
            "toes": "DEF-toe.{S}",
        },
        seed=20,
    )
    # split each long bone: X.001 half-way along X, and X's child moves under X.001
    _, p0 = ops.rest_world(rig)
    names, parents = list(rig.names), list(rig.parents)
    world = list(p0)
    for side in ("L", "R"):
        for bone, child in (("upper_arm", "forearm"), ("forearm", "hand"), ("thigh", "shin")):
            b, c = names.index(f"DEF-{bone}.{side}"), names.index(f"DEF-{child}.{side}")
            names.append(f"DEF-{bone}.{side}.001")
            parents.append(b)
            world.append((p0[b] + p0[c]) / 2)
            parents[c] = len(names) - 1
    joints = [(n, names[p] if p >= 0 else None, w) for n, p, w in zip(names, parents, world)]
    return build(parents_first(joints), seed=21)


@pytest.mark.parametrize("scheme", sorted(RIGS))
def test_every_scheme_is_recognised_and_driven(scheme):
    rig = RIGS[scheme]()
    match = match_roles(rig)
    wanted = set(ROLES) - ({"leftToes", "rightToes"} if scheme == "Perception Neuron" else set())
    assert set(match.roles) == wanted, sorted(wanted - set(match.roles))
    if scheme not in ("Perception Neuron", "VRM humanoid names"):  # same names as others
        assert match.scheme == scheme
    out = retarget(BASE, rig, ik=False)  # bone directions alone (planted legs: test_feet)
    angles = bone_angles(BASE, out)
    assert len(angles) >= 13 and max(angles.values()) < 2.0, angles


def test_joints_outside_the_roles_keep_their_rest_relative_to_their_parents():
    """Unreal's root stays on the floor, its twist and IK bones ride with their parents."""
    rig = RIGS["Unreal"]()
    out = retarget(BASE, rig)
    for name in ("root", "ik_foot_root", "upperarm_twist_01_l", "thigh_twist_01_r"):
        j = rig.index(name)
        assert np.abs(rot.quat_angle(out.rotations[:, j], rig.rest_rotations[j])).max() < 1e-9
        assert np.abs(out.translations[:, j] - rig.rest_translations[j]).max() < 1e-12
