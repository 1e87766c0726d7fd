"""Retargeting: a motion put on another skeleton, bone directions matched in world space.

Each joint that plays a humanoid role in both skeletons (a *pair*) turns, in the world, as
the source's joint turns from its rest pose: ``W = D_source * B * W0_target``, where
``D_source`` is the source joint's world rotation relative to its rest and ``B`` a fixed
alignment of the two rest poses. ``B`` is found from bone directions only (the pair's
chord to its next pair, in world space), composed down the role tree, so it does not
depend on how either rig orients its joint frames, and it absorbs T- against A-poses.

Joints between two pairs (Mixamo's Spine1 between spine and chest, a twist bone) take
the source's rotations spread along the chain, matched by length; the chain is then
turned so that its far end lies where the source's bone points. Every other joint keeps
its rest pose relative to its parent. The hips' translation is scaled by the ratio of hip
heights, so that the target's feet reach the floor where the source's did.

Everything is vectorised over frames; loops run over joints only.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import humanoid, ops
from . import rotations as rot
from .errors import MotionConvError
from .model import Motion, Skeleton

Rig = Skeleton | Motion | str | os.PathLike
MappingLike = humanoid.Mapping | str | os.PathLike | dict | None

# Meta a rig file carries about its own layout (channel orders, units, axes): the output
# keeps the rig's. Timing and provenance stay the source's.
_SOURCE_KEYS = ("source_format", "source_path", "bvh:frame_time", "motionconv:fps")
HUMANOID_KEY = humanoid.HUMANOID_KEY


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
        roles = [label for _, _, label in self.pairs if label in humanoid.ROLES]
        line = (
            f"retarget: {len(roles)} of {len(humanoid.ROLES)} roles mapped "
            f"(source names: {self.source_scheme}, target names: {self.target_scheme})"
        )
        if self.from_file:
            line += f", {self.from_file} joint pair(s) from the mapping file"
        if self.by_name:
            line += f", {self.by_name} more joint(s) paired by name"
        missing = [f"{r} (no target joint)" for r in self.not_in_target]
        missing += [f"{r} (no source joint)" for r in self.not_in_source]
        return line + ("; not mapped: " + ", ".join(missing) if missing else "; all mapped")


def _load_mapping(mapping: MappingLike) -> humanoid.Mapping | None:
    if mapping is None or isinstance(mapping, humanoid.Mapping):
        return mapping
    if isinstance(mapping, dict):
        out = humanoid.Mapping(path=Path("<mapping>"))
        for key, value in mapping.items():  # resolved as a file's lines are
            (out.roles if key in humanoid.ROLES else out.joints)[str(key)] = str(value)
        return out
    return humanoid.read_mapping(mapping)


def _apply_mapping(
    mapping: humanoid.Mapping,
    source: Skeleton,
    target: Skeleton,
    target_name: str,
    declared: dict[str, str] | None,
) -> tuple[humanoid.RoleMatch, dict[int, int]]:
    """The target's roles as the file fixes them, and the file's source -> target pairs."""
    match = humanoid.match_roles(target, declared)
    roles = dict(match.roles)
    wanted = dict(mapping.roles)
    said = {role: role for role in wanted}  # the key each role was written as
    joints = {}
    for key, joint in mapping.joints.items():  # a source joint first, else a role any case
        role = humanoid.role_named(key) if key not in source.names else None
        if role is not None:
            wanted[role] = joint
            said[role] = key
        else:
            joints[key] = joint
    seen: dict[str, str] = {}
    for key, joint in [(said[r], j) for r, j in wanted.items()] + list(joints.items()):
        if joint in seen:
            raise MotionConvError(
                f"{humanoid.where(mapping, key)}: {joint!r} is already given to "
                f"{seen[joint]}; one target joint plays one part"
            )
        seen[joint] = key
    for role, joint in wanted.items():
        if joint not in target.names:
            raise MotionConvError(
                f"{humanoid.where(mapping, said[role])}: {role} names {joint!r}, which is not a "
                f"joint of {target_name}"
            )
        roles[role] = target.index(joint)
    extra: dict[int, int] = {}
    for src, joint in joints.items():
        if src not in source.names:
            raise MotionConvError(
                f"{humanoid.where(mapping, src)}: {src!r} is neither a humanoid role "
                f"({', '.join(humanoid.ROLES[:5])}, leftUpperArm, ...) nor a joint of the source"
            )
        if joint not in target.names:
            raise MotionConvError(
                f"{humanoid.where(mapping, src)}: {joint!r} is not a joint of {target_name}"
            )
        extra[source.index(src)] = target.index(joint)
    fixed = humanoid.RoleMatch(roles, match.scheme, set(wanted))
    scheme = match.scheme if not wanted else f"{match.scheme} + {mapping.path}"
    settled = humanoid.settle(target, fixed)
    return humanoid.RoleMatch(settled.roles, scheme, fixed.fixed), extra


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
    mapping = _load_mapping(mapping)
    src = humanoid.match_roles(source, declared[0])
    if mapping is not None:
        tgt, extra = _apply_mapping(mapping, source, target, target_name, declared[1])
    else:
        tgt, extra = humanoid.match_roles(target, declared[1]), {}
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
    both = [r for r in humanoid.ROLES if r in src.roles and r in tgt.roles]
    pairs = [(src.roles[r], tgt.roles[r], r) for r in both]
    role_of = {j: r for r, j in tgt.roles.items()}
    for s, t in extra.items():  # the file's word wins over the tables'
        pairs = [p for p in pairs if p[0] != s and p[1] != t]
        pairs.append((s, t, role_of.get(t, source.names[s])))
    named = _pairs_by_name(source, target, pairs)
    pairs += named
    pairs.sort(key=lambda p: p[1])
    paired_roles = {label for _, _, label in pairs}
    missing_t = [r for r in humanoid.ROLES if r not in paired_roles and r in src.roles]
    missing_s = [r for r in humanoid.ROLES if r not in paired_roles and r not in src.roles]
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
    rigs of one family move as in the source instead of keeping their rest."""
    s_of_t = {t: s for s, t, _ in pairs}
    taken_s = set(s_of_t.values())
    by_key = {humanoid.name_key(n): j for j, n in enumerate(source.names)}
    found: list[tuple[int, int, str]] = []
    for t, name in enumerate(target.names):  # parents first
        s = by_key.get(humanoid.name_key(name))
        if t in s_of_t or s is None or s in taken_s:
            continue
        up_t = _paired_ancestor(target, t, s_of_t)
        up_s = _paired_ancestor(source, s, taken_s)
        if up_t is None or up_s is None or s_of_t[up_t] != up_s:
            continue
        s_of_t[t] = s
        taken_s.add(s)
        found.append((s, t, source.names[s]))
    return found


