"""Read a BVH file into the neutral model (metres, +Y up, identity rest rotations)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionconv.plugin_api import (
    UNIT_METRES,
    Motion,
    ReadError,
    Skeleton,
    all_finite,
    ops,
    rest_up_axis,
    rows_per_block,
    unique_names,
    warn,
)
from motionconv.plugin_api import rotations as rot

from .hierarchy import POSITION, ROTATION, Hierarchy, parse_hierarchy
from .motion_data import parse_frame_time, read_motion_header, read_values, snap_frame_rate

_TYPICAL_HEIGHT_M = 1.7


_CMU_NAMES = {"LHipJoint", "RHipJoint", "LowerBack"}
_MAKEHUMAN_NAMES = {"UpArm_L", "LoArm_L", "UpLeg_L", "LoLeg_L", "Clavicle_L"}
_COMMON_UNITS = ("m", "cm", "mm", "in")  # what auto picks by height alone


def guess_units(height: float, names: tuple[str, ...] | list[str] = ()) -> tuple[str, str]:
    """The file's unit and why: the CMU skeleton (its names, a span of 15-40 units) is in
    the CMU database's 1/0.45 inch, MakeHuman's rig in decimetres; otherwise the common
    unit that makes the rest skeleton closest to a person's height (log scale)."""
    known = set(names)
    if len(known & _CMU_NAMES) >= 2 and 15 <= height <= 40:
        return "cmu", "the CMU skeleton (LHipJoint, LowerBack) in its 1/0.45-inch unit"
    if len(known & _MAKEHUMAN_NAMES) >= 2 and 8 <= height <= 30:
        return "dm", "MakeHuman's rig, in decimetres"
    if height <= 0:
        return "m", "no rest extent to judge by"
    unit = min(
        _COMMON_UNITS, key=lambda u: abs(np.log(height * UNIT_METRES[u] / _TYPICAL_HEIGHT_M))
    )
    return (
        unit,
        f"the unit that makes the rest skeleton ({height:.4g} file units) about a person's height",
    )


def guess_up(skeleton: Skeleton) -> str:
    """Z when the rest pose stands along +Z (its head above its feet, ``rest_up_axis``:
    video2bvh's files, whose head is the neck's End Site), or, where its feet or head are
    not found by role, when its hips-to-head direction is mostly +Z; else Y."""
    by_roles = rest_up_axis(skeleton)
    if by_roles is not None:
        return "Z" if by_roles == "+Z" else "Y"
    names = [n.lower() for n in skeleton.names]
    head = next((i for i, n in enumerate(names) if n.endswith("head")), None)
    if head is None:
        head = next((i for i, n in enumerate(names) if "head" in n), None)
    if head is None:
        return "Y"
    pos = ops.rest_world(skeleton)[1]
    d = pos[head] - pos[0]
    size = float(np.linalg.norm(d))
    return "Z" if size > 0 and d[2] > 0.7 * size else "Y"


def _upright(path: Path, motion: Motion, up: str) -> Motion:
    """The motion Y-up, as the model wants; a Z-up file is turned (and says so)."""
    axis = guess_up(motion.skeleton) if up == "auto" else up.upper()
    motion.meta["bvh:up_axis"] = axis
    if axis == "Y":
        return motion
    if up == "auto":
        warn(
            "the rest pose stands along +Z: read as a Z-up file and turned Y-up "
            "(-r up=Y reads it as it is)",
            path,
        )
    turned = ops.convert_up_axis(motion, "Z", "Y")
    turned.meta["bvh:up_axis"] = axis
    return turned


def _unique_names(path: Path, names: list[str]) -> tuple[list[str], dict[str, str]]:
    """Make duplicate joint names unique (``name_2``), remembering the originals."""
    out, renamed = unique_names(names)
    if renamed:
        warn(
            f"{len(renamed)} duplicate joint name(s) made unique, e.g. "
            f"{next(iter(renamed.values()))!r} -> {next(iter(renamed))!r}; BVH output "
            f"restores the originals",
            path,
        )
    return out, renamed


