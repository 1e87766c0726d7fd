"""The whole humanoid: the retargeter's 21 body roles, and the bones an avatar has beyond
them (the upper chest, the jaw, the eyes, three bones a finger), in the order and with the
parents of Unity's humanoid (HumanBodyBones) and VRM 0.x, which name them alike.

The body roles come from ``roles.match_roles``; the rest are looked up by name, in the
naming scheme that matched the body (data tables, below) or among the bones a VRM avatar
declares. Where a rig has an upper chest, its spine is split as Unity splits it: Mixamo's
Spine1 is the chest and Spine2 the upper chest (the retargeter's chest, where the arms
branch, is then the upper chest).
"""

from __future__ import annotations

from ..model import Skeleton
from .roles import match_roles
from .schemes import HUMANOID_KEY, ROLE_PARENT, ROLES, name_key

# The meta key under which a reader puts every humanoid bone a file declares (VRM names,
# role -> joint name), the upper chest, fingers and eyes included.
HUMANOID_BONES_KEY = "humanoid:bones"

FINGERS = ("Thumb", "Index", "Middle", "Ring", "Little")
PHALANGES = ("Proximal", "Intermediate", "Distal")


def _detail_parents() -> dict[str, str]:
    parents = {"upperChest": "chest", "jaw": "head", "leftEye": "head", "rightEye": "head"}
    for side in ("left", "right"):
        for finger in FINGERS:
            up = f"{side}Hand"
            for phalanx in PHALANGES:
                parents[f"{side}{finger}{phalanx}"] = up
                up = f"{side}{finger}{phalanx}"
    return parents


DETAIL_PARENT: dict[str, str] = _detail_parents()
DETAIL_ROLES: tuple[str, ...] = tuple(DETAIL_PARENT)
# Every humanoid bone, parents before children, and each one's parent bone (before an
# upper chest is known: the shoulders and the neck hang from it where there is one).
HUMANOID_ROLES: tuple[str, ...] = (
    ROLES[:3] + ("upperChest",) + ROLES[3:] + tuple(r for r in DETAIL_ROLES if r != "upperChest")
)
HUMANOID_PARENT: dict[str, str | None] = {**ROLE_PARENT, **DETAIL_PARENT}
for _side in ("left", "right"):
    HUMANOID_PARENT[f"{_side}Shoulder"] = "upperChest"
HUMANOID_PARENT["neck"] = "upperChest"

# Per naming scheme: the detail bones' joint names. Keys as in schemes.SCHEMES: a
# capitalised key is a sided part ({Side}, {side}, {S}, {s} stand for the side); a
# finger's three names are one entry, "{F}" standing for the finger's own name there.
DETAIL_SCHEMES: dict[str, dict[str, tuple[str, ...]]] = {
    "Mixamo": {
        "upperChest": ("Spine2",),
        "chest": ("Spine1",),
        "Eye": ("{Side}Eye",),
        "fingers": ("{Side}Hand{F}1", "{Side}Hand{F}2", "{Side}Hand{F}3"),
        "names": ("Thumb", "Index", "Middle", "Ring", "Pinky"),
    },
    "ARKit": {
        "jaw": ("jaw_joint",),
        "Eye": ("{side}_eye_joint",),
        "fingers": ("{side}_hand{F}_1_joint", "{side}_hand{F}_2_joint", "{side}_hand{F}_3_joint"),
        "thumb": (
            "{side}_handThumbStart_joint",
            "{side}_handThumb_1_joint",
            "{side}_handThumb_2_joint",
        ),
        "names": ("Thumb", "Index", "Mid", "Ring", "Pinky"),
    },
    "VRM": {
        "upperChest": ("upperChest", "J_Bip_C_UpperChest"),
        "chest": ("chest", "J_Bip_C_Chest"),
        "jaw": ("jaw",),
        "Eye": ("{side}Eye", "J_Adj_{S}_FaceEye"),
        "fingers": ("J_Bip_{S}_{F}1", "J_Bip_{S}_{F}2", "J_Bip_{S}_{F}3"),
        "names": ("Thumb", "Index", "Middle", "Ring", "Little"),
    },
    "Unity": {
        "upperChest": ("UpperChest",),
        "chest": ("Chest",),
        "jaw": ("Jaw",),
        "Eye": ("{Side}Eye",),
        "fingers": ("{Side}{F}Proximal", "{Side}{F}Intermediate", "{Side}{F}Distal"),
        "names": FINGERS,
    },
}
_SIDE_FILL = {
    "left": {"Side": "Left", "side": "left", "S": "L", "s": "l"},
    "right": {"Side": "Right", "side": "right", "S": "R", "s": "r"},
}