def _paired_ancestor(skeleton: Skeleton, joint: int, paired) -> int | None:
    j = int(skeleton.parents[joint])
    while j >= 0 and j not in paired:
        j = int(skeleton.parents[j])
    return j if j >= 0 else None


def load_rig(rig: Rig) -> tuple[Skeleton, dict, str]:
    """The target skeleton, its file's layout meta, and a name for messages."""
    if isinstance(rig, Skeleton):
        return rig, {}, "the target rig"
    if isinstance(rig, Motion):
        return rig.skeleton, rig.meta, str(rig.meta.get("source_path", "the target rig"))
    from .api import read

    motion = read(rig)
    return motion.skeleton, motion.meta, str(rig)


def retarget(motion: Motion, rig: Rig, mapping: MappingLike = None) -> Motion:
    """``motion`` on the rig's skeleton (a Skeleton, a Motion, or a file holding one).

    The result has the rig's joints, names, hierarchy, rest pose and bone lengths, and the
    source's motion; ``result.meta["retarget:report"]`` says which roles were mapped.
    """
    target, rig_meta, name = load_rig(rig)
    source_name = str(motion.meta.get("source_path", "the source"))
    declared = (motion.meta.get(HUMANOID_KEY), rig_meta.get(HUMANOID_KEY))
    pairing = pair_skeletons(motion.skeleton, target, mapping, name, source_name, declared)
    out = _Retargeter(motion, target, pairing).run()
    names = set(motion.skeleton.names)
    meta = {k: v for k, v in motion.meta.items() if not ops.is_per_joint(v, names)}
    meta.pop("joint_set", None)
    meta.update({k: v for k, v in rig_meta.items() if k not in _SOURCE_KEYS})
    meta["retarget:report"] = pairing.report()
    return out.replace(meta=meta)


