"""Pairing: which target joint follows which source joint, and the report of it.

Both skeletons' humanoid roles (the naming schemes, or the roles a file declares), a
mapping file's pairs, and the joints outside the roles that both name alike. Rest
structure only: no motion, no file.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..body.roles import RoleMatch, match_roles, settle
from ..body.schemes import ROLES, name_key, role_named
from ..errors import MotionConvError
from ..model import Skeleton
from .mapping import Mapping, mapping_from_pairs, where

MappingLike = Mapping | dict | None


@dataclass
class Pairing:
    """Which source joint drives which target joint, and the one-line report of it."""

    pairs: list[tuple[int, int, str]]  # (source joint, target joint, role or source name)
    source_scheme: str
    target_scheme: str
    not_in_target: list[str] = field(default_factory=list)
    not_in_source: list[str] = field(default_factory=list)
    from_file: int = 0  # joint pairs a mapping file named
    by_name: int = 0  # further joints both skeletons name alike (fingers of two Mixamo rigs)

    def report(self) -> str:
        roles = [label for _, _, label in self.pairs if label in ROLES]
        line = (
            f"retarget: {len(roles)} of {len(ROLES)} roles mapped "
            f"(source names: {self.source_scheme}, target names: {self.target_scheme})"
        )
        if self.from_file:
            line += f", {self.from_file} joint pair(s) from the mapping file"
        if self.by_name:
            line += f", {self.by_name} more joint(s) paired by name"
        missing = [f"{r} (no target joint)" for r in self.not_in_target]
        missing += [f"{r} (no source joint)" for r in self.not_in_source]
        return line + ("; not mapped: " + ", ".join(missing) if missing else "; all mapped")


def as_mapping(mapping: MappingLike) -> Mapping | None:
    """A Mapping from a dict of ``ROLE_OR_JOINT: TARGET_JOINT`` (resolved as a file's
    lines are), or the Mapping given."""
    if mapping is None or isinstance(mapping, Mapping):
        return mapping
    return mapping_from_pairs([(str(k), str(v), 0) for k, v in mapping.items()], "<mapping>")


def _apply_mapping(
    mapping: Mapping,
    source: Skeleton,
    target: Skeleton,
    target_name: str,
    declared: dict[str, str] | None,
) -> tuple[RoleMatch, dict[int, int]]:
    """The target's roles as the file fixes them, and the file's source -> target pairs."""
    match = match_roles(target, declared)
    roles = dict(match.roles)
    wanted = dict(mapping.roles)
    said = {role: role for role in wanted}  # the key each role was written as
    joints = {}
    for key, joint in mapping.joints.items():  # a source joint first, else a role any case
        role = role_named(key) if key not in source.names else None
        if role is not None:
            wanted[role] = joint
            said[role] = key
        else:
            joints[key] = joint
    seen: dict[str, str] = {}
    for key, joint in [(said[r], j) for r, j in wanted.items()] + list(joints.items()):
        if joint in seen:
            raise MotionConvError(
                f"{where(mapping, key)}: {joint!r} is already given to "
                f"{seen[joint]}; one target joint plays one part"
            )
        seen[joint] = key
    for role, joint in wanted.items():
        if joint not in target.names:
            raise MotionConvError(
                f"{where(mapping, said[role])}: {role} names {joint!r}, which is not a "
                f"joint of {target_name}"
            )
        roles[role] = target.index(joint)
    extra: dict[int, int] = {}
    for src, joint in joints.items():
        if src not in source.names:
            raise MotionConvError(
                f"{where(mapping, src)}: {src!r} is neither a humanoid role "
                f"({', '.join(ROLES[:5])}, leftUpperArm, ...) nor a joint of the source"
            )
        if joint not in target.names:
            raise MotionConvError(
                f"{where(mapping, src)}: {joint!r} is not a joint of {target_name}"
            )
        extra[source.index(src)] = target.index(joint)
    fixed = RoleMatch(roles, match.scheme, set(wanted))
    scheme = match.scheme if not wanted else f"{match.scheme} + {mapping.path}"
    settled = settle(target, fixed)
    return RoleMatch(settled.roles, scheme, fixed.fixed), extra


def pair_skeletons(
    source: Skeleton,
    target: Skeleton,
    mapping: MappingLike = None,
    target_name: str = "the target rig",
    source_name: str = "the source",
    declared: tuple[dict | None, dict | None] = (None, None),
) -> Pairing:
    """Match both skeletons' roles (and a mapping file's pairs) into joint pairs.
    ``declared``: the roles the source's and the target's files declare (a VRM avatar's
    humanoid bones), which win over the name table."""
    mapping = as_mapping(mapping)
    src = match_roles(source, declared[0])
    if mapping is not None:
        tgt, extra = _apply_mapping(mapping, source, target, target_name, declared[1])
    else:
        tgt, extra = match_roles(target, declared[1]), {}
    if not tgt.roles and not extra:
        raise MotionConvError(
            f"{target_name}: no humanoid joints found (none of its {target.joint_count} joint "
            f"names is in the table: Hips, LeftUpLeg, pelvis, thigh_l, ...); name them in a "
            f"mapping file (ROLE = JOINT lines)"
        )
    if not src.roles and not extra:
        raise MotionConvError(
            f"{source_name}: no humanoid joints found (none of its {source.joint_count} joint "
            f"names is in the table); pair them with the target's in a mapping file "
            f"(SOURCE_JOINT = TARGET_JOINT lines)"
        )
    both = [r for r in ROLES if r in src.roles and r in tgt.roles]
    pairs = [(src.roles[r], tgt.roles[r], r) for r in both]
    role_of = {j: r for r, j in tgt.roles.items()}
    for s, t in extra.items():  # the file's word wins over the tables'
        pairs = [p for p in pairs if p[0] != s and p[1] != t]
        pairs.append((s, t, role_of.get(t, source.names[s])))
    named = _pairs_by_name(source, target, pairs)
    pairs += named
    pairs.sort(key=lambda p: p[1])
    paired_roles = {label for _, _, label in pairs}
    missing_t = [r for r in ROLES if r not in paired_roles and r in src.roles]
    missing_s = [r for r in ROLES if r not in paired_roles and r not in src.roles]
    if not any(label == "hips" for _, _, label in pairs):
        side = source_name if "hips" not in src.roles else target_name
        raise MotionConvError(
            f"{side}: no hips joint found (the joint the legs and the spine branch from); "
            f"name it in a mapping file (hips = JOINT)"
        )
    return Pairing(pairs, src.scheme, tgt.scheme, missing_t, missing_s, len(extra), len(named))


def _pairs_by_name(
    source: Skeleton, target: Skeleton, pairs: list[tuple[int, int, str]]
) -> list[tuple[int, int, str]]:
    """Joints outside the role set that both skeletons name alike (after namespaces),
    kept only where they hang from corresponding pairs: the fingers, toes and face of two
    rigs of one family move as in the source instead of keeping their rest. A joint between
    two paired joints (a Spine2 between the spine and the chest in both) is paired only where
    both rigs shape that stretch alike: else the chord from the one to the other would bend
    by the two rigs' different proportions (3.3 degrees on MakeHuman onto SMPL), where left
    unpaired it points where the source's does."""
    s_of_t = {t: s for s, t, _ in pairs}
    shapes = _ChainShapes(source, target, s_of_t)  # the same dict: it grows as pairs are found
    taken_s = set(s_of_t.values())
    by_key = {name_key(n): j for j, n in enumerate(source.names)}
    found: list[tuple[int, int, str]] = []
    for t, name in enumerate(target.names):  # parents first
        s = by_key.get(name_key(name))
        if t in s_of_t or s is None or s in taken_s:
            continue
        up_t = _paired_ancestor(target, t, s_of_t)
        up_s = _paired_ancestor(source, s, taken_s)
        if up_t is None or up_s is None or s_of_t[up_t] != up_s:
            continue
        if not shapes.alike(t, s, up_t):
            continue
        s_of_t[t] = s
        taken_s.add(s)
        found.append((s, t, source.names[s]))
    return found