def _rest_positions(h: Hierarchy) -> np.ndarray:
    """Rest positions of the joints in file units (rest rotations are identity)."""
    pos = np.zeros((len(h.joints), 3))
    for j, (node, p) in enumerate(zip(h.joints, h.parents)):
        pos[j] = np.asarray(node.offset) + (pos[p] if p >= 0 else 0.0)
    return pos


def _rest_height(h: Hierarchy) -> float:
    """Extent of the rest joints in file units.

    End Sites are left out: writers add them to bare leaves, and the guess must not
    change when a file is written and read again.
    """
    return float(np.max(np.ptp(_rest_positions(h), axis=0)))


def _interpolate_nan(path: Path, values: np.ndarray, labels: list[str]) -> np.ndarray:
    """Fill non-finite samples linearly from the same channel's finite neighbours."""
    bad = ~np.isfinite(values)
    frames = np.arange(values.shape[0])
    out = values.copy()
    for c in np.flatnonzero(bad.any(axis=0)):
        good = ~bad[:, c]
        if good.any():
            out[:, c] = np.interp(frames, frames[good], values[good, c])
        else:
            out[:, c] = 0.0
            warn(f"channel {labels[c]} has no finite value in any frame; set to 0", path)
    warn(
        f"interpolated {int(bad.sum())} non-finite value(s) in {int(bad.any(axis=0).sum())} "
        f"channel(s)",
        path,
    )
    return out


def read_bvh(
    path: Path,
    *,
    units: str,
    scale: float | None,
    up: str,
    position_channels: str,
    nan: str,
    fps: float | None,
) -> Motion:
    """Read ``path``. The options arrive validated, with their defaults, from the plugin's
    option table (see its help)."""
    path = Path(path)
    encoding = _probe_encoding(path)
    try:
        with open(path, encoding=encoding, newline=None) as fh:
            motion = _read_open(path, fh, units, scale, position_channels, nan, fps)
    except UnicodeDecodeError:
        if encoding == "latin-1":
            raise
        warn("not UTF-8; read as Latin-1 (joint names may differ)", path)
        with open(path, encoding="latin-1", newline=None) as fh:
            motion = _read_open(path, fh, units, scale, position_channels, nan, fps)
    return _upright(path, motion, up)


def _probe_encoding(path: Path) -> str:
    """UTF-8 (BOM allowed) unless the file's start says otherwise; refuses binary data."""
    with open(path, "rb") as fh:
        head = fh.read(65536)
    if b"\x00" in head[:4096]:
        raise ReadError(
            path, "not a BVH file (binary data); expected text starting with HIERARCHY", line=1
        )
    cut = head.rfind(b"\n") if len(head) == 65536 else len(head)
    try:
        head[:cut].decode("utf-8-sig")
        return "utf-8-sig"
    except UnicodeDecodeError:
        warn("not UTF-8; read as Latin-1 (joint names may differ)", path)
        return "latin-1"


def _read_hierarchy_lines(path: Path, fh) -> list[str]:
    """Lines up to (not including) the MOTION line; the file is left after it."""
    lines: list[str] = []
    while True:
        line = fh.readline()
        if not line:
            if not any(ln.strip() for ln in lines):
                raise ReadError(path, "empty file; expected a BVH HIERARCHY", line=1)
            parse_hierarchy(path, lines)  # a broken hierarchy is the more precise error
            raise ReadError(path, "no MOTION section after the hierarchy", line=len(lines) + 1)
        text = line.rstrip("\r\n")
        if not lines or not any(ln.strip() for ln in lines):
            first = text.strip()
            if first and not first[:9].upper().startswith(("HIERARCHY", "ROOT")):
                raise ReadError(
                    path,
                    f"not a BVH file: expected HIERARCHY, got {first[:40]!r}",
                    line=len(lines) + 1,
                )
        if text.strip().upper() == "MOTION":
            return lines
        lines.append(text)


