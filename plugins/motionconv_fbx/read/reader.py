"""Read an FBX file (FBX 7.0 to 7.7, binary or ASCII) into the neutral model.

The skeleton's world transforms are composed by the whole FBX chain (``transforms``) for
every frame of the chosen take, then converted from the file's axes and unit
(GlobalSettings UpAxis, FrontAxis, CoordAxis with their signs, UnitScaleFactor) to the
model's +Y up metres, and made joint-local again. The rest pose is the bind pose where
the file has one, else the models' own transforms.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from motionconv.plugin_api import Motion, ReadError, Skeleton, ops, unique_names, warn
from motionconv.plugin_api import rotations as rot

from ..codec import ascii_parse, binary_parse
from ..codec.tree import Document
from ..facts import rotation_order
from . import takes
from .scene import Scene, read_scene
from .skeleton import bind_pose, skeleton_models, static_channels
from .transforms import evenly_scaled, local_quaternions, world_transforms

# A take is sampled on its frame grid, about 190 bytes a joint-frame while reading. Past
# 8 million joint-frames (over an hour of 100 joints at 30 fps, under 2 GB), a take needs
# keys to match: one with a hundred times more frames than its longest curve has keys has
# a damaged key time or frame rate (a key at 2^62 ticks), and sampling it would exhaust
# memory. A long take keyed frame by frame reads, whatever its length.
MAX_SAMPLES = 8_000_000
FRAMES_PER_KEY = 100


def load(path: Path) -> Document:
    """The file's node tree, binary or ASCII by its first bytes."""
    data = path.read_bytes()
    if binary_parse.is_binary(data[:32]):
        return binary_parse.parse(path, data)
    if ascii_parse.is_ascii(data[:256]):
        return ascii_parse.parse(path, data)
    raise ReadError(path, "not an FBX file (neither the binary header nor an ASCII FBX one)")


def read_fbx(path: Path, *, take: str | None) -> Motion:
    """Read ``path``; options arrive validated from the plugin's option table."""
    path = Path(path)
    scene = read_scene(path, load(path))
    models, parents = skeleton_models(scene)
    chosen = takes.choose_take(scene, take, {m.id for m in models})
    rest = [static_channels(m, scene.path) for m in models]
    statics = [dataclasses.replace(r) for r in rest]  # the take's copies, animated below
    animated = [chosen.animated.get(m.id) for m in models]
    keyed = any(chosen.has_keys(m.id) for m in models)
    if (chosen.elsewhere or chosen.animated) and not keyed:
        elsewhere = sorted(set(chosen.elsewhere))
        shown = ", ".join(elsewhere[:4]) + (
            f" and {len(elsewhere) - 4} more" if len(elsewhere) > 4 else ""
        )
        warn(
            f"take {chosen.name!r} keys no joint of the skeleton"
            + (f"; it animates {shown} (a control rig?), which is not read" if shown else "")
            + "; read as the skeleton's pose, one frame",
            path,
        )
    frames = chosen.frame_count if keyed else 1
    if frames * len(models) > MAX_SAMPLES and frames > FRAMES_PER_KEY * chosen.most_keys():
        raise ReadError(
            path,
            f"take {chosen.name!r} runs {chosen.stop - chosen.start:.6g} s at {chosen.fps:g} fps "
            f"({frames} frames of {len(models)} joints) on at most {chosen.most_keys()} keys "
            f"a curve: are its key times or frame rate damaged?",
            field=f"AnimationStack {chosen.stack.id}" if chosen.stack else "GlobalSettings",
        )
    times = chosen.times()[:frames]
    for channels, channel_set in zip(statics, animated):
        for name, parts in (channel_set or {}).items():
            setattr(channels, name, takes.sample(parts, getattr(channels, name), times))
    axes, metres = _conversion(scene)
    rest_rot, rest_pos = _rest(scene, models, parents, rest, axes, metres)
    names, renamed = unique_names(m.name for m in models)
    if renamed:
        warn(
            f"{len(renamed)} duplicate joint name(s) made unique, e.g. {next(iter(renamed))!r}",
            path,
        )
    local_rot, local_t = _locals(parents, statics, frames, axes, metres)
    rest_local_rot, rest_local_t = ops.local_from_world(parents, rest_rot[None], rest_pos[None])
    skeleton = Skeleton(
        names=tuple(names),
        parents=parents,
        rest_translations=rest_local_t[0],
        rest_rotations=rot.normalize(rest_local_rot[0]),
    )
    meta = {
        "source_format": "fbx",
        "units": "m",
        "fbx:version": scene.document.version,
        "fbx:encoding": "binary" if scene.document.binary else "ascii",
        "fbx:takes": takes.take_names(scene),
        "fbx:take": chosen.name,
        "fbx:unit_scale_factor": scene.setting("UnitScaleFactor", 1.0),
        # each joint's Euler order, axes as in the product (FBX names them the other way)
        "rotation_orders": {n: rotation_order(c.order)[::-1] for n, c in zip(names, statics)},
        "time_offset": float(times[0]) if len(times) else 0.0,
    }
    return Motion(
        skeleton=skeleton,
        fps=chosen.fps,
        rotations=local_rot,
        translations=local_t,
        meta=meta,
    )


