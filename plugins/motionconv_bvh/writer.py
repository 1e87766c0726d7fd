"""Write the neutral model as BVH.

BVH needs rest orientations that are identity; a skeleton whose rest rotations are not
is rebased first (world positions unchanged). A joint with position channels has OFFSET 0
and channels that hold its whole translation: Blender's importer reads channels as
absolute and three.js adds them to the OFFSET, and with a zero OFFSET both agree. Euler angles
are continuous across frames, and the frame time carries enough digits that the frame
rate reads back exactly.
"""

from __future__ import annotations

import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from motionconv.plugin_api import (
    HUMANOID_KEY,
    Motion,
    WriteError,
    leaf_tips,
    ops,
    progress,
    unique_names,
    warn,
)
from motionconv.plugin_api import rotations as rot

from .number_text import format_rows

_FULL_POSITION = ["Xposition", "Yposition", "Zposition"]
_MAX_INDENT = 32  # tabs: deeper joints are written at this indentation (readers do not care)
_PARTIAL_TOLERANCE = 1e-7  # radians: a 1- or 2-axis joint must not lose rotation


def frame_time_text(fps: float) -> str:
    """Shortest decimal frame time that reads back (1 / float(text)) as exactly ``fps``."""
    t = 1.0 / fps
    candidates = [t]
    for direction in (np.inf, -np.inf):
        c = t
        for _ in range(4):
            c = float(np.nextafter(c, direction))
            candidates.append(c)
    for c in candidates:
        if 1.0 / c == fps:
            return repr(c)
    return repr(t)


_UNBINDABLE = re.compile(r"[\s\[\].:/]")  # three.js cannot bind tracks to these


def web_safe_names(names: list[str]) -> list[str]:
    """Names three.js can bind animation tracks to: ``[ ] . : /`` and white space become
    ``_`` (``mixamorig:Hips`` -> ``mixamorig_Hips``), kept unique."""
    return unique_names(_UNBINDABLE.sub("_", name) for name in names)[0]


def _rotation_channels(order: str) -> list[str]:
    return [f"{axis}rotation" for axis in order]


def _source_layouts(motion: Motion) -> dict[str, list[str]] | None:
    """A BVH source's channel lists (its own namespaced metadata), if the motion has them."""
    layouts = motion.meta.get("bvh:channels")
    return layouts if isinstance(layouts, dict) else None


def plan_channels(
    motion: Motion, rotation_order: str | None, positions: str, keep_partial_rotations: bool = False
) -> list[list[str]]:
    """The channel list of every joint: the source layout (repaired where it cannot hold
    the motion), else position channels where needed plus three rotation channels."""
    sk = motion.skeleton
    height = max(ops.skeleton_height(sk), 1e-9)
    moves = ops.translation_deviation(motion) > 1e-9 * height + 1e-12
    layouts = _source_layouts(motion) if positions == "auto" and rotation_order is None else None
    order = (rotation_order or "XYZ").upper()
    # Each joint's Euler order from any source that has one (an FBX file's), unless one
    # order is asked for.
    given = motion.meta.get("rotation_orders") if rotation_order is None else None
    given = given if isinstance(given, dict) else {}
    plans: list[list[str]] = []
    lost: list[str] = []
    for j, name in enumerate(sk.names):
        is_root = sk.parents[j] < 0
        layout = layouts.get(name) if layouts else None
        if layout is not None:
            plan = _repair_layout(motion, j, layout, moves[j], keep_partial_rotations)
            if any(c.endswith("position") for c in plan):
                # Written with OFFSET 0 (see _hierarchy_text): a still non-root joint needs
                # no position channels, and a moving one (or a root) needs all three.
                rotations = [c for c in plan if c.endswith("rotation")]
                plan = rotations if not (is_root or moves[j]) else _FULL_POSITION + rotations
            plans.append(plan)
            continue
        wants_position = is_root or (positions in ("auto", "moving") and moves[j])
        if not wants_position and moves[j]:
            lost.append(name)
        own = str(given.get(name, order)).upper()
        own = own if sorted(own) == ["X", "Y", "Z"] else order
        plans.append((_FULL_POSITION if wants_position else []) + _rotation_channels(own))
    if lost:
        warn(
            f"positions=root: the translation of {len(lost)} non-root joint(s) moves and "
            f"is not written (e.g. {lost[0]!r}); use positions=moving to keep it"
        )
    return plans


