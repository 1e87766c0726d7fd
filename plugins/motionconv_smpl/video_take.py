"""A video estimator's landmarks made ready to solve: lost frames repaired, the layout's
joints made from the file's columns, the frames put on an even grid, the units and the up
axis found (or taken from the options), a mirrored file put right, the estimator's jitter
smoothed without lag, and a root-relative take given a path over the floor from its
planted feet. Each thing assumed is said (a warning, and ``joints:assumed`` for
``motionconv info``).

Arrays over all frames; loops run over joints' axes and the layout's few joints.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionconv.plugin_api import ReadError, path_from_feet, root_never_moves, rotations, warn
from motionconv.plugin_api import smooth_frames as smooth

from .layout import Layout

SNAP_DEGREES = 25.0  # an up direction this close to an axis is that axis
UNIT_SCALES = {"m": 1.0, "cm": 0.01, "mm": 0.001}
SMOOTH = 0.015  # s: the estimator's jitter is smoothed over this (a Gaussian's sigma: more
# rounds off a knee's quick bend, 5.7 degrees at p95 with 0.03 on the synthetic walk)


@dataclass(frozen=True)
class Prepared:
    """Joint positions (F, J, 3) in metres, Y up, facing the file's way; the frame rate (or
    None: the file gives none); what was assumed."""

    positions: np.ndarray
    fps: float | None
    assumed: tuple[str, ...]


def prepare(
    columns: np.ndarray,
    layout: Layout,
    path: Path,
    *,
    times: np.ndarray | None,
    fps: float | None,
    units: str,
    up: str,
    keep_path: bool,
    smooth_seconds: float | None = None,
) -> Prepared:
    """Everything above, in that order, for ``columns`` (F, width, 3) in ``layout``."""
    assumed: list[str] = []
    columns = repaired(columns, path, assumed)
    joints = layout.joints_of(columns)
    if times is not None and len(times) > 1:
        joints, fps = _on_grid(joints, times, path, assumed)
    joints = joints * _metres(joints, layout, units, path, assumed)
    joints = _upright(joints, layout, up, path, assumed)
    joints = _unmirrored(joints, layout, path, assumed)
    rate = fps or layout.fps
    smooth_seconds = SMOOTH if smooth_seconds is None else smooth_seconds
    if smooth_seconds > 0:
        joints = smooth(joints, smooth_seconds * rate, ends="mirror")
    if not keep_path:
        joints = _with_path(joints, layout, rate, path, assumed)
    return Prepared(joints, fps, tuple(assumed))


def _say(text: str, path: Path, assumed: list[str]) -> None:
    warn(text, path)
    assumed.append(text)


def repaired(columns: np.ndarray, path: Path, assumed: list[str]) -> np.ndarray:
    """``columns`` with every missing landmark (NaN: the estimator lost the person, a
    Kinect joint not tracked) filled from the same landmark's frames either side."""
    lost = ~np.isfinite(columns).all(axis=-1)  # (F, W)
    if not lost.any():
        return columns
    never = np.flatnonzero(lost.all(axis=0))
    if len(never):
        raise ReadError(path, f"landmark {int(never[0])} is missing in every frame")
    frames = np.arange(len(columns))
    out = columns.copy()
    for k in np.flatnonzero(lost.any(axis=0)):
        seen = ~lost[:, k]
        for axis in range(3):
            out[:, k, axis] = np.interp(frames, frames[seen], columns[seen, k, axis])
    whole = int(lost.all(axis=1).sum())
    _say(
        f"{int(lost.any(axis=1).sum())} frame(s) miss landmarks ({whole} with none: the "
        "person was lost): filled from the frames either side",
        path,
        assumed,
    )
    return out


def _on_grid(
    joints: np.ndarray, times: np.ndarray, path: Path, assumed: list[str]
) -> tuple[np.ndarray, float]:
    """The joints on an even grid at the timestamps' median rate (linear in between)."""
    step = float(np.median(np.diff(times)))
    if step <= 0:
        raise ReadError(path, "its timestamps do not advance")
    fps = 1.0 / step
    gaps = int((np.diff(times) > 1.5 * step).sum())
    grid = np.arange(0.0, times[-1] + 0.5 * step, step)
    flat = joints.reshape(len(joints), -1)
    out = np.stack([np.interp(grid, times, flat[:, c]) for c in range(flat.shape[1])], axis=1)
    if gaps:
        _say(f"{gaps} gap(s) between frames: resampled onto {fps:.2f} fps", path, assumed)
    return out.reshape(len(grid), *joints.shape[1:]), fps


