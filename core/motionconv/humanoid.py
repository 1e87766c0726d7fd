"""Humanoid roles: which joint of a skeleton is its hips, its left forearm, its head.

One role set (VRM's humanoid bone names, the ones game engines share) and the naming
schemes people's rigs use for them. A skeleton is matched against every scheme and the one
that names the most roles wins; the torso is then checked against the hierarchy, because
spines differ most between rigs: the chest is the joint the arms and the neck branch from,
the hips the one the legs and the spine branch from, whatever they are called. A mapping
file names the joints of rigs no scheme knows.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from .errors import MotionConvError
from .model import Skeleton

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
}

_SIDES = {
    "left": {"Side": "Left", "side": "left", "S": "L", "s": "l"},
    "right": {"Side": "Right", "side": "right", "S": "R", "s": "r"},
}
# Namespaces ("mixamorig:"), their underscore spelling, and Rigify's bone-kind prefixes.
_PREFIX = re.compile(r"^(mixamorig\d*_|def-|org-)", re.IGNORECASE)


def name_key(name: str) -> str:
    """A joint name as the tables compare it: no namespace, no ``DEF-`` prefix, any case."""
    return _PREFIX.sub("", name.rsplit(":", 1)[-1]).lower()


def _scheme_names(table: dict[str, str | tuple[str, ...]]) -> dict[str, tuple[str, ...]]:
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


@dataclass
class RoleMatch:
    """Which joint plays each role (indices into the skeleton), and how that was found."""

    roles: dict[str, int]
    scheme: str
    fixed: set[str] = field(default_factory=set)  # roles a mapping file named


def _lookup(skeleton: Skeleton) -> dict[str, int]:
    """name key -> joint; a deform (``DEF-``) bone wins over others of the same key."""
    out: dict[str, int] = {}
    for j, name in enumerate(skeleton.names):
        key = name_key(name)
        if key not in out or name.upper().startswith("DEF-"):
            out[key] = j
    return out


def match_roles(skeleton: Skeleton, declared: dict[str, str] | None = None) -> RoleMatch:
    """The scheme naming the most roles, with the torso checked against the hierarchy.
    ``declared`` (role -> joint name, as a VRM avatar's humanoid bones say) wins where it
    names a joint the skeleton has."""
    known = {
        r: skeleton.index(n)
        for r, n in (declared or {}).items()
        if r in ROLES and n in skeleton.names
    }
    if known:
        table = match_roles(skeleton)
        roles = {r: j for r, j in table.roles.items() if j not in known.values()}
        roles.update(known)
        return settle(skeleton, RoleMatch(roles, "VRM humanoid bones", set(known)))
    lookup = _lookup(skeleton)
    best = RoleMatch({}, "none")
    for scheme, table in SCHEMES.items():
        roles: dict[str, int] = {}
        for role, names in _scheme_names(table).items():
            found = next((lookup[name_key(n)] for n in names if name_key(n) in lookup), None)
            if found is not None and found not in roles.values():
                roles[role] = found
        if len(roles) > len(best.roles):
            best = RoleMatch(roles, scheme)
    return settle(skeleton, best)


def _ancestors(skeleton: Skeleton, joint: int) -> list[int]:
    """The joint and its ancestors, the joint first."""
    out = []
    while joint >= 0:
        out.append(joint)
        joint = int(skeleton.parents[joint])
    return out


def _common_ancestor(skeleton: Skeleton, joints: list[int]) -> int | None:
    if not joints:
        return None
    shared = set(_ancestors(skeleton, joints[0]))
    for j in joints[1:]:
        shared &= set(_ancestors(skeleton, j))
    # The deepest shared joint: the first of the first chain that all share.
    return next((a for a in _ancestors(skeleton, joints[0]) if a in shared), None)


def _on_path(skeleton: Skeleton, joint: int, top: int, bottom: int) -> bool:
    """Whether ``joint`` lies strictly below ``top`` and at or above ``bottom``."""
    chain = _ancestors(skeleton, bottom)
    return joint in chain and top in chain and chain.index(joint) < chain.index(top)


def settle(skeleton: Skeleton, match: RoleMatch) -> RoleMatch:
    """Put the torso where the hierarchy says it is, then drop any role that is not below
    its parent role (a table match in the wrong place)."""
    roles = dict(match.roles)
    arms = [roles[r] for r in ("leftUpperArm", "rightUpperArm") if r in roles]
    legs = [roles[r] for r in ("leftUpperLeg", "rightUpperLeg") if r in roles]
    top = [roles[r] for r in ("neck", "head") if r in roles][:1]
    if "chest" not in match.fixed and len(arms) == 2:
        chest = _common_ancestor(skeleton, arms + top)
        if chest is not None:
            roles["chest"] = chest
    if "hips" not in match.fixed and len(legs) == 2 and "chest" in roles:
        hips = _common_ancestor(skeleton, legs + [roles["chest"]])
        if hips is not None:
            roles["hips"] = hips
    if "hips" in roles and "chest" in roles and "spine" not in match.fixed:
        spine = roles.get("spine")
        if (
            spine is None
            or spine == roles["chest"]
            or not _on_path(skeleton, spine, roles["hips"], roles["chest"])
        ):
            path = _ancestors(skeleton, roles["chest"])
            if roles["hips"] in path and path.index(roles["hips"]) >= 2:
                roles["spine"] = path[path.index(roles["hips"]) - 1]
            else:
                roles.pop("spine", None)
    for role in ROLES:  # parents first: a dropped role's children look further up
        if role not in roles:
            continue
        up = _mapped_parent_role(role, roles)
        if up is not None and not _on_path(skeleton, roles[role], roles[up], roles[role]):
            if role not in match.fixed:
                del roles[role]
    # one joint, one role
    seen: dict[int, str] = {}
    for role in ROLES:
        if role in roles:
            if roles[role] in seen:
                del roles[role]
            else:
                seen[roles[role]] = role
    return RoleMatch(roles, match.scheme, match.fixed)


def _mapped_parent_role(role: str, roles: dict[str, int]) -> str | None:
    """The nearest role above ``role`` that is in ``roles``."""
    up = ROLE_PARENT[role]
    while up is not None and up not in roles:
        up = ROLE_PARENT[up]
    return up


# ---- mapping files ------------------------------------------------------------------


@dataclass
class Mapping:
    """What a mapping file says: target joint per role, and source joint -> target joint."""

    roles: dict[str, str] = field(default_factory=dict)
    joints: dict[str, str] = field(default_factory=dict)
    lines: dict[str, int] = field(default_factory=dict)  # key -> its line, for messages
    path: Path | None = None


def read_mapping(path: Path | str) -> Mapping:
    """A mapping file: ``KEY = JOINT`` lines (``#`` starts a comment), or a JSON object.
    KEY is a role (``leftUpperArm``) or a joint of the source; JOINT a joint of the target."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeError) as exc:
        raise MotionConvError(f"{path}: cannot read the mapping file: {exc}") from None
    pairs: list[tuple[str, str, int]] = []
    if text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise MotionConvError(f"{path}: line {exc.lineno}: not valid JSON: {exc.msg}") from None
        if not isinstance(data, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in data.items()
        ):
            raise MotionConvError(
                f"{path}: expected a JSON object of names, ROLE_OR_JOINT: TARGET_JOINT"
            )
        pairs = [(k, v, 0) for k, v in data.items()]
    else:
        for number, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            key, sep, value = line.partition("=")
            if not sep:
                key, sep, value = line.partition(":")
            if not sep or not key.strip() or not value.strip():
                raise MotionConvError(
                    f"{path}: line {number}: expected ROLE_OR_JOINT = TARGET_JOINT, got {line!r}"
                )
            pairs.append((key.strip(), value.strip(), number))
    mapping = Mapping(path=path)
    for key, value, number in pairs:
        if key in ROLES:  # exact: "LeftHand" may be a source joint; settled when applied
            mapping.roles[key] = value
        else:
            mapping.joints[key] = value
        mapping.lines[key] = number
    return mapping


def role_named(key: str) -> str | None:
    """The role a key names in any case (``LeftUpperArm`` -> ``leftUpperArm``), if any."""
    return _ROLE_BY_KEY.get(key.lower())


def where(mapping: Mapping, key: str) -> str:
    """``FILE: line N`` of a key, for messages."""
    number = mapping.lines.get(key, 0)
    return f"{mapping.path}: line {number}" if number else f"{mapping.path}"
