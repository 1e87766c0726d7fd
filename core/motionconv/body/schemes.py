"""The humanoid role set and the naming schemes rigs use for it (data tables).

One role set (VRM's humanoid bone names, the ones game engines share) and, per scheme,
the joint names that play each role. ``roles`` matches a skeleton against them.
"""

from __future__ import annotations

import re

_SIDED = ("Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes")
ROLES: tuple[str, ...] = ("hips", "spine", "chest", "neck", "head") + tuple(
    f"{side}{part}" for side in ("left", "right") for part in _SIDED
)
_PARENT_PART = {
    "Shoulder": "chest",
    "UpperArm": "Shoulder",
    "LowerArm": "UpperArm",
    "Hand": "LowerArm",
    "UpperLeg": "hips",
    "LowerLeg": "UpperLeg",
    "Foot": "LowerLeg",
    "Toes": "Foot",
}


def _role_parents() -> dict[str, str | None]:
    parents: dict[str, str | None] = {"hips": None, "spine": "hips", "chest": "spine"}
    parents.update(neck="chest", head="neck")
    for side in ("left", "right"):
        for part, up in _PARENT_PART.items():
            parents[f"{side}{part}"] = up if up[0].islower() else f"{side}{up}"
    return parents


ROLE_PARENT: dict[str, str | None] = _role_parents()
_ROLE_BY_KEY = {r.lower(): r for r in ROLES}
# The meta key under which a reader puts the roles a file declares (role -> joint name):
# a VRM avatar's or animation's humanoid bones. They win over the name table.
HUMANOID_KEY = "humanoid:roles"