def _repair_layout(
    motion: Motion, j: int, layout: list[str], moves: bool, keep_partial: bool
) -> list[str]:
    """Keep a BVH joint's own channel list when it can hold the motion, else extend it.

    One- and two-axis rotation lists are completed to three axes (listed axes first)
    unless ``keep_partial``: Blender's importer cannot read them.
    """
    known = [
        c
        for c in layout
        if c.upper()
        in ("XPOSITION", "YPOSITION", "ZPOSITION", "XROTATION", "YROTATION", "ZROTATION")
    ]
    canonical = [c[0].upper() + c[1:].lower() for c in known]
    rot_axes = "".join(c[0] for c in canonical if c.endswith("rotation"))
    pos_axes = {c[0] for c in canonical if c.endswith("position")}
    name = motion.skeleton.names[j]
    out = canonical
    if len(pos_axes) < 3 and moves:
        missing_axes = [i for i, a in enumerate("XYZ") if a not in pos_axes]
        dev = np.abs(motion.translations[:, j] - motion.skeleton.rest_translations[j])
        if dev[:, missing_axes].max(initial=0.0) > 1e-12:
            warn(f"joint {name!r}: its translation moves; writing 3 position channels")
            out = _FULL_POSITION + [c for c in out if c.endswith("rotation")]
    if len(set(rot_axes)) != len(rot_axes):
        rot_axes = ""
    if 0 < len(rot_axes) < 3 and not keep_partial:
        full = rot_axes + "".join(a for a in "XYZ" if a not in rot_axes)
        warn(
            f"joint {name!r}: its {len(rot_axes)} rotation channel(s) are written as 3 "
            f"({full}) because Blender's importer cannot read fewer; "
            f"-w keep_partial_rotations=true keeps them"
        )
        return [c for c in out if c.endswith("position")] + _rotation_channels(full)
    if len(rot_axes) < 3:
        full = rot_axes + "".join(a for a in "XYZ" if a not in rot_axes)
        q = motion.rotations[:, j]
        if motion.frame_count:
            angles = rot.quat_to_euler(q, full)
            residual = rot.quat_angle(
                rot.euler_to_quat(
                    np.concatenate(
                        [angles[:, : len(rot_axes)], np.zeros((len(q), 3 - len(rot_axes)))], axis=1
                    ),
                    full,
                ),
                q,
            )
            if residual.max(initial=0.0) > _PARTIAL_TOLERANCE:
                warn(
                    f"joint {name!r}: rotates about more axes than its {len(rot_axes)} "
                    f"rotation channel(s); writing 3"
                )
                out = [c for c in out if c.endswith("position")] + _rotation_channels(full)
    return out


def _hierarchy_text(
    motion: Motion, plans: list[list[str]], scale: float, precision: int, names: list[str]
) -> str:
    sk = motion.skeleton
    fmt = f"{{:.{precision}f}}"

    def vec(v: np.ndarray) -> str:
        return " ".join(fmt.format(float(x) * scale + 0.0) for x in v)

    children: dict[int, list[int]] = {j: [] for j in range(sk.joint_count)}
    for j, p in enumerate(sk.parents):
        if p >= 0:
            children[int(p)].append(j)
    leaves = leaf_tips(sk, motion.meta.get(HUMANOID_KEY))
    tips: dict[int, list[np.ndarray]] = {}
    for p, off in zip(sk.tip_parents, sk.tip_offsets):
        tips.setdefault(int(p), []).append(off)
    lines = ["HIERARCHY"]
    # Iterative depth-first walk: (joint, depth, closing?)
    stack: list[tuple[int, int, bool]] = [(r, 0, False) for r in reversed(sk.roots)]
    while stack:
        j, depth, closing = stack.pop()
        pad = "\t" * min(depth, _MAX_INDENT)  # a very deep file stays linear in size
        if closing:
            lines.append(f"{pad}}}")
            continue
        keyword = "ROOT" if sk.parents[j] < 0 else "JOINT"
        lines.append(f"{pad}{keyword} {names[j]}")
        lines.append(f"{pad}{{")
        # A joint with position channels gets OFFSET 0 0 0: Blender's importer takes the
        # channels as the joint's whole translation, three.js adds them to the OFFSET, and
        # only a zero OFFSET reads the same in both (the channels hold the translation).
        has_position = any(c.endswith("position") for c in plans[j])
        offset = np.zeros(3) if has_position else sk.rest_translations[j]
        lines.append(f"{pad}\tOFFSET {vec(offset)}")
        plan = plans[j]
        lines.append(f"{pad}\tCHANNELS {len(plan)}" + "".join(" " + c for c in plan))
        joint_tips = tips.get(j, [])
        if not children[j] and not joint_tips:  # a leaf the skeleton gives no end
            joint_tips = [leaves[j]]
        for off in joint_tips:
            lines += [f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {vec(off)}", f"{pad}\t}}"]
        stack.append((j, depth, True))
        for c in reversed(children[j]):
            stack.append((c, depth + 1, False))
    return "\n".join(lines) + "\n"