class _ChainShapes:
    """Whether a joint sits in both rigs' rest poses where its pair says: the same share
    of the way, and the same turn off the line, from the paired joint above it to the
    nearest paired joint below it (joints with none below always sit alike)."""

    ALIKE = 0.02  # of the stretch's length, in either direction

    def __init__(self, source: Skeleton, target: Skeleton, s_of_t: dict[int, int]) -> None:
        from ..model import ops

        self.s_of_t = s_of_t
        self.target = target
        self.ps = ops.rest_world(source)[1]
        self.pt = ops.rest_world(target)[1]

    def _below(self, t: int) -> int | None:
        """The nearest joint under ``t`` (breadth first) that is paired."""
        parents = self.target.parents
        level = [t]
        while level:
            level = [int(c) for c in np.flatnonzero(np.isin(parents, level))]
            for c in level:
                if c in self.s_of_t:
                    return c
        return None

    def alike(self, t: int, s: int, up_t: int) -> bool:
        below = self._below(t)
        if below is None:
            return True
        up_s, below_s = self.s_of_t[up_t], self.s_of_t[below]
        spans = [self.pt[below] - self.pt[up_t], self.ps[below_s] - self.ps[up_s]]
        sizes = [float(np.linalg.norm(v)) for v in spans]
        if min(sizes) < 1e-9:
            return True
        where_t = (self.pt[t] - self.pt[up_t]) / sizes[0]
        where_s = (self.ps[s] - self.ps[up_s]) / sizes[1]
        # compared in each stretch's own frame: along it, and off it
        along = [float(np.dot(w, v / n)) for w, v, n in zip((where_t, where_s), spans, sizes)]
        off = [float(np.linalg.norm(w - a * v / n)) for w, a, v, n in
               zip((where_t, where_s), along, spans, sizes)]  # fmt: skip
        return abs(along[0] - along[1]) < self.ALIKE and abs(off[0] - off[1]) < self.ALIKE


def _paired_ancestor(skeleton: Skeleton, joint: int, paired) -> int | None:
    """The nearest joint above ``joint`` in ``paired``."""
    return next((j for j in skeleton.ancestors(joint)[1:] if j in paired), None)