# Each scheme: role -> joint name(s). Capitalised keys are sided parts, written once with
# {Side} (Left), {side} (left), {S} (L) or {s} (l) standing for the side.
SCHEMES: dict[str, dict[str, str | tuple[str, ...]]] = {
    "ARKit": {
        "hips": "hips_joint",
        "spine": "spine_1_joint",
        "chest": "spine_7_joint",
        "neck": "neck_1_joint",
        "head": "head_joint",
        "Shoulder": "{side}_shoulder_1_joint",
        "UpperArm": "{side}_arm_joint",
        "LowerArm": "{side}_forearm_joint",
        "Hand": "{side}_hand_joint",
        "UpperLeg": "{side}_upLeg_joint",
        "LowerLeg": "{side}_leg_joint",
        "Foot": "{side}_foot_joint",
        "Toes": "{side}_toes_joint",
    },
    "Mixamo": {
        "hips": "Hips",
        "spine": "Spine",
        "chest": "Spine2",
        "neck": "Neck",
        "head": "Head",
        "Shoulder": "{Side}Shoulder",
        "UpperArm": "{Side}Arm",
        "LowerArm": "{Side}ForeArm",
        "Hand": "{Side}Hand",
        "UpperLeg": "{Side}UpLeg",
        "LowerLeg": "{Side}Leg",
        "Foot": "{Side}Foot",
        "Toes": "{Side}ToeBase",
    },
    "CMU": {  # the cgspeed BVH conversion's names, and the ASF/AMC originals
        "hips": ("Hips", "root"),
        "spine": ("LowerBack", "lowerback"),
        "chest": ("Spine1", "thorax"),
        "neck": ("Neck", "lowerneck"),
        "head": "Head",
        "Shoulder": ("{Side}Shoulder", "{s}clavicle"),
        "UpperArm": ("{Side}Arm", "{s}humerus"),
        "LowerArm": ("{Side}ForeArm", "{s}radius"),
        "Hand": ("{Side}Hand", "{s}wrist"),
        "UpperLeg": ("{Side}UpLeg", "{s}femur"),
        "LowerLeg": ("{Side}Leg", "{s}tibia"),
        "Foot": ("{Side}Foot", "{s}foot"),
        "Toes": ("{Side}ToeBase", "{s}toes"),
    },
    "MakeHuman": {  # the BVH rig of MakeHuman's animations, and the default skeleton
        "hips": ("Root", "root"),
        "spine": ("Spine1", "spine05"),
        "chest": ("Spine3", "spine01"),
        "neck": ("Neck", "neck01"),
        "head": "Head",
        "Shoulder": ("Clavicle_{S}", "clavicle.{S}"),
        "UpperArm": ("UpArm_{S}", "upperarm01.{S}"),
        "LowerArm": ("LoArm_{S}", "lowerarm01.{S}"),
        "Hand": ("Hand_{S}", "wrist.{S}"),
        "UpperLeg": ("UpLeg_{S}", "upperleg01.{S}"),
        "LowerLeg": ("LoLeg_{S}", "lowerleg01.{S}"),
        "Foot": ("Foot_{S}", "foot.{S}"),
        "Toes": ("Toe_{S}", "toe1-1.{S}"),
    },
    "Rokoko": {  # Rokoko Studio's Newton skeleton
        "hips": "Hips",
        "spine": "Spine1",
        "chest": "Spine4",
        "neck": "Neck",
        "head": "Head",
        "Shoulder": "{Side}Shoulder",
        "UpperArm": "{Side}Arm",
        "LowerArm": "{Side}ForeArm",
        "Hand": "{Side}Hand",
        "UpperLeg": "{Side}Thigh",
        "LowerLeg": "{Side}Shin",
        "Foot": "{Side}Foot",
        "Toes": "{Side}Toe",
    },
    # the SMPL body model's joints (SMPL-H's and SMPL-X's bodies too), as the model papers
    # write them (L_Hip), as smplx and the estimators built on it do (left_hip: WHAM,
    # GVHMR, TRAM), and run together (LeftHip, lhip); the official FBX's m_avg_ prefix is
    # taken off by name_key
    "SMPL": {
        "hips": ("Pelvis", "pelvis"),
        "spine": ("Spine1", "spine_1"),
        "chest": ("Spine3", "spine_3"),
        "neck": "Neck",
        "head": "Head",
        "Shoulder": ("{S}_Collar", "{side}_collar", "{Side}Collar", "{s}collar"),
        "UpperArm": ("{S}_Shoulder", "{side}_shoulder", "{s}shoulder"),
        "LowerArm": ("{S}_Elbow", "{side}_elbow", "{Side}Elbow", "{s}elbow"),
        "Hand": ("{S}_Wrist", "{side}_wrist", "{Side}Wrist", "{s}wrist"),
        "UpperLeg": ("{S}_Hip", "{side}_hip", "{Side}Hip", "{s}hip"),
        "LowerLeg": ("{S}_Knee", "{side}_knee", "{Side}Knee", "{s}knee"),
        "Foot": ("{S}_Ankle", "{side}_ankle", "{Side}Ankle", "{s}ankle"),
        "Toes": ("{S}_Foot", "{side}_foot", "{S}_Toes", "{side}_toes"),
    },
    "Xsens": {  # MVN's segment names
        "hips": "Pelvis",
        "spine": "L5",
        "chest": "T8",
        "neck": "Neck",
        "head": "Head",
        "Shoulder": "{Side}Shoulder",
        "UpperArm": "{Side}UpperArm",
        "LowerArm": "{Side}ForeArm",
        "Hand": "{Side}Hand",
        "UpperLeg": "{Side}UpperLeg",
        "LowerLeg": "{Side}LowerLeg",
        "Foot": "{Side}Foot",
        "Toes": "{Side}Toe",
    },
    "Perception Neuron": {
        "hips": "Hips",
        "spine": "Spine",
        "chest": ("Spine3", "Spine2"),
        "neck": "Neck",
        "head": "Head",
        "Shoulder": "{Side}Shoulder",
        "UpperArm": "{Side}Arm",
        "LowerArm": "{Side}ForeArm",
        "Hand": "{Side}Hand",
        "UpperLeg": "{Side}UpLeg",
        "LowerLeg": "{Side}Leg",
        "Foot": "{Side}Foot",
        "Toes": ("{Side}ToeBase", "{Side}FootEnd"),
    },
    "VRM": {  # VRM humanoid bone names, and VRoid Studio's node names
        "hips": ("hips", "J_Bip_C_Hips"),
        "spine": ("spine", "J_Bip_C_Spine"),
        "chest": ("upperChest", "chest", "J_Bip_C_UpperChest", "J_Bip_C_Chest"),
        "neck": ("neck", "J_Bip_C_Neck"),
        "head": ("head", "J_Bip_C_Head"),
        "Shoulder": ("{side}Shoulder", "J_Bip_{S}_Shoulder"),
        "UpperArm": ("{side}UpperArm", "J_Bip_{S}_UpperArm"),
        "LowerArm": ("{side}LowerArm", "J_Bip_{S}_LowerArm"),
        "Hand": ("{side}Hand", "J_Bip_{S}_Hand"),
        "UpperLeg": ("{side}UpperLeg", "J_Bip_{S}_UpperLeg"),
        "LowerLeg": ("{side}LowerLeg", "J_Bip_{S}_LowerLeg"),
        "Foot": ("{side}Foot", "J_Bip_{S}_Foot"),
        "Toes": ("{side}Toes", "J_Bip_{S}_ToeBase"),
    },
    "Unreal": {  # the UE4 and UE5 mannequins
        "hips": "pelvis",
        "spine": "spine_01",
        "chest": ("spine_05", "spine_03"),
        "neck": "neck_01",
        "head": "head",
        "Shoulder": "clavicle_{s}",
        "UpperArm": "upperarm_{s}",
        "LowerArm": "lowerarm_{s}",
        "Hand": "hand_{s}",
        "UpperLeg": "thigh_{s}",
        "LowerLeg": "calf_{s}",
        "Foot": "foot_{s}",
        "Toes": "ball_{s}",
    },
    "Rigify": {  # the metarig's names; a generated rig's DEF- and ORG- bones match too
        "hips": "spine",
        "spine": "spine.001",
        "chest": ("spine.003", "spine.002"),
        "neck": "spine.004",
        "head": "spine.006",
        "Shoulder": "shoulder.{S}",
        "UpperArm": "upper_arm.{S}",
        "LowerArm": "forearm.{S}",
        "Hand": "hand.{S}",
        "UpperLeg": "thigh.{S}",
        "LowerLeg": "shin.{S}",
        "Foot": "foot.{S}",
        "Toes": "toe.{S}",
    },
    "Biovision": {  # the classic BVH names, and Motion Analysis' (Shoulder is the upper arm)
        "hips": "Hips",
        "spine": ("Ab", "Chest"),
        "chest": ("Chest2", "Chest"),
        "neck": "Neck",
        "head": "Head",
        "Shoulder": "{Side}Collar",
        "UpperArm": ("{Side}UpArm", "{Side}Shoulder"),
        "LowerArm": ("{Side}LowArm", "{Side}Elbow"),
        "Hand": ("{Side}Hand", "{Side}Wrist"),
        "UpperLeg": ("{Side}UpLeg", "{Side}Hip"),
        "LowerLeg": ("{Side}LowLeg", "{Side}Knee"),
        "Foot": ("{Side}Foot", "{Side}Ankle"),
        "Toes": "{Side}Toes",
    },
    # video pose estimators' joints, as the joints reader names them (docs/video.md)
    "Human3.6M": {  # VideoPose3D's and MotionBERT's 17 joints
        "hips": "Pelvis",
        "spine": "Spine",
        "chest": "Thorax",
        "neck": "Nose",
        "head": "Head",
        "UpperArm": "{S}Shoulder",
        "LowerArm": "{S}Elbow",
        "Hand": "{S}Wrist",
        "UpperLeg": "{S}Hip",
        "LowerLeg": "{S}Knee",
        "Foot": "{S}Ankle",
    },
    "BlazePose": {  # MediaPipe's landmarks, with the centres the reader makes
        "hips": "hips_centre",
        "spine": "trunk_centre",
        "chest": "shoulders_centre",
        "head": "head_centre",
        "UpperArm": "{side}_shoulder",
        "LowerArm": "{side}_elbow",
        "Hand": "{side}_wrist",
        "UpperLeg": "{side}_hip",
        "LowerLeg": "{side}_knee",
        "Foot": "{side}_ankle",
    },
    "Kinect": {  # the Kinect v2 SDK's JointType names
        "hips": "SpineBase",
        "spine": "SpineMid",
        "chest": "SpineShoulder",
        "neck": "Neck",
        "head": "Head",
        "UpperArm": "Shoulder{Side}",
        "LowerArm": "Elbow{Side}",
        "Hand": "Wrist{Side}",
        "UpperLeg": "Hip{Side}",
        "LowerLeg": "Knee{Side}",
        "Foot": "Ankle{Side}",
    },
}