class _Columns:
    """How the MOTION block's columns come from the model, computed a block of frames at a
    time: Euler degrees batched per rotation order (continuous across blocks) and
    position channels in the output unit."""

    def __init__(self, motion: Motion, plans: list[list[str]], scale: float) -> None:
        self.motion, self.scale = motion, scale
        self.total = sum(len(p) for p in plans)
        self.positions: list[tuple[int, int, int]] = []  # (column, joint, axis)
        groups: dict[str, tuple[list[int], list[list[int]]]] = {}
        column = 0
        for j, plan in enumerate(plans):
            rot_cols: dict[str, int] = {}
            for c in plan:
                if c.endswith("rotation"):
                    rot_cols[c[0]] = column
                else:
                    self.positions.append((column, j, "XYZ".index(c[0])))
                column += 1
            if rot_cols:
                axes = "".join(rot_cols)
                full = axes + "".join(a for a in "XYZ" if a not in axes)
                joints, cols = groups.setdefault(full, ([], []))
                joints.append(j)
                cols.append([rot_cols.get(a, -1) for a in full])
        self.groups = [
            (order, np.array(joints), np.array(cols)) for order, (joints, cols) in groups.items()
        ]

    def block(self, start: int, stop: int, carry: list | None) -> tuple[np.ndarray, list]:
        """Values of frames [start, stop) and the last frame's angles for the next block."""
        values = np.empty((stop - start, self.total))
        trans = self.motion.translations
        for column, j, axis in self.positions:
            values[:, column] = trans[start:stop, j, axis] * self.scale
        next_carry = []
        for g, (order, joints, cols) in enumerate(self.groups):
            q = self.motion.rotations[start:stop, joints]
            a, b, c = rot.quat_to_euler_parts([q[..., n] for n in range(4)], order)
            if carry is not None:  # continue from the previous block's last frame
                prev = carry[g]
                a, b, c = (np.concatenate([p[None], x]) for p, x in zip(prev, (a, b, c)))
                a, b, c = (x[1:] for x in rot.euler_continuous_parts(a, b, c, anchored=True))
            else:
                a, b, c = rot.euler_continuous_parts(a, b, c)
            next_carry.append((a[-1], b[-1], c[-1]))
            for k, part in enumerate((a, b, c)):
                present = cols[:, k] >= 0  # partial layouts write only their own axes
                values[:, cols[present, k]] = (part if present.all() else part[:, present]) * (
                    180.0 / np.pi
                )
        return values, next_carry


# Numbers per block: the formatter's temporaries (about 40 bytes a number) stay near the
# cache; 4x larger blocks wrote 10% slower and held twice the memory.
_VALUES_PER_BLOCK = 1 << 17
_MIN_FRAMES_PER_BLOCK = 16


def _write_motion(fh, columns: _Columns, frames: int, precision: int) -> None:
    """Format block k on this thread while a worker computes block k + 1 (numpy releases
    the GIL in both, so the two overlap on a multi-core machine)."""
    if frames == 0:
        return
    step = max(_MIN_FRAMES_PER_BLOCK, _VALUES_PER_BLOCK // max(columns.total, 1))
    starts = list(range(0, frames, step))
    with (
        ThreadPoolExecutor(max_workers=1) as pool,
        progress.bar(frames, "writing BVH", unit="frame") as advance,
    ):
        pending = pool.submit(columns.block, 0, min(step, frames), None)
        for n in range(len(starts)):
            values, carry = pending.result()
            if n + 1 < len(starts):
                nxt = starts[n + 1]
                pending = pool.submit(columns.block, nxt, min(nxt + step, frames), carry)
            fh.write(format_rows(values, precision))
            advance(len(values))


def write_bvh(
    motion: Motion,
    out,
    *,
    units: str,
    rotation_order: str | None,
    positions: str,
    precision: int | None,
    keep_partial_rotations: bool,
    safe_names: bool,
    up: str,
) -> None:
    """Write ``motion`` to ``out`` (motionconv's Output) as BVH. The options arrive
    validated, with their defaults, from the plugin's option table."""
    path = out.target
    if up == "auto":
        up = motion.meta.get("bvh:up_axis", "Y")  # a BVH source's own, else Y
    if not ops.has_identity_rest(motion.skeleton):
        motion = ops.rebase_rest(motion)
    if up.upper() != "Y":  # a Z-up source stays Z-up (identity rest orientations stay so)
        motion = ops.convert_up_axis(motion, "Y", up)
    # BVH lists joints depth-first, and the MOTION columns follow that listing.
    motion = ops.reorder(motion, ops.depth_first_order(motion.skeleton))
    if units == "auto":
        source_units = motion.meta.get("units") if _source_layouts(motion) is not None else None
        units = source_units if source_units in ops.UNIT_METRES else "m"
    scale = 1.0 / ops.UNIT_METRES[units]
    if precision is None:  # metres need two more decimals than centimetres for the same 0.01 um
        precision = 8 if units == "m" else 6
    plans = plan_channels(motion, rotation_order, positions, keep_partial_rotations)
    renamed = motion.meta.get("bvh:original_names") or {}
    names = [renamed.get(n, n) for n in motion.skeleton.names]
    if safe_names:
        names = web_safe_names(names)
    for n in names:
        if "\n" in n or not n.strip():
            raise WriteError(path, f"joint name {n!r} cannot be written to BVH")
    header = _hierarchy_text(motion, plans, scale, precision, names)
    columns = _Columns(motion, plans, scale)
    with open(out.path, "wb") as fh:
        fh.write(header.encode("utf-8"))
        fh.write(
            f"MOTION\nFrames: {motion.frame_count}\n"
            f"Frame Time: {frame_time_text(motion.fps)}\n".encode("ascii")
        )
        _write_motion(fh, columns, motion.frame_count, precision)