@dataclass
class _Layout:
    """How the MOTION columns map onto the joints."""

    layouts: list[list[str]]  # each joint's channel list, as written
    positions: list[tuple[int, int, int]]  # (joint, axis, column)
    rotation_groups: dict[str, list[tuple[int, list[int]]]]  # axes -> (joint, columns)
    labels: list[str]  # "joint.channel" of every column
    columns: int


def _read_open(
    path: Path,
    fh,
    units: str,
    scale: float | None,
    position_channels: str,
    nan: str,
    fps: float | None,
) -> Motion:
    """Read an open BVH file: hierarchy, column layout, values, rotations, translations."""
    hier_lines = _read_hierarchy_lines(path, fh)
    hierarchy = parse_hierarchy(path, hier_lines)
    layout = _column_layout(path, hierarchy)
    declared, frame_time_text, first_data_line = read_motion_header(path, fh, len(hier_lines) + 2)
    frame_time_line = first_data_line - 1
    block = read_values(path, fh, first_data_line, layout.columns, declared, frame_time_line - 1)
    rate = _frame_rate(path, fps, frame_time_text, frame_time_line)
    values = _finite(path, block, layout.labels, nan)
    names, renamed = _unique_names(path, [n.name for n in hierarchy.joints])
    _check_model_size(path, values.shape[0], len(names), frame_time_line - 1)
    offsets = np.array([n.offset for n in hierarchy.joints], dtype=np.float64)
    rotations = _rotations(values, layout.rotation_groups, len(names))
    unit, why, scale = _units(path, _rest_height(hierarchy), names, units, scale)
    translations, mode = _translations(
        path, values, offsets, layout.positions, position_channels, scale
    )
    tips_parent = np.array([e.parent for e in hierarchy.end_sites], dtype=np.int64)
    tips = np.array([e.offset for e in hierarchy.end_sites], dtype=np.float64).reshape(-1, 3)
    skeleton = Skeleton(
        names=tuple(names),
        parents=np.array(hierarchy.parents, dtype=np.int64),
        rest_translations=offsets * scale,
        rest_rotations=rot.identity_quaternions((len(names),)),
        tip_parents=tips_parent,
        tip_offsets=tips * scale,
    )
    meta = {
        "source_format": "bvh",
        "units": unit,
        # The format's own facts are namespaced; per-joint ones are keyed by joint name, so
        # every operation on joints carries them (ops.subset, ops.reorder).
        "bvh:units_detected": why,
        "bvh:metres_per_unit": scale,
        "bvh:position_channels": mode if layout.positions else f"{mode} (no position channels)",
        "bvh:frame_time": frame_time_text,
        "bvh:channels": dict(zip(names, layout.layouts)),
        # Each joint's Euler order, axes as in the product R = R_a R_b R_c: a neutral
        # key other writers (FBX) keep.
        "rotation_orders": _rotation_orders(names, layout.layouts),
    }
    if renamed:
        meta["bvh:original_names"] = renamed
    del values
    # Every rotation above is a closed-form conversion of finite angles (or normalised).
    return Motion.with_unit_rotations(
        skeleton=skeleton, fps=rate, rotations=rotations, translations=translations, meta=meta
    )


def _column_layout(path: Path, hierarchy: Hierarchy) -> _Layout:
    """One entry per channel column, in file order; unknown channels are skipped."""
    layout = _Layout([], [], {}, [], 0)
    unknown: list[str] = []
    for j, node in enumerate(hierarchy.joints):
        layout.layouts.append(list(node.channels))
        axes: list[str] = []
        cols: list[int] = []
        for name in node.channels:
            key = name.upper()
            layout.labels.append(f"{node.name}.{name}")
            if key in POSITION:
                layout.positions.append((j, POSITION[key], layout.columns))
            elif key in ROTATION:
                axes.append(ROTATION[key])
                cols.append(layout.columns)
            else:
                unknown.append(f"{node.name}.{name}")
            layout.columns += 1
        if axes:
            layout.rotation_groups.setdefault("".join(axes), []).append((j, cols))
    if unknown:
        warn(
            f"ignored {len(unknown)} channel(s) of unknown kind, e.g. {unknown[0]!r} "
            f"(their columns are skipped)",
            path,
        )
    return layout


