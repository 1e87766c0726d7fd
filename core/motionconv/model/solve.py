"""Joint rotations from joint positions, for sources that record where joints are but not
how they are turned: phone recorders that keep only positions, depth cameras, video pose
estimators.

``solve_rotations`` takes a skeleton (its rest pose gives bone lengths and rest
orientations), per-frame positions of some joints in the roots' space (world or model),
and optionally the roots' rotations, and returns local rotations whose forward kinematics
put every recorded joint on its position (exactly, where the bone lengths agree). What
positions cannot say (a bone's twist about itself) comes from what they do determine.

The plan is derived from the skeleton and the recorded set, once, before any frame:

- **fit**: a joint with two or more recorded children whose rest offsets are not
  collinear (a chest with both shoulders and the neck) takes the rotation that best maps
  those offsets onto the recorded ones (Kabsch). Twist included: the line between the
  shoulders turns the chest.
- **aim**: a joint whose only recorded descendant is a child (a thigh aiming at the knee)
  turns its rest bone onto the recorded one. In a run of such aims (thigh, shin; or
  clavicle, upper arm, forearm) the last two bones share one bend plane, the knee's or the
  elbow's, which gives their twist; the plane's normal keeps its sign from frame to frame
  and is held from the last clearly bent frame while the limb is straight, so a straight or
  over-straightened limb never spins. Earlier bones of the run (a clavicle) take the
  smallest turn from their rest direction.
- **chain**: a joint whose only recorded descendant lies several unrecorded joints down (the
  hips' first spine joint, whose next recorded joint is the chest) spreads the bend and the
  twist evenly over the chain, with the amount of bend chosen so the chain's span equals
  the recorded distance and one turn of the whole chain putting its end on the recorded
  position. The twist spread is the end joint's own (fit) twist when it has one.
- **rest**: everything else (joints with several recorded descendants through different
  children, like the hips; hands, feet, fingers, toes, face) keeps its rest rotation
  relative to its parent. Roots take the given rotations (or their rest rotation).

All steps are vectorised over frames; the loops run over joints and a fixed number of
bisection steps, never over frames.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from . import rotations as rot
from .blocks import map_blocks
from .motion import Skeleton

STRAIGHT_DEGREES = 3.0  # bends below this hold the bend plane of the last clearly bent frame
CLEARLY_BENT_DEGREES = 15.0  # bends above this give the bend plane, in the natural sense
_HALVINGS = 5  # bisection steps for a chain's bend, then regula falsi steps to float noise
_SEARCH_STEPS = 5
CHAIN_BLOCK = 4096  # frames per block of the bend search (cache-sized)
_GRID = 7  # bend angles tried to find a chain's straightest shape


@dataclass(frozen=True)
class Step:
    """How one joint (or a chain of joints) gets its rotation."""

    kind: str  # "root", "fit", "aim", "chain" or "rest"
    joints: tuple[int, ...]  # the joints this step turns (one, or a chain's joints)
    target: int = -1  # aim / chain: the recorded joint to reach
    children: tuple[int, ...] = ()  # fit: the recorded children fitted
    hinge: tuple[int, int, int] | None = None  # aim: the three joints of the bend plane


def solve_plan(skeleton: Skeleton, recorded: np.ndarray | list[int]) -> list[Step]:
    """The steps, parents first, that ``solve_rotations`` takes for this recorded set."""
    parents = skeleton.parents
    count = skeleton.joint_count
    is_recorded = _recorded_mask(recorded, count)
    children: list[list[int]] = [[] for _ in range(count)]
    for j, p in enumerate(parents):
        if p >= 0:
            children[p].append(int(j))
    needed = _ancestors_of(parents, np.flatnonzero(is_recorded))
    steps: dict[int, Step] = {}
    inside_chain: set[int] = set()
    for j in range(count):
        if not needed[j] or j in inside_chain:
            continue
        if parents[j] < 0:
            steps[j] = Step("root", (j,))
            continue
        recorded_children = [c for c in children[j] if is_recorded[c]]
        if len(recorded_children) >= 2 and _spread(skeleton.rest_translations[recorded_children]):
            steps[j] = Step("fit", (j,), children=tuple(recorded_children))
            continue
        paths = _paths_to_recorded(j, children, is_recorded)
        if len(paths) == 1:
            path = paths[0]
            if len(path) == 2:
                steps[j] = Step("aim", (j,), target=path[1])
            else:
                steps[j] = Step("chain", tuple(path[:-1]), target=path[-1])
                inside_chain.update(path[1:-1])
            continue
        steps[j] = Step("rest", (j,))
    return _with_hinges(steps, parents)


def _recorded_mask(recorded, count: int) -> np.ndarray:
    recorded = np.asarray(recorded)
    if recorded.dtype == bool:
        return recorded.copy()
    mask = np.zeros(count, dtype=bool)
    mask[recorded.astype(np.int64)] = True
    return mask


def _ancestors_of(parents: np.ndarray, joints: np.ndarray) -> np.ndarray:
    needed = np.zeros(len(parents), dtype=bool)
    for j in joints:
        while j >= 0 and not needed[j]:
            needed[j] = True
            j = parents[j]
    return needed


def _spread(offsets: np.ndarray) -> bool:
    """Whether offsets span more than a line (so they fix a rotation, twist included)."""
    unit = offsets / np.maximum(np.linalg.norm(offsets, axis=1, keepdims=True), 1e-12)
    cross = rot.cross(unit[:, None], unit[None, :])
    return bool(np.linalg.norm(cross, axis=-1).max() > 0.05)


def _paths_to_recorded(
    j: int, children: list[list[int]], is_recorded: np.ndarray
) -> list[list[int]]:
    """Paths from ``j`` to its nearest recorded descendants (through unrecorded joints)."""
    paths, stack = [], [[j, c] for c in children[j]]
    while stack:
        path = stack.pop()
        if is_recorded[path[-1]]:
            paths.append(path)
        else:
            stack.extend(path + [g] for g in children[path[-1]])
    return paths


def _with_hinges(steps: dict[int, Step], parents: np.ndarray) -> list[Step]:
    """Give the last two bones of every run of aims their shared bend plane."""
    aims = {j: s for j, s in steps.items() if s.kind == "aim"}
    for j, step in aims.items():
        if step.target in aims:
            continue  # not the last aim of its run
        before = int(parents[j])
        if before in aims and aims[before].target == j:
            hinge = (before, j, step.target)
            steps[before] = Step("aim", (before,), target=j, hinge=hinge)
            steps[j] = Step("aim", (j,), target=step.target, hinge=hinge)
    return [steps[j] for j in sorted(steps)]


def solve_rotations(
    skeleton: Skeleton,
    positions: np.ndarray,
    recorded: np.ndarray | list[int],
    root_rotations: np.ndarray | None = None,
    *,
    straight_degrees: float = STRAIGHT_DEGREES,
) -> np.ndarray:
    """Local rotations (F, J, 4) that reproduce the recorded joints' positions (see
    ``solve_pose``)."""
    return solve_pose(
        skeleton, positions, recorded, root_rotations, straight_degrees=straight_degrees
    )[0]


def solve_pose(
    skeleton: Skeleton,
    positions: np.ndarray,
    recorded: np.ndarray | list[int],
    root_rotations: np.ndarray | None = None,
    *,
    straight_degrees: float = STRAIGHT_DEGREES,
    bones_as_recorded: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations (F, J, 4) that reproduce the recorded joints' positions, and where
    they put every joint (F, J, 3, in the roots' space: what forward kinematics of those
    rotations gives, found on the way; NaN for joints the plan does not reach).

    ``positions`` (F, J, 3) holds each recorded joint's position in the roots' space
    (other rows are ignored); ``recorded`` is a joint mask or list of indices; roots that
    are not recorded sit at their rest translation. ``root_rotations`` (F, 4) gives the
    roots' rotations (default: their rest rotations). Translations are not solved: the
    model keeps the skeleton's rest translations below the roots.
    """
    positions = np.asarray(positions, dtype=np.float64)
    frames = positions.shape[0]
    rest_q, rest_t = skeleton.rest_rotations, skeleton.rest_translations
    parents = skeleton.parents
    local = np.broadcast_to(rest_q, (frames, skeleton.joint_count, 4)).copy()
    is_recorded = _recorded_mask(recorded, skeleton.joint_count)
    plan = solve_plan(skeleton, is_recorded)
    state = _State(skeleton, positions, plan, straight_degrees)
    state.from_recorded = is_recorded if bones_as_recorded else None
    for step in plan:
        j = step.joints[0]
        if step.kind == "root":
            state.world_pos[j] = (
                positions[:, j] if is_recorded[j] else np.broadcast_to(rest_t[j], (frames, 3))
            )
            state.world_rot[j] = np.broadcast_to(
                rest_q[j] if root_rotations is None else root_rotations, (frames, 4)
            ).copy()
            local[:, j] = state.world_rot[j]
            continue
        state.place(j)
        if step.kind == "chain":
            state.chain(step)
        elif step.kind == "fit":
            state.world_rot[j] = state.fit(j, step.children)
        elif step.kind == "aim":
            state.world_rot[j] = state.aim(step)
        else:
            state.world_rot[j] = state.rest_frame(j)
    solved = [k for step in plan if step.kind != "root" for k in step.joints]
    if solved:  # every joint's rotation relative to its parent's, all at once
        world = np.stack([state.world_rot[k] for k in solved], axis=1)
        above = np.stack([state.world_rot[int(parents[k])] for k in solved], axis=1)
        local[:, solved] = rot.quat_multiply(rot.quat_conjugate(above), world)
    placed = np.full((frames, skeleton.joint_count, 3), np.nan)
    for j, where in state.world_pos.items():
        placed[:, j] = where
    return rot.normalize(local), placed