def _bone_lengths(joints: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    parents = np.array(layout.parents)
    bones = np.linalg.norm(joints[:, 1:] - joints[:, parents[1:]], axis=-1)
    return np.median(bones, axis=0), np.linalg.norm(layout.neutral[1:], axis=1)


def _metres(joints, layout, units: str, path: Path, assumed: list[str]) -> float:
    """The scale to metres: as the option says, else from the bone lengths against an
    adult's (a figure whose bones are 1000 times an adult's is in millimetres)."""
    if units != "auto":
        return UNIT_SCALES[units]
    seen, adult = _bone_lengths(joints, layout)
    ratio = float(np.median(seen / adult))
    if not np.isfinite(ratio) or ratio <= 0:
        raise ReadError(path, "its joints lie on one point: no bone has a length")
    unit = min(UNIT_SCALES, key=lambda u: abs(np.log(ratio * UNIT_SCALES[u])))
    if unit != "m":
        _say(f"the bones are {ratio:.0f} times an adult's: read as {unit}", path, assumed)
    return UNIT_SCALES[unit]


def _role_points(joints: np.ndarray, layout: Layout, role: str) -> np.ndarray:
    return joints[:, layout.index(layout.roles[role])]


def _upright(joints, layout, up: str, path: Path, assumed: list[str]) -> np.ndarray:
    """The joints turned so that up is +Y: the option's axis, else the way the head stands
    above the feet (an axis when within SNAP_DEGREES of one, else that direction)."""
    if up == "auto":
        feet = 0.5 * (
            _role_points(joints, layout, "leftFoot") + _role_points(joints, layout, "rightFoot")
        )
        rising = np.median(_role_points(joints, layout, "head") - feet, axis=0)
        direction = rising / max(float(np.linalg.norm(rising)), 1e-12)
        axis = int(np.argmax(np.abs(direction)))
        if np.degrees(np.arccos(min(1.0, abs(direction[axis])))) < SNAP_DEGREES:
            up = ("+" if direction[axis] > 0 else "-") + "XYZ"[axis]
            if up != "+Y":
                _say(f"up is {up} (the head above the feet)", path, assumed)
        else:
            _say("up is tilted from every axis: the head's direction above the feet", path, assumed)
            turn = rotations.shortest_arc(direction, np.array([0.0, 1.0, 0.0]))
            return rotations.quat_apply(turn, joints)
    up = up if up[0] in "+-" else "+" + up
    turn = {
        "+Y": np.eye(3),
        "-Y": np.diag([1.0, -1.0, -1.0]),  # half a turn about X
        "+Z": np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]),  # (x, y, z) -> (x, z, -y)
        "-Z": np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]),
        "+X": np.array([[0, 1.0, 0], [-1.0, 0, 0], [0, 0, 1.0]]),
        "-X": np.array([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]]),
    }[up.upper()]
    return joints @ turn.T


def _unmirrored(joints, layout, path: Path, assumed: list[str]) -> np.ndarray:
    """The joints mirrored across X when the file's left side is on the figure's right:
    its heels-to-toes (``layout.ahead``) point behind the way its left and up make."""
    if not layout.ahead:
        return joints
    left = _role_points(joints, layout, "leftUpperLeg") - _role_points(
        joints, layout, "rightUpperLeg"
    )
    left += _role_points(joints, layout, "leftUpperArm") - _role_points(
        joints, layout, "rightUpperArm"
    )
    forward = np.cross(left, [0.0, 1.0, 0.0])
    ahead = sum(joints[:, layout.index(b)] - joints[:, layout.index(a)] for a, b in layout.ahead)
    if np.median(np.einsum("fi,fi->f", forward, ahead)) >= 0:
        return joints
    _say("the file is mirrored (its left side on the figure's right): X flipped", path, assumed)
    return joints * np.array([-1.0, 1.0, 1.0])


def _with_path(joints, layout, fps: float, path: Path, assumed: list[str]) -> np.ndarray:
    """A root-relative take (its root never moves across the floor) walked over the floor
    by its planted feet (``path_from_feet``); any other as it is."""
    sides = ("left", "right")
    ankles = np.stack([_role_points(joints, layout, f"{s}Foot") for s in sides], axis=1)
    if not root_never_moves(joints[:, 0], ankles):
        return joints
    points = np.concatenate([_foot_points(joints, layout, s, fps) for s in sides], axis=1)
    across = path_from_feet(points, fps)
    _say(
        "the root never moves across the floor (root-relative): its path is recovered from "
        "the planted feet (-r path=off keeps the file's)",
        path,
        assumed,
    )
    moved = joints.copy()
    moved[..., 0] += across[:, None, 0]
    moved[..., 2] += across[:, None, 1]
    return moved


FOOT = (0.06, 0.13)  # m: a lifter's ankle point above the floor, and the toes ahead of it
LANDING = 0.03  # s: the ankle's height is smoothed over this to tell it coming down
SINKING = 0.05  # m/s: an ankle coming down faster than this is landing on its heel


def _foot_points(joints, layout, side: str, fps: float) -> np.ndarray:
    """(F, P, 3) a foot's points: the ankle and every landmark under it (heel, toes). A
    layout with the ankle alone (Human3.6M) gets its toes where an adult's are, ahead of
    the ankle the way the figure faces and on the floor, closer in as the heel rises, so
    that the foot rolls onto them as a foot does; while the ankle comes down (the heel
    landing first) they are in the air, at the ankle's height."""
    foot = layout.index(layout.roles[f"{side}Foot"])
    under = [k for k, p in enumerate(layout.parents) if p == foot]
    if under:
        return joints[:, [foot, *under]]
    ankle = joints[:, foot]
    left = _role_points(joints, layout, "leftUpperLeg") - _role_points(
        joints, layout, "rightUpperLeg"
    )
    forward = np.cross(left, [0.0, 1.0, 0.0])
    forward[:, 1] = 0.0
    forward /= np.maximum(np.linalg.norm(forward, axis=-1, keepdims=True), 1e-12)
    floor = np.percentile(ankle[:, 1], 5) - FOOT[0]
    reach = np.hypot(*FOOT)
    rise = np.clip(ankle[:, 1] - floor, 0.0, reach)
    toes = ankle + forward * np.sqrt(reach**2 - rise**2)[:, None]
    toes[:, 1] = np.maximum(floor, ankle[:, 1] - reach)  # a raised foot's toes hang below
    # a foot coming down lands on its heel, under the ankle: its toes are still in the air
    sinking = np.gradient(smooth(ankle[:, 1], LANDING * fps)) * fps < -SINKING
    toes[sinking, 1] = ankle[sinking, 1]
    return np.stack([ankle, toes], axis=1)