def _detail_names(table: dict[str, tuple[str, ...]]) -> dict[str, tuple[str, ...]]:
    """role -> candidate joint names of one scheme's detail table, both sides written out;
    the role names themselves (VRM's and Unity's, any case) always count."""
    out: dict[str, list[str]] = {role: [role] for role in DETAIL_ROLES}
    for role in ("upperChest", "chest", "jaw"):
        out.setdefault(role, []).extend(table.get(role, ()))
    for side, fill in _SIDE_FILL.items():
        out[f"{side}Eye"] += [n.format(**fill) for n in table.get("Eye", ())]
        for finger, own in zip(FINGERS, table.get("names", FINGERS), strict=True):
            pattern = table.get("thumb") if finger == "Thumb" and "thumb" in table else None
            names = pattern or table.get("fingers", ())
            for phalanx, name in zip(PHALANGES, names, strict=False):
                out[f"{side}{finger}{phalanx}"].append(name.format(F=own, **fill))
    return {role: tuple(names) for role, names in out.items()}


def humanoid_roles(skeleton: Skeleton, meta: dict | None = None) -> dict[str, int]:
    """Every humanoid bone the skeleton has: role -> joint index, parents before
    children (HUMANOID_ROLES' order). ``meta``: the motion's, whose declared humanoid
    bones (a VRM avatar's) win over names."""
    meta = meta or {}
    body = match_roles(skeleton, meta.get(HUMANOID_KEY))
    roles = dict(body.roles)
    lookup: dict[str, int] = {}
    for j, name in enumerate(skeleton.names):
        lookup.setdefault(name_key(name), j)
    declared = meta.get(HUMANOID_BONES_KEY) or {}
    tables = [DETAIL_SCHEMES[s] for s in (body.scheme, "Unity", "VRM") if s in DETAIL_SCHEMES]
    candidates = [_detail_names(t) for t in tables]
    found: dict[str, int] = {}
    for role in ("upperChest", "chest", *DETAIL_ROLES):
        if role in found:
            continue
        name = declared.get(role)
        if isinstance(name, str) and name in skeleton.names:
            found[role] = skeleton.index(name)
            continue
        for names in candidates:
            hit = next(
                (lookup[name_key(n)] for n in names.get(role, ()) if name_key(n) in lookup), None
            )
            if hit is not None:
                found[role] = hit
                break
    upper = found.get("upperChest")
    if upper is not None and upper == roles.get("chest") and "chest" in found:
        # The body's chest (where the arms branch) is the upper chest; the chest is below.
        roles["upperChest"] = upper
        roles["chest"] = found["chest"]
    taken = set(roles.values())
    for role in DETAIL_ROLES:
        if role in found and role not in roles and found[role] not in taken:
            roles[role] = found[role]
            taken.add(found[role])
    return {r: roles[r] for r in HUMANOID_ROLES if r in roles and _below_parent(skeleton, r, roles)}


def _below_parent(skeleton: Skeleton, role: str, roles: dict[str, int]) -> bool:
    """Whether the role's joint hangs below the joint of its nearest present parent role."""
    up = HUMANOID_PARENT[role]
    while up is not None and up not in roles:
        up = HUMANOID_PARENT[up]
    return up is None or roles[up] in skeleton.ancestors(roles[role])[1:]


def parent_role(role: str, present) -> str | None:
    """The nearest role above ``role`` among ``present``."""
    up = HUMANOID_PARENT[role]
    while up is not None and up not in present:
        up = HUMANOID_PARENT[up]
    return up