_SIDES = {
    "left": {"Side": "Left", "side": "left", "S": "L", "s": "l"},
    "right": {"Side": "Right", "side": "right", "S": "R", "s": "r"},
}
# Namespaces ("mixamorig:"), their underscore spelling, Rigify's bone-kind prefixes, and
# the SMPL FBX's model prefixes (m_avg_, f_avg_; SMPL-X's smplx_).
_PREFIX = re.compile(r"^(mixamorig\d*_|def-|org-|[mf]_avg_|smplx?_)", re.IGNORECASE)


def name_key(name: str) -> str:
    """A joint name as the tables compare it: no namespace, no ``DEF-`` prefix, any case."""
    return _PREFIX.sub("", name.rsplit(":", 1)[-1]).lower()


def scheme_names(table: dict[str, str | tuple[str, ...]]) -> dict[str, tuple[str, ...]]:
    """role -> candidate names, both sides written out."""
    out: dict[str, tuple[str, ...]] = {}
    for key, names in table.items():
        names = (names,) if isinstance(names, str) else names
        if key[0].islower():
            out[key] = tuple(names)
            continue
        for side, fill in _SIDES.items():
            out[f"{side}{key}"] = tuple(n.format(**fill) for n in names)
    return out


def role_named(key: str) -> str | None:
    """The role a key names in any case (``LeftUpperArm`` -> ``leftUpperArm``), if any."""
    return _ROLE_BY_KEY.get(key.lower())
