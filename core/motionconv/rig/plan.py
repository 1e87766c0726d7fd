"""The rest-pose half of a retarget: the pair tree, each pair's alignment and the scale.

Everything here depends on the two skeletons and their pairing only, never on a frame,
and is computed once when the plan is made; ``retarget.solve`` then applies it to every
frame at once.

Each pair's alignment ``B`` is the world rotation taking the target's rest bones onto the
source's. It is found from bone directions only (the pair's chord to its next pair),
composed down the pair tree, so it does not depend on how either rig orients its joint
frames, and it absorbs T- against A-poses.
"""

from __future__ import annotations

import numpy as np

from ..body.roles import SIDES, leg_chain
from ..ground.feet import geometry as feet
from ..model import Motion, Skeleton, ops
from ..model import rotations as rot
from .pairing import Pairing

# From the hips the alignment follows the spine; from the chest, the neck.
_TOWARD = {"hips": ("spine", "chest", "neck", "head"), "chest": ("neck", "head")}


class RetargetPlan:
    """The pair tree under the hips, the rest alignments and the leg ratio.

    ``s_of``: target joint -> its source joint, for every pair kept; ``label``: target
    joint -> role (or source name); ``parent_pair``, ``children`` and ``interior`` (the
    unpaired target joints between a pair and its parent pair) make the pair tree;
    ``primary``: the child pair each pair's alignment follows exactly; ``align``: B per
    pair; ``scale``: target leg length over source leg length.
    """

    def __init__(self, source: Skeleton, target: Skeleton, pairing: Pairing) -> None:
        self.source, self.target, self.pairing = source, target, pairing
        self.r0s, self.p0s = ops.rest_world(source)
        self.r0t, self.p0t = ops.rest_world(target)
        self.eps_t = 1e-4 * max(ops.skeleton_height(target), 1e-9)
        self.eps_s = 1e-4 * max(ops.skeleton_height(source), 1e-9)
        self.hips = next(t for _, t, label in pairing.pairs if label == "hips")
        s_of = {t: s for s, t, _ in pairing.pairs}
        self.parent_pair, self.interior = _pair_tree(target, s_of, self.hips)
        kept = {self.hips} | set(self.parent_pair)
        self.s_of = {t: s for t, s in s_of.items() if t in kept}
        self.label = {t: label for _, t, label in pairing.pairs if t in kept}
        self.children: dict[int, list[int]] = {t: [] for t in self.s_of}
        for t, a in self.parent_pair.items():
            self.children[a].append(t)
        uses: dict[int, int] = {}
        for path in self.interior.values():
            for j in path:
                uses[j] = uses.get(j, 0) + 1
        self.shared = {j for j, n in uses.items() if n > 1}
        self.primary = {t: self._find_primary(t) for t in self.s_of}
        self.pivots = {b: self._find_pivot(b) for b in self.parent_pair if self.bends(b)}
        # forks that turn as a whole so their primary chord points where the source's does
        self.swings = {
            a: b
            for a, b in self.primary.items()
            if b is not None and len(self.children[a]) > 1 and self.pivots.get(b) is None
        }
        self.align = self._alignments()
        self.scale = self._scale()

    def joint_of(self, role: str) -> int | None:
        """The target joint paired for ``role``, if any."""
        return next((t for t, r in self.label.items() if r == role), None)

    def legs(self) -> list[tuple[int, int]]:
        """(source, target) joints of both upper legs, when both are paired."""
        legs = [(self.s_of[t], t) for t, label in self.label.items() if label.endswith("UpperLeg")]
        return legs if len(legs) == 2 else []

    def chords(self, a: int, c: int | None) -> tuple[np.ndarray, np.ndarray] | None:
        """Rest chords (target, source) from pair ``a`` toward child pair ``c``, followed
        down primary children past zero-length bones (CMU's LowerBack sits on the Hips)."""
        while c is not None:
            ct = self.p0t[c] - self.p0t[a]
            cs = self.p0s[self.s_of[c]] - self.p0s[self.s_of[a]]
            if np.linalg.norm(ct) > self.eps_t and np.linalg.norm(cs) > self.eps_s:
                return ct, cs
            c = self.primary[c]
        return None

    def bends(self, b: int) -> bool:
        """Whether the chain from ``b``'s parent pair bends with the source's: a limb or
        the spine does; the branches of a pelvis or a ribcage (hips to thighs, chest to
        shoulders) are rigid with it and keep the target's shape."""
        a = self.parent_pair[b]
        return len(self.children[a]) == 1 or self.primary[a] == b

    def sits_on_parent(self, j: int) -> bool:
        """Whether target joint ``j`` has no length from its parent (CMU's LowerBack on its
        Hips): such a joint sets no bone's direction."""
        return bool(np.linalg.norm(self.target.rest_translations[j]) <= self.eps_t)

    # ---- structure -------------------------------------------------------------------

    def _find_pivot(self, b: int) -> int | None:
        """Where the chain from ``b``'s parent pair turns to point at ``b``: the parent
        pair itself, or, on a fork (the hips toward the chest), the chain's first joint of
        its own that has a length; None when the chain has no such joint."""
        a = self.parent_pair[b]
        if self.label[a].endswith("Foot"):
            return None  # a foot keeps its tilt, not its bone's direction (feet.py)
        if len(self.children[a]) == 1:
            return a
        rest_a = self.p0t[a]
        return next(
            (
                j
                for j in self.interior[b]
                if j not in self.shared and np.linalg.norm(self.p0t[j] - rest_a) > self.eps_t
            ),
            None,
        )

    def _descendant_pairs(self, t: int) -> int:
        return sum(1 + self._descendant_pairs(c) for c in self.children[t])

    def _pair_ancestors(self, t: int) -> list[int]:
        out = [t]
        while out[-1] in self.parent_pair:
            out.append(self.parent_pair[out[-1]])
        return out

    def _find_primary(self, t: int) -> int | None:
        """The child pair whose bone the pair's alignment follows exactly: toward the
        chest from the hips, toward the head from the chest, else the longest branch."""
        kids = self.children[t]
        if not kids:
            return None
        for role in _TOWARD.get(self.label[t], ()):
            goal = self.joint_of(role)
            for c in kids:
                if goal is not None and c in self._pair_ancestors(goal):
                    return c
        return max(kids, key=self._descendant_pairs)

    def _alignments(self) -> dict[int, np.ndarray]:
        """B per pair: swing from the parent pair's onto the chord to the primary child,
        then the best twist about that bone for the other children."""
        out: dict[int, np.ndarray] = {}
        for t in sorted(self.s_of):
            parent = self.parent_pair.get(t)
            b = out[parent] if parent is not None else rot.identity_quaternions()
            primary = self.primary[t]
            chords = self.chords(t, primary) if primary is not None else None
            if chords is None:
                out[t] = b
                continue
            ct, cs = chords
            b = rot.quat_multiply(rot.shortest_arc(rot.quat_apply(b, ct), cs), b)
            others = [self.chords(t, c) for c in self.children[t] if c != primary]
            others = [o for o in others if o is not None]
            if others:
                b = rot.quat_multiply(_twist_fit(cs, b, others), b)
            out[t] = b
        for t, label in self.label.items():  # parents first: a foot before its toes
            if label.endswith("Foot"):
                out[t] = feet.standing_turn(self.target, t, self.source, self.s_of[t], out[t])
            elif label.endswith("Toes"):
                up = self.parent_pair.get(t)
                out[t] = out[up] if up is not None and self.label[up].endswith("Foot") else out[t]
        return out

    def _scale(self) -> float:
        """Target leg length over source leg length (1 for a copy). Without paired legs
        (an upper body), the torso's: hips to head, neck or chest; else standing heights."""
        ratios = []
        for side in SIDES:
            found = leg_chain(self.joint_of, side)
            if found is None:
                continue
            ls = leg_length(self.source, [self.s_of[t] for t in found])
            lt = leg_length(self.target, found)
            if ls > 0 and lt > 0:
                ratios.append(lt / ls)
        if ratios:
            return float(np.mean(ratios))
        top = next((t for t in map(self.joint_of, ("head", "neck", "chest")) if t), None)
        if top is not None:
            ls = np.linalg.norm(self.p0s[self.s_of[top]] - self.p0s[self.s_of[self.hips]])
            lt = np.linalg.norm(self.p0t[top] - self.p0t[self.hips])
        else:
            ls, lt = ops.standing_height(self.source), ops.standing_height(self.target)
        return float(lt / ls) if ls > 0 and lt > 0 else 1.0


def _pair_tree(
    target: Skeleton, s_of: dict[int, int], hips: int
) -> tuple[dict[int, int], dict[int, list[int]]]:
    """Parent pair and the unpaired joints between, for every pair under the hips (pairs
    elsewhere have no hips to hang from and are left out)."""
    parent_pair: dict[int, int] = {}
    interior: dict[int, list[int]] = {}
    for t in sorted(s_of):
        if t == hips:
            continue
        above = target.ancestors(t)[1:]
        j = next((a for a in above if a in s_of), None)
        if j is None or hips not in target.ancestors(j):
            continue
        parent_pair[t] = j
        interior[t] = above[: above.index(j)][::-1]
    return parent_pair, interior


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
    ankle = float(wp[foot, 1] - ops.lowest_under(rest, [foot])[0])
    thigh = float(np.linalg.norm(wp[lower] - wp[upper]))
    shin = float(np.linalg.norm(wp[foot] - wp[lower]))
    return thigh + shin + ankle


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