def leg_length(skeleton: Skeleton, chain: list[int]) -> float:
    """How high a leg holds its hip joint when it stands straight: thigh and shin length,
    plus the ankle's height over the lowest point of the foot (joints and end sites) in
    the rest pose. Lengths, not rest heights, so a rig resting with its legs apart
    measures the same as one resting with them together."""
    upper, lower, foot = chain
    _, wp = ops.rest_world(skeleton)
    rest = Motion(
        skeleton=skeleton,
        fps=1.0,
        rotations=skeleton.rest_rotations[None],
        translations=skeleton.rest_translations[None],
    )
    ankle = float(wp[foot, 1] - _lowest(rest, [foot])[0])
    thigh = float(np.linalg.norm(wp[lower] - wp[upper]))
    shin = float(np.linalg.norm(wp[foot] - wp[lower]))
    return thigh + shin + ankle


class _Retargeter:
    """One retarget: the pair tree, the rest alignments, then every frame at once."""

    def __init__(self, motion: Motion, target: Skeleton, pairing: Pairing) -> None:
        self.motion, self.target, self.pairing = motion, target, pairing
        self.source = motion.skeleton
        self.s_of = {t: s for s, t, _ in pairing.pairs}
        self.label = {t: label for _, t, label in pairing.pairs}
        self.hips = next(t for _, t, label in pairing.pairs if label == "hips")
        self.r0s, self.p0s = ops.rest_world(self.source)
        self.r0t, self.p0t = ops.rest_world(target)
        self._pair_tree()
        self.eps_t = 1e-4 * max(ops.skeleton_height(target), 1e-9)
        self.eps_s = 1e-4 * max(ops.skeleton_height(self.source), 1e-9)

    # ---- structure -------------------------------------------------------------------

    def _pair_tree(self) -> None:
        """Parent pair, child pairs and the path between them, for every pair under the
        hips (pairs elsewhere have no hips to hang from and are left out)."""
        parents = self.target.parents
        self.parent_pair: dict[int, int] = {}
        self.interior: dict[int, list[int]] = {}
        for t in sorted(self.s_of):
            if t == self.hips:
                continue
            path, j = [], int(parents[t])
            while j >= 0 and j not in self.s_of:
                path.append(j)
                j = int(parents[j])
            if j < 0 or not self._under_hips(j):
                del self.label[t]
                continue
            self.parent_pair[t] = j
            self.interior[t] = path[::-1]
        self.s_of = {t: s for t, s in self.s_of.items() if t in self.label}
        self.children: dict[int, list[int]] = {t: [] for t in self.s_of}
        for t, a in self.parent_pair.items():
            self.children[a].append(t)
        uses: dict[int, int] = {}
        for path in self.interior.values():
            for j in path:
                uses[j] = uses.get(j, 0) + 1
        self.shared = {j for j, n in uses.items() if n > 1}
        self.primary = {t: self._find_primary(t) for t in self.s_of}

    def _under_hips(self, t: int) -> bool:
        while t >= 0:
            if t == self.hips:
                return True
            t = int(self.target.parents[t])
        return False

    def _descendant_pairs(self, t: int) -> int:
        return sum(1 + self._descendant_pairs(c) for c in self.children[t])

    def _find_primary(self, t: int) -> int | None:
        """The child pair whose bone the pair's alignment follows exactly: toward the
        chest from the hips, toward the head from the chest, else the longest branch."""
        kids = self.children[t]
        if not kids:
            return None
        toward = {"hips": ("spine", "chest", "neck", "head"), "chest": ("neck", "head")}
        for role in toward.get(self.label[t], ()):
            goal = next((c for c, r in self.label.items() if r == role), None)
            for c in kids:
                if goal is not None and self._is_ancestor(c, goal):
                    return c
        return max(kids, key=self._descendant_pairs)

    def _is_ancestor(self, a: int, t: int) -> bool:
        while t >= 0:
            if t == a:
                return True
            t = self.parent_pair.get(t, -1)
        return False

    def _chords(self, a: int, c: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Rest chords (target, source) from pair ``a`` toward child pair ``c``, followed
        down primary children past zero-length bones (CMU's LowerBack sits on the Hips)."""
        while c is not None:
            ct = self.p0t[c] - self.p0t[a]
            cs = self.p0s[self.s_of[c]] - self.p0s[self.s_of[a]]
            if np.linalg.norm(ct) > self.eps_t and np.linalg.norm(cs) > self.eps_s:
                return ct, cs
            c = self.primary[c]
        return None

    def alignments(self) -> dict[int, np.ndarray]:
        """B per pair: the world rotation taking the target's rest bones onto the
        source's, swing from the parent pair's, then the best twist about the bone."""
        out: dict[int, np.ndarray] = {}
        for t in sorted(self.s_of):
            parent = self.parent_pair.get(t)
            b = out[parent] if parent is not None else rot.identity_quaternions()
            primary = self.primary[t]
            chords = self._chords(t, primary) if primary is not None else None
            if chords is None:
                out[t] = b
                continue
            ct, cs = chords
            b = rot.quat_multiply(rot.shortest_arc(rot.quat_apply(b, ct), cs), b)
            others = [self._chords(t, c) for c in self.children[t] if c != primary]
            others = [o for o in others if o is not None]
            if others:
                b = rot.quat_multiply(_twist_fit(cs, b, others), b)
            out[t] = b
        return out

    # ---- motion ----------------------------------------------------------------------

    def run(self) -> Motion:
        motion, target = self.motion, self.target
        frames = motion.frame_count
        # The source's world transforms, of the paired joints' chains only (not of every
        # finger and face joint a capture carries).
        chain, sub_parents, at = ops.joint_chain(
            motion.skeleton.parents, sorted(self.s_of.values())
        )
        rot_s, pos_s = ops.compose_world(
            sub_parents, motion.rotations[:, chain], motion.translations[:, chain]
        )
        self.source_pos = lambda s: pos_s[:, at[s]]
        deltas: dict[int, np.ndarray] = {}  # each source joint's, once: chains share them

        def delta(s: int) -> np.ndarray:
            if s not in deltas:
                deltas[s] = rot.quat_multiply(rot_s[:, at[s]], rot.quat_conjugate(self.r0s[s]))
            return deltas[s]

        self.delta = delta
        self.align = self.alignments()
        self.scale = self._scale()
        world_rot: dict[int, np.ndarray] = {}
        world_pos: dict[int, np.ndarray] = {}
        owner = {j: t for t, path in self.interior.items() for j in path}
        for j in sorted(set(self.s_of) | set(owner)):
            if j in self.s_of:
                w = rot.quat_multiply(
                    self.delta(self.s_of[j]), rot.quat_multiply(self.align[j], self.r0t[j])
                )
            else:
                w = self._interior_rotation(j, owner[j])
            world_rot[j] = w
            if j == self.hips:
                world_pos[j] = self.scale * self.source_pos(self.s_of[j])
            else:
                p = int(target.parents[j])
                world_pos[j] = world_pos[p] + rot.quat_apply(
                    world_rot[p], target.rest_translations[j]
                )
            if j in self.parent_pair:
                self._straighten(j, world_rot, world_pos)
        self._seat(world_pos)
        out = self._locals(frames, world_rot, world_pos)
        return self._meet_floor(out)

    def _legs(self) -> list[tuple[int, int]]:
        """(source, target) joints of both upper legs, when both are paired."""
        legs = [(self.s_of[t], t) for t, label in self.label.items() if label.endswith("UpperLeg")]
        return legs if len(legs) == 2 else []

    def _scale(self) -> float:
        """Target leg length over source leg length (1 for a copy). Without paired legs
        (an upper body), the torso's: hips to head, neck or chest; else standing heights."""
        ratios = []
        for side in ("left", "right"):
            found = [self._joint_of(f"{side}{part}") for part in ("UpperLeg", "LowerLeg", "Foot")]
            if None in found:
                continue
            ls = leg_length(self.source, [self.s_of[t] for t in found])
            lt = leg_length(self.target, found)
            if ls > 0 and lt > 0:
                ratios.append(lt / ls)
        if ratios:
            return float(np.mean(ratios))
        top = next((t for t in map(self._joint_of, ("head", "neck", "chest")) if t), None)
        if top is not None:
            ls = np.linalg.norm(self.p0s[self.s_of[top]] - self.p0s[self.s_of[self.hips]])
            lt = np.linalg.norm(self.p0t[top] - self.p0t[self.hips])
        else:
            ls, lt = ops.standing_height(self.source), ops.standing_height(self.target)
        return float(lt / ls) if ls > 0 and lt > 0 else 1.0

    def _joint_of(self, role: str) -> int | None:
        """The target joint paired for ``role``, if any."""
        return next((t for t, r in self.label.items() if r == role), None)

    def _seat(self, world_pos: dict) -> None:
        """Move the hips so the target's hip joints are where the source's are, scaled:
        the legs then reach the floor as the source's do, however the two pelvises
        differ in shape (the legs' tops sit at different depths below the hips joint)."""
        legs = self._legs()
        if not legs:
            return
        mid_s = np.mean([self.source_pos(s) for s, _ in legs], axis=0)
        mid_t = np.mean([world_pos[t] for _, t in legs], axis=0)
        world_pos[self.hips] = world_pos[self.hips] + (self.scale * mid_s - mid_t)

    def _bends(self, b: int) -> bool:
        """Whether the chain from ``b``'s parent pair bends with the source's: a limb or
        the spine does; the branches of a pelvis or a ribcage (hips to thighs, chest to
        shoulders) are rigid with it and keep the target's shape."""
        a = self.parent_pair[b]
        return len(self.children[a]) == 1 or self.primary[a] == b

    def _interior_rotation(self, j: int, b: int) -> np.ndarray:
        """A joint between pairs ``a`` and ``b``: the source chain's rotation at the same
        fraction of the chain's length; rigid with ``a`` on a fork's side branch or where
        two chains share it."""
        a = self.parent_pair[b]
        base = rot.quat_multiply(self.align[a], self.r0t[j])
        if j in self.shared or not self._bends(b):
            return rot.quat_multiply(self.delta(self.s_of[a]), base)
        t_path = [a] + self.interior[b] + [b]
        s_path = _source_path(self.source, self.s_of[a], self.s_of[b])
        u = _midpoints(self.target, t_path)[t_path.index(j)]
        mids = _midpoints(self.source, s_path)[:-1]
        governing = s_path[:-1]
        k = int(np.searchsorted(mids, u, side="right")) - 1
        if k < 0:
            d = self.delta(governing[0])
        elif k >= len(governing) - 1:
            d = self.delta(governing[-1])
        else:
            w = (u - mids[k]) / max(mids[k + 1] - mids[k], 1e-12)
            d = rot.slerp(self.delta(governing[k]), self.delta(governing[k + 1]), np.asarray(w))
        return rot.quat_multiply(d, base)

    def _straighten(self, b: int, world_rot: dict, world_pos: dict) -> None:
        """Turn the chain from pair ``a`` to pair ``b`` so ``b`` lies where the source's
        bone a -> b points. The turn pivots at ``a``, or, when ``a`` is a fork (the hips
        toward the chest), at the chain's first joint of its own, so the fork's other
        bones stay."""
        a = self.parent_pair[b]
        path = self.interior[b]
        if not self._bends(b):
            return
        if len(self.children[a]) == 1:
            pivot = a
        else:
            pivot = next((j for j in path if j not in self.shared), None)
        if pivot is None or self._chords(a, b) is None:
            return
        turned = [pivot] + path[path.index(pivot) + 1 :] if pivot != a else [a] + path
        want = self.source_pos(self.s_of[b]) - self.source_pos(self.s_of[a])
        want = want / np.maximum(np.linalg.norm(want, axis=-1, keepdims=True), 1e-300)
        origin, centre, end = world_pos[a], world_pos[pivot], world_pos[b]
        radius = np.linalg.norm(end - centre, axis=-1)
        if pivot == a:
            reach = radius
        else:  # where the ray from a meets the sphere the end can reach about the pivot
            w = centre - origin
            along = np.sum(want * w, axis=-1)
            disc = along**2 - np.sum(w * w, axis=-1) + radius**2
            reach = along + np.sqrt(np.maximum(disc, 0.0))
        goal = origin + reach[:, None] * want
        turn = rot.shortest_arc(end - centre, goal - centre)
        for j in turned:
            world_rot[j] = rot.quat_multiply(turn, world_rot[j])
        for j in turned[1:] + [b]:
            world_pos[j] = centre + rot.quat_apply(turn, world_pos[j] - centre)

    def _meet_floor(self, out: Motion) -> Motion:
        """Raise or lower the whole take once, so the target's feet meet the floor at the
        source's floor height (scaled): two rigs' feet are shaped differently (CMU's
        ankle sits lower in its foot than Mixamo's), which scaling alone cannot absorb.
        The floor of a take is where its feet (foot joints, toes, their end sites) are
        lowest over the take: the feet, not a knee on the ground, carry a standing take."""
        feet = [(self.s_of[t], t) for t in map(self._joint_of, ("leftFoot", "rightFoot")) if t]
        feet = feet if len(feet) == 2 else self._legs()
        if not feet or out.frame_count == 0:
            return out
        floor_s = _lowest(self.motion, [s for s, _ in feet]).min()
        floor_t = _lowest(out, [t for _, t in feet]).min()
        lift = np.array([0.0, self.scale * floor_s - floor_t, 0.0])
        parent = int(self.target.parents[self.hips])
        if parent >= 0:
            lift = rot.quat_apply(rot.quat_conjugate(self.r0t[parent]), lift)
        translations = out.translations.copy()
        translations[:, self.hips] += lift
        return out.replace(translations=translations)

    def _locals(self, frames: int, world_rot: dict, world_pos: dict) -> Motion:
        """Joint-local rotations and translations; undriven joints keep their rest."""
        target = self.target
        count = target.joint_count
        local_rot = np.broadcast_to(target.rest_rotations, (frames, count, 4)).copy()
        local_tr = np.broadcast_to(target.rest_translations, (frames, count, 3)).copy()
        full: dict[int, np.ndarray] = {}
        for j in range(count):
            p = int(target.parents[j])
            if j in world_rot:
                parent = full.get(p) if p >= 0 else None
                if parent is None:
                    parent = self.r0t[p] if p >= 0 else rot.identity_quaternions()
                inv = rot.quat_conjugate(parent)
                local_rot[:, j] = rot.normalize(rot.quat_multiply(inv, world_rot[j]))
                full[j] = world_rot[j]
                if j == self.hips:
                    origin = self.p0t[p] if p >= 0 else np.zeros(3)
                    local_tr[:, j] = rot.quat_apply(inv, world_pos[j] - origin)
        valid = None
        if self.motion.valid is not None:
            valid = np.ones((frames, count), dtype=bool)
            for t, s in self.s_of.items():
                valid[:, t] = self.motion.valid[:, s]
        return Motion(
            skeleton=target,
            fps=self.motion.fps,
            rotations=local_rot,
            translations=local_tr,
            times=self.motion.times,
            valid=valid,
            meta={},
        )


def _twist_fit(axis: np.ndarray, b: np.ndarray, chords: list) -> np.ndarray:
    """The turn about ``axis`` that best lays the swung target chords onto the source's."""
    axis = axis / np.linalg.norm(axis)
    num = den = 0.0
    for ct, cs in chords:
        u = rot.quat_apply(b, ct)
        u = u - np.dot(u, axis) * axis
        v = cs - np.dot(cs, axis) * axis
        num += float(np.dot(axis, np.cross(u, v)))
        den += float(np.dot(u, v))
    return rot.axis_angle_to_quat(axis, np.asarray(np.arctan2(num, den)))


def _source_path(skeleton: Skeleton, top: int, bottom: int) -> list[int]:
    """``top`` .. ``bottom`` down the hierarchy, or just the two if not in one line."""
    path, j = [bottom], int(skeleton.parents[bottom])
    while j >= 0 and j != top:
        path.append(j)
        j = int(skeleton.parents[j])
    return [top] + path[::-1] if j == top else [top, bottom]


def _midpoints(skeleton: Skeleton, path: list[int]) -> np.ndarray:
    """Where along the chain (0 to 1, by rest length) the bone each joint starts lies."""
    lengths = np.linalg.norm(skeleton.rest_translations[path[1:]], axis=1)
    if lengths.sum() <= 0:
        lengths = np.ones(len(path) - 1)
    ends = np.concatenate([[0.0], np.cumsum(lengths)]) / lengths.sum()
    return np.concatenate([(ends[:-1] + ends[1:]) / 2, [1.0]])


def _lowest(motion: Motion, legs: list[int]) -> np.ndarray:
    """(F,) the height of the lowest point (joint or end site) at or under ``legs``, per
    frame."""
    sk = motion.skeleton
    below = np.zeros(sk.joint_count, dtype=bool)
    below[legs] = True
    for j, p in enumerate(sk.parents):  # parents first: one pass marks the subtrees
        if p >= 0 and below[p]:
            below[j] = True
    joints = list(np.flatnonzero(below))
    tips = [k for k, p in enumerate(sk.tip_parents) if below[p]]
    needed = sorted(set(joints) | {int(sk.tip_parents[k]) for k in tips})
    chain, sub_parents, remap = ops.joint_chain(sk.parents, needed)
    world_rot, world_pos = ops.compose_world(
        sub_parents, motion.rotations[:, chain], motion.translations[:, chain]
    )
    heights = [world_pos[:, remap[joints], 1]]
    if tips:
        at = remap[sk.tip_parents[tips]]
        ends = world_pos[:, at] + rot.quat_apply(world_rot[:, at], sk.tip_offsets[tips])
        heights.append(ends[..., 1])
    return np.concatenate(heights, axis=1).min(axis=1)