def _frame_rate(path: Path, fps: float | None, frame_time_text: str, line: int) -> float:
    if fps is not None:  # the option table checks it is positive
        return float(fps)
    return snap_frame_rate(parse_frame_time(path, frame_time_text, line), frame_time_text)


def _rotation_orders(names: list[str], layouts: list[list[str]]) -> dict[str, str]:
    """Joint -> the order of its three rotation channels (``ZXY``), where it has three."""
    out = {}
    for name, channels in zip(names, layouts):
        axes = "".join(c[0].upper() for c in channels if c.lower().endswith("rotation"))
        if len(axes) == 3 and len(set(axes)) == 3:
            out[name] = axes
    return out


# A joint-frame of the model: a rotation and a translation, float64.
_BYTES_PER_JOINT_FRAME = 7 * 8
_LEAST_BUDGET = 1 << 30


def _check_model_size(path: Path, frames: int, joints: int, line: int) -> None:
    """Refuse a motion whose arrays would dwarf the file: joints without channels cost no
    bytes in the file but a rotation and a translation each in every frame, so a damaged
    file can ask for terabytes (100,002 frames of 30,018 joints: 89.5 GiB)."""
    size = path.stat().st_size
    need = frames * joints * _BYTES_PER_JOINT_FRAME
    if need > max(_LEAST_BUDGET, 64 * size):
        raise ReadError(
            path,
            f"{frames} frames of {joints} joints would take {need / (1 << 30):.1f} GiB of "
            f"memory for a file of {size / (1 << 20):.1f} MiB (most joints have no "
            f"channels): refused as damaged",
            line=line,
        )


def _finite(path: Path, block, labels: list[str], nan: str) -> np.ndarray:
    """The values, with non-finite ones an error (naming frame and channel) or filled."""
    values = block.values
    if all_finite(values):
        return values
    bad = ~np.isfinite(values)
    if nan == "error":
        frame, col = (int(i) for i in np.argwhere(bad)[0])
        raise ReadError(
            path,
            f"non-finite value {values[frame, col]} in frame {frame}, "
            f"channel {labels[col]} (reader option nan=interpolate fills it "
            f"from neighbouring frames)",
            line=block.line_of_value(frame * values.shape[1] + col),
        )
    return _interpolate_nan(path, values, labels)


def _rotations(
    values: np.ndarray, rot_groups: dict[str, list[tuple[int, list[int]]]], count: int
) -> np.ndarray:
    """Rotations (F, J, 4): one closed-form Euler conversion per distinct axis sequence;
    joints with one or two rotation channels use the completed order with zero missing
    angles; joints without any keep identity."""
    frames = values.shape[0]
    rotations = np.empty((frames, count, 4))
    covered = np.zeros(count, dtype=bool)
    for axes, members in rot_groups.items():
        joints = np.array([jj for jj, _ in members])
        cols = np.array([cc for _, cc in members])  # (n, len(axes))
        covered[joints] = True
        if len(axes) == 3 and len(set(axes)) == 3:
            _euler_blocks(values, rotations, axes, joints, cols)
            continue
        q = None  # repeated or partial axis lists: a product of single-axis rotations
        for k, axis in enumerate(axes):
            unit = np.zeros(3)
            unit["XYZ".index(axis)] = 1.0
            qk = rot.axis_angle_to_quat(unit, np.radians(values[:, cols[:, k]]))
            q = qk if q is None else rot.quat_multiply(q, qk)
        rotations[:, joints] = rot.normalize(q)
    rotations[:, ~covered] = rot.identity_quaternions()
    return rotations