class _State:
    """World rotations and positions of the joints solved so far (only those needed)."""

    def __init__(
        self, skeleton: Skeleton, positions: np.ndarray, plan: list[Step], straight_degrees: float
    ):
        self.sk = skeleton
        self.positions = positions
        self.steps = {s.joints[0]: s for s in plan}
        self.world_rot: dict[int, np.ndarray] = {}
        self.world_pos: dict[int, np.ndarray] = {}
        self.hinge_normals: dict[tuple[int, int, int], np.ndarray] = {}
        self.rest_is_identity = np.all(skeleton.rest_rotations == (0.0, 0.0, 0.0, 1.0), axis=1)
        self.straight = np.sin(np.radians(straight_degrees))
        self.bent = np.sin(np.radians(max(CLEARLY_BENT_DEGREES, 2 * straight_degrees)))
        self.from_recorded: np.ndarray | None = None  # aim bones from recorded parents

    def start(self, j: int) -> np.ndarray:
        """Where an aimed bone from ``j`` starts: the solved joint, or the recorded one."""
        if self.from_recorded is not None and self.from_recorded[j]:
            return self.positions[:, j]
        return self.world_pos[j]

    def place(self, j: int) -> None:
        p = int(self.sk.parents[j])
        self.world_pos[j] = self.world_pos[p] + rot.quat_apply(
            self.world_rot[p], self.sk.rest_translations[j]
        )

    def rest_frame(self, j: int) -> np.ndarray:
        """``j``'s world rotation if it kept its rest rotation relative to its parent."""
        above = self.world_rot[int(self.sk.parents[j])]
        if self.rest_is_identity[j]:  # most skeletons read from joints: nothing to turn
            return above.copy()
        return rot.quat_multiply(above, self.sk.rest_rotations[j])

    # -- fit -----------------------------------------------------------------------------

    def fit(
        self, j: int, children: tuple[int, ...], centre: np.ndarray | None = None
    ) -> np.ndarray:
        """The rotation that best maps the children's rest offsets onto the recorded ones
        (about ``j``'s solved position, or ``centre``)."""
        centre = self.world_pos[j] if centre is None else centre
        local = self.sk.rest_translations[list(children)]  # (C, 3)
        world = self.positions[:, list(children)] - centre[:, None]  # (F, C, 3)
        h = np.einsum("ci,fcj->fij", local, world)
        u, _, vt = np.linalg.svd(h)
        v = np.swapaxes(vt, -1, -2)
        ut = np.swapaxes(u, -1, -2)
        d = np.sign(np.linalg.det(v @ ut))
        v[..., :, 2] *= np.where(d == 0, 1.0, d)[:, None]
        return rot.matrix_to_quat(v @ ut)

    # -- aim -----------------------------------------------------------------------------

    def aim(self, step: Step) -> np.ndarray:
        j, target = step.joints[0], step.target
        reference = self.rest_frame(j)
        bone = self.positions[:, target] - self.start(j)
        if step.hinge is None:
            rest_dir = rot.quat_apply(reference, self.sk.rest_translations[target])
            return rot.quat_multiply(rot.shortest_arc(rest_dir, bone), reference)
        a, b, c = step.hinge
        rest_normal_a = rot.cross(
            self.sk.rest_translations[b],
            rot.quat_apply(self.sk.rest_rotations[b], self.sk.rest_translations[c]),
        )
        if step.hinge not in self.hinge_normals:  # the first bone of the pair: j == a
            self.hinge_normals[step.hinge] = self._bend_normal(reference, rest_normal_a, step.hinge)
        normal = self.hinge_normals[step.hinge]
        if j == a:
            local_normal = rest_normal_a
        else:  # the second bone: its rest normal in its own frame
            local_normal = rot.quat_apply(
                rot.quat_conjugate(self.sk.rest_rotations[b]), rest_normal_a
            )
        world = _frame(bone, normal) @ np.swapaxes(
            _frame(self.sk.rest_translations[target], local_normal), -1, -2
        )
        return rot.matrix_to_quat(world)

    def _bend_normal(
        self, reference: np.ndarray, rest_normal: np.ndarray, hinge: tuple[int, int, int]
    ) -> np.ndarray:
        """The bend plane's unit normal (F, 3), world: sign kept continuous from frame to
        frame, held from the last clearly bent frame while the limb is (nearly) straight."""
        a, b, c = hinge
        first = self.positions[:, b] - self.start(a)
        second = self.positions[:, c] - self.positions[:, b]
        raw = rot.cross(first, second)
        size = np.linalg.norm(raw, axis=-1)
        bend = size / np.maximum(
            np.linalg.norm(first, axis=-1) * np.linalg.norm(second, axis=-1), 1e-300
        )
        # In the frame that takes the bone from its rest direction on its current parent by
        # the smallest turn: continuity is judged, and a straight limb's plane held, there,
        # so the body turning or the limb swinging does not count as the plane turning.
        rest_dir = rot.quat_apply(reference, self.sk.rest_translations[b])
        reference = rot.quat_multiply(rot.shortest_arc(rest_dir, first), reference)
        rel = rot.quat_apply(rot.quat_conjugate(reference), raw / np.maximum(size, 1e-300)[:, None])
        rest_unit = rest_normal / max(float(np.linalg.norm(rest_normal)), 1e-300)
        # Clearly bent: the natural sign (the bend in the rest pose's sense, as real knees
        # and elbows bend). Straight: the plane of the nearest clearly bent frame before
        # (after, at the start). Between: the plane turned to that one's side and blended
        # towards it, so a limb through straight into a little over-straightening keeps
        # its twist and bends the other way instead of spinning.
        clear = np.flatnonzero(bend > self.bent)
        if clear.size == 0:
            held = np.broadcast_to(rest_unit, rel.shape)
        else:
            last = np.clip(np.searchsorted(clear, np.arange(len(rel)), side="right") - 1, 0, None)
            held = rel[clear[last]]
        aligned = rel * np.where(np.einsum("fi,fi->f", rel, held) < 0, -1.0, 1.0)[:, None]
        weight = np.clip((bend - self.straight) / (self.bent - self.straight), 0.0, 1.0)[:, None]
        mixed = weight * aligned + (1.0 - weight) * held
        mixed /= np.linalg.norm(mixed, axis=-1, keepdims=True)
        return rot.quat_apply(reference, mixed)

    # -- chain ---------------------------------------------------------------------------

    def chain(self, step: Step) -> None:
        """Turn a chain of unrecorded joints so its end reaches the recorded target."""
        joints, target = step.joints, step.target
        sk = self.sk
        start = self.world_pos[joints[0]]
        rest_rot = [self.rest_frame(joints[0])]
        for k in joints[1:]:
            rest_rot.append(rot.quat_multiply(rest_rot[-1], sk.rest_rotations[k]))
        ends = list(joints[1:]) + [target]
        segments = np.stack(
            [rot.quat_apply(q, sk.rest_translations[e]) for q, e in zip(rest_rot, ends)], axis=1
        )  # (F, k, 3)
        rest_span = rot.unit(segments.sum(axis=1))
        wanted = self.positions[:, target] - start
        wanted_length = np.linalg.norm(wanted, axis=-1)
        wanted_dir = rot.unit(wanted)

        twist = np.zeros(len(start))
        bend_axis = rot.cross(rest_span, wanted_dir)
        end_step = self.steps.get(target)
        if end_step is not None and end_step.kind == "fit":
            end_rest = rot.quat_multiply(rest_rot[-1], sk.rest_rotations[target])
            end_fit = self.fit(target, end_step.children, centre=self.positions[:, target])
            delta = rot.quat_multiply(end_fit, rot.quat_conjugate(end_rest))
            delta = delta * np.where(delta[:, 3:] < 0, -1.0, 1.0)
            along = np.einsum("fi,fi->f", delta[:, :3], rest_span)
            twist = 2.0 * np.arctan2(along, delta[:, 3])
            twist = np.where(twist > np.pi, twist - 2 * np.pi, twist)
            twist_q = rot.axis_angle_to_quat(rest_span, twist)
            swing = rot.quat_multiply(delta, rot.quat_conjugate(twist_q))
            bend_axis = bend_axis + _rotation_vector(swing)
        side = rot.quat_apply(self.world_rot[int(sk.parents[joints[0]])], np.array([1.0, 0, 0]))
        bend_axis = bend_axis + 1e-3 * side
        bend_axis -= np.einsum("fi,fi->f", bend_axis, rest_span)[:, None] * rest_span
        bend_axis = rot.unit(bend_axis)
        count = len(joints)
        angle = map_blocks(
            functools.partial(_bend_angle, count),
            segments,
            wanted_length,
            bend_axis,
            rest_span,
            twist,
            rows=CHAIN_BLOCK,
        )
        each = _per_joint(bend_axis, rest_span, angle, twist, count)
        moved = _powers_applied(each, segments)
        turn = rot.shortest_arc(moved.sum(axis=1), wanted_dir)
        reached = np.cumsum(rot.quat_apply(turn[:, None], moved), axis=1)
        for i, k in enumerate(joints):
            power = _power(each, i + 1)
            self.world_rot[k] = rot.quat_multiply(turn, rot.quat_multiply(power, rest_rot[i]))
            if i:
                self.world_pos[k] = start + reached[:, i - 1]


