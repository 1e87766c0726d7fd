"""Humanoid roles: which joint of a skeleton is its hips, its left forearm, its head.

One role set (VRM's humanoid bone names, the ones game engines share) and the naming
schemes people's rigs use for them. A skeleton is matched against every scheme and the one
that names the most roles wins; the torso is then checked against the hierarchy, because
spines differ most between rigs: the chest is the joint the arms and the neck branch from,
the hips the one the legs and the spine branch from, whatever they are called. A mapping
file names the joints of rigs no scheme knows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..model import Skeleton, ops
from .schemes import ROLE_PARENT, ROLES, SCHEMES, name_key, scheme_names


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
        for role, names in scheme_names(table).items():
            found = next((lookup[name_key(n)] for n in names if name_key(n) in lookup), None)
            if found is not None and found not in roles.values():
                roles[role] = found
        if len(roles) > len(best.roles):
            best = RoleMatch(roles, scheme)
    return settle(skeleton, best)


def _common_ancestor(skeleton: Skeleton, joints: list[int]) -> int | None:
    if not joints:
        return None
    shared = set(skeleton.ancestors(joints[0]))
    for j in joints[1:]:
        shared &= set(skeleton.ancestors(j))
    # The deepest shared joint: the first of the first chain that all share.
    return next((a for a in skeleton.ancestors(joints[0]) if a in shared), None)


def _on_path(skeleton: Skeleton, joint: int, top: int, bottom: int) -> bool:
    """Whether ``joint`` lies strictly below ``top`` and at or above ``bottom``."""
    chain = skeleton.ancestors(bottom)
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
            path = skeleton.ancestors(roles["chest"])
            if roles["hips"] in path and path.index(roles["hips"]) >= 2:
                roles["spine"] = path[path.index(roles["hips"]) - 1]
            else:
                roles.pop("spine", None)
    _off_their_parents(skeleton, roles, match.fixed)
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


# Trunk roles with one role below them along their chain.
_CHAIN_NEXT = {"spine": "chest", "neck": "head"}


def _off_their_parents(skeleton: Skeleton, roles: dict[str, int], fixed: set[str]) -> None:
    """Move a trunk role that sits on its parent role's joint (CMU's LowerBack on the
    Hips, its Neck on Spine1, ARKit's spine_1 on hips_joint) down its chain to the first
    joint that does not: a chord of no length points nowhere, and the joint's rotation
    is the next bone's, so the next bone's start is where the role is seen."""
    rest = ops.rest_world(skeleton)[1]
    eps = 1e-4 * max(ops.skeleton_height(skeleton), 1e-9)
    for role, below in _CHAIN_NEXT.items():
        up = ROLE_PARENT[role]
        if role in fixed or role not in roles or up not in roles or below not in roles:
            continue
        chain = skeleton.ancestors(roles[below])[::-1]  # root ... below
        if roles[role] not in chain:
            continue
        start = rest[roles[up]]
        later = chain[chain.index(roles[role]) : chain.index(roles[below])]
        if np.linalg.norm(rest[later[0]] - start) > eps:
            continue
        moved = next((j for j in later if np.linalg.norm(rest[j] - start) > eps), None)
        if moved is not None and moved not in roles.values():
            roles[role] = moved


def _mapped_parent_role(role: str, roles: dict[str, int]) -> str | None:
    """The nearest role above ``role`` that is in ``roles``."""
    up = ROLE_PARENT[role]
    while up is not None and up not in roles:
        up = ROLE_PARENT[up]
    return up


LEG_PARTS = ("UpperLeg", "LowerLeg", "Foot")  # a leg's roles, from the hip down
SIDES = ("left", "right")


def leg_chain(joint_of: Callable[[str], int | None], side: str) -> tuple[int, int, int] | None:
    """(upper leg, lower leg, foot) of one side, by ``joint_of`` (role -> joint, or None);
    None when any of them has no joint. Every leg lookup (grounding's, the retarget's,
    its scale) goes through here."""
    joints = tuple(joint_of(f"{side}{part}") for part in LEG_PARTS)
    return None if None in joints else joints  # type: ignore[return-value]