def _euler_blocks(
    values: np.ndarray, rotations: np.ndarray, axes: str, joints: np.ndarray, cols: np.ndarray
) -> None:
    """Three-axis Euler channels into ``rotations``, in blocks of frames (motionconv.blocks'
    size keeps the conversion's ~30 passes in cache). Evenly spaced columns and joints (the
    usual layout) are strided views written in place; anything else is gathered."""
    source = [_spaced(cols[:, k]) for k in range(3)]
    target = _spaced(joints)
    step = rows_per_block(len(joints))
    for lo in range(0, values.shape[0], step):
        hi = min(lo + step, values.shape[0])
        degrees = [values[lo:hi, src] for src in source]
        if isinstance(target, slice):
            rot.euler_to_quat_parts(
                degrees,
                axes,
                scale=np.pi / 360.0,
                out=[rotations[lo:hi, target, a] for a in range(4)],
            )
            continue
        parts = rot.euler_to_quat_parts(degrees, axes, scale=np.pi / 360.0)
        for axis, part in enumerate(parts):
            rotations[lo:hi, target, axis] = part


def _units(
    path: Path, height: float, names: list[str], units: str, scale: float | None
) -> tuple[str, str, float]:
    """The unit, why it was chosen, and metres per file unit; unusual guesses warn."""
    if scale is not None:
        return "scale", f"given: {scale:g} m per file unit", float(scale)
    if units != "auto":
        return units, "given", UNIT_METRES[units]
    unit, why = guess_units(height, names)
    if unit not in ("m", "cm"):
        warn(
            f"units=auto: read as {unit} ({why}), the figure {height * UNIT_METRES[unit]:.2f} "
            f"m across; -r units=... or -r scale=... overrides",
            path,
        )
    return unit, why, UNIT_METRES[unit]


def _translations(
    path: Path,
    values: np.ndarray,
    offsets: np.ndarray,
    pos_cols: list[tuple[int, int, int]],
    position_channels: str,
    scale: float,
) -> tuple[np.ndarray, str]:
    """Translations in metres: the OFFSET, with position channels absolute or added to it
    (``auto``: additive only on strong evidence, with a warning)."""
    frames, count = values.shape[0], len(offsets)
    translations = np.broadcast_to(offsets * scale, (frames, count, 3)).copy()
    mode = position_channels
    if not pos_cols:
        return translations, "absolute" if mode == "auto" else mode
    pj, pa, pc = (np.array(x) for x in zip(*pos_cols))
    if mode == "auto":
        mode = _decide_position_mode(values, offsets, pj, pa, pc)
        if mode == "additive":
            warn(
                "position channels read as additive (frame 0 is at zero while the OFFSET is "
                "not); Blender reads them as absolute, which -r position_channels=absolute "
                "keeps",
                path,
            )
    channel = values[:, pc] + (offsets[pj, pa] if mode == "additive" else 0)
    translations[:, pj, pa] = channel * scale
    return translations, mode


def _spaced(index: np.ndarray) -> slice | np.ndarray:
    """A slice for an evenly spaced increasing index array (a view, not a copy)."""
    if len(index) > 1:
        step = int(index[1] - index[0])
        if step > 0 and np.all(np.diff(index) == step):
            return slice(int(index[0]), int(index[-1]) + 1, step)
    elif len(index) == 1:
        return slice(int(index[0]), int(index[0]) + 1)
    return index


def _decide_position_mode(
    values: np.ndarray, offsets: np.ndarray, pj: np.ndarray, pa: np.ndarray, pc: np.ndarray
) -> str:
    """Additive only on strong evidence: frame 0's position channels are (near) zero while
    the OFFSETs they belong to are not. Otherwise absolute, Blender's reading."""
    if values.shape[0] == 0:
        return "absolute"
    first = np.linalg.norm(values[0, pc])
    offset = np.linalg.norm(offsets[pj, pa])
    return "additive" if offset > 0 and first <= 0.02 * offset else "absolute"