def _conversion(scene: Scene) -> tuple[np.ndarray, float]:
    """The matrix taking the file's axes to +Y up, +Z front, +X across, and metres per
    file unit."""
    rows = []
    for axis, sign, default in (
        ("Coord", "CoordAxisSign", 0),
        ("Up", "UpAxisSign", 1),
        ("Front", "FrontAxisSign", 2),
    ):
        index = scene.setting(f"{axis}Axis", default)
        direction = scene.setting(sign, 1)
        if index not in (0, 1, 2) or direction not in (1, -1):
            warn(
                f"GlobalSettings {axis}Axis is {index!r} (sign {direction!r}); taking Y up",
                scene.path,
            )
            rows = []
            break
        rows.append(np.eye(3)[index] * direction)
    axes = np.array(rows) if rows else np.eye(3)
    if abs(abs(np.linalg.det(axes)) - 1) > 1e-9:
        warn("GlobalSettings names one axis twice; taking Y up", scene.path)
        axes = np.eye(3)
    unit = scene.setting("UnitScaleFactor", 1.0)
    if not isinstance(unit, (int, float)) or not np.isfinite(unit) or unit <= 0:
        warn(f"UnitScaleFactor {unit!r} is no length; taking centimetres", scene.path)
        unit = 1.0
    return axes, float(unit) / 100.0


def _locals(parents, nodes, frames, axes, metres) -> tuple[np.ndarray, np.ndarray]:
    """The model's joint-local rotations and translations, in its axes and metres: from
    the chain directly where every node scales evenly and the file's axes are a rotation
    (only the roots turn), else from world matrices."""
    if evenly_scaled(nodes) and np.linalg.det(axes) > 0:
        local_q, local_t = local_quaternions(parents, nodes, frames)
        local_t = local_t * metres
        if not np.array_equal(axes, np.eye(3)):
            roots = parents < 0
            turn = rot.matrix_to_quat(axes)
            local_q[:, roots] = rot.quat_multiply(turn, local_q[:, roots])
            local_t[:, roots] = np.einsum("ij,...j->...i", axes, local_t[:, roots])
        return rot.normalize(local_q), local_t
    linear, position = world_transforms(parents, nodes, frames)
    return ops.local_from_world(parents, *_to_model(linear, position, axes, metres))


def _to_model(
    linear: np.ndarray, position: np.ndarray, axes: np.ndarray, metres: float
) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (quaternions, scale taken out) and positions in metres, in the
    model's axes."""
    if not np.array_equal(axes, np.eye(3)):
        linear = axes @ linear @ axes.T
        position = np.einsum("ij,...j->...i", axes, position)
    norms = np.linalg.norm(linear, axis=-2, keepdims=True)
    rotation = linear / np.where(norms > 1e-300, norms, 1.0)
    # Sheared or mirrored nodes (rare): the nearest proper rotation, found only for them.
    gram = np.einsum("...ki,...kj->...ij", rotation, rotation)
    det = np.einsum(
        "...i,...i->...", rotation[..., 0], np.cross(rotation[..., 1], rotation[..., 2])
    )
    odd = (np.abs(gram - np.eye(3)).max(axis=(-2, -1)) > 1e-6) | (det < 0)
    if odd.any():
        u, _, vt = np.linalg.svd(rotation[odd])
        flip = np.linalg.det(u @ vt) < 0
        u[flip, :, -1] *= -1
        rotation[odd] = u @ vt
    return rot.matrix_to_quat(rotation), metres * position


def _rest(scene, models, parents, statics, axes, metres) -> tuple[np.ndarray, np.ndarray]:
    """Rest world rotations and positions: the bind pose's where it has a model, else the
    chain of the models' own transforms."""
    bound = bind_pose(scene)
    linear, position = world_transforms(parents, statics, 1)
    for j, m in enumerate(models):
        if m.id in bound:
            linear[0, j] = bound[m.id][:3, :3]
            position[0, j] = bound[m.id][:3, 3]
    world_rot, world_pos = _to_model(linear, position, axes, metres)
    return world_rot[0], world_pos[0]