def _per_joint(
    bend_axis: np.ndarray, span: np.ndarray, angle: np.ndarray, twist: np.ndarray, count: int
) -> np.ndarray:
    """The turn each chain joint adds: its share of the bend after its share of the twist."""
    return rot.quat_multiply(
        rot.axis_angle_to_quat(bend_axis, angle / count),
        rot.axis_angle_to_quat(span, twist / count),
    )


def _bend_angle(
    count: int,
    segments: np.ndarray,
    wanted_length: np.ndarray,
    bend_axis: np.ndarray,
    span: np.ndarray,
    twist: np.ndarray,
) -> np.ndarray:
    """The bend (F,) that makes the chain's span the wanted length, between its straightest
    shape (the longest span among a few bends) and the most bent."""

    def reach(angle: np.ndarray) -> np.ndarray:
        each = _per_joint(bend_axis, span, angle, twist, count)
        return np.linalg.norm(_powers_applied(each, segments, sum_only=True), axis=-1)

    grid = np.linspace(-0.5 * np.pi, np.pi, _GRID)
    spans = np.stack([reach(np.full(len(twist), g)) for g in grid], axis=1)
    best = np.argmax(spans, axis=1)
    # Between the straightest shape and the most bent the span falls smoothly with the
    # bend: halvings narrow the bracket, then regula falsi (Illinois) reaches float noise.
    a, fa = grid[best], spans[np.arange(len(best)), best] - wanted_length
    b, fb = np.full(len(twist), grid[-1]), spans[:, -1] - wanted_length
    done = (fa <= 0) | (fb >= 0)  # too short even straight, or too long even most bent
    result = np.where(fa <= 0, a, b)
    for _ in range(_HALVINGS):  # first narrow the bracket, where the span is nearly linear
        x = 0.5 * (a + b)
        fx = reach(x) - wanted_length
        longer = fx > 0
        a, fa = np.where(longer, x, a), np.where(longer, fx, fa)
        b, fb = np.where(longer, b, x), np.where(longer, fb, fx)
    for _ in range(_SEARCH_STEPS):
        gap = fb - fa  # a and b keep the root between them, either way round
        x = np.where(gap != 0, b - fb * (b - a) / np.where(gap != 0, gap, 1.0), b)
        fx = reach(x) - wanted_length
        same = np.sign(fx) == np.sign(fb)
        a, fa = np.where(same, a, b), np.where(same, 0.5 * fa, fb)
        b, fb = x, fx
    return np.where(done, result, b)


def _frame(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Orthonormal frames (columns) with axis 1 along ``first``, axis 2 in its plane with
    ``second``."""
    e1 = rot.unit(np.asarray(first, dtype=np.float64))
    second = np.asarray(second, dtype=np.float64)
    e2 = rot.unit(second - np.sum(second * e1, axis=-1, keepdims=True) * e1)
    return np.stack([e1, e2, rot.cross(e1, e2)], axis=-1)


def _rotation_vector(q: np.ndarray) -> np.ndarray:
    """Axis x angle (F, 3) of unit quaternions, the shorter way round."""
    q = q * np.where(q[..., 3:] < 0, -1.0, 1.0)
    size = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2.0 * np.arctan2(size, q[..., 3])
    return q[..., :3] * (angle / np.maximum(size, 1e-300))[..., None]


def _power(q: np.ndarray, n: int) -> np.ndarray:
    """``q`` applied ``n`` times (n >= 1), by axis and angle."""
    vector = _rotation_vector(q)
    angle = np.linalg.norm(vector, axis=-1)
    axis = vector / np.maximum(angle, 1e-300)[..., None]
    return rot.axis_angle_to_quat(axis, n * angle)


def _powers_applied(q: np.ndarray, segments: np.ndarray, sum_only: bool = False) -> np.ndarray:
    """Segment i (F, k, 3) turned by ``q`` applied i + 1 times (Rodrigues' formula about
    q's axis), or just their sum (F, 3): the chain's span."""
    vector = _rotation_vector(q)
    angle = np.linalg.norm(vector, axis=-1)
    axis = vector / np.maximum(angle, 1e-300)[..., None]
    turns = angle[:, None] * np.arange(1, segments.shape[1] + 1)  # (F, k)
    cos, sin = np.cos(turns)[..., None], np.sin(turns)[..., None]
    along = np.einsum("fi,fki->fk", axis, segments)[..., None] * axis[:, None]
    across = rot.cross(axis[:, None], segments)
    turned = segments * cos + across * sin + along * (1.0 - cos)
    return turned.sum(axis=1) if sum_only else turned
