"""SMPL-family parameter files (AMASS, AIST++, pose estimators) to a Motion.

The skeleton is the family's at rest (``skeletons``), every joint frame on the world
axes, so each joint's local rotation is the file's axis-angle itself. The pelvis stands
at its rest joint plus ``trans``: scripts that drop the rest joint float or sink the
figure by its height. A Z-up file (AMASS) becomes Y-up by one turn applied to the root
alone (its rotation and position); nothing below the root changes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import Motion, ReadError, warn
from motionconv.plugin_api import rotations as rot

from . import body_model, containers
from . import params as params_
from .isolation import damage_is_a_read_error, read_in_child

# Z up to Y up: a quarter turn about +X ((x, y, z) -> (x, z, -y))
Z_TO_Y = rot.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), np.array(-np.pi / 2))


def read_smpl(path: Path, *, fps: float | None, up: str, subject: int, model: str | None) -> Motion:
    """Read ``path`` in a child process (``isolation``). The options arrive validated,
    with their defaults, from the plugin's option table."""
    options = {"fps": fps, "up": up, "subject": subject, "model": model}
    return read_in_child("motionconv_smpl.reader:read_smpl_here", Path(path), options, model)


def read_smpl_here(
    path: Path, *, fps: float | None, up: str, subject: int, model: str | None
) -> Motion:
    """The read itself, in this process: what the child runs."""
    path = Path(path)
    with damage_is_a_read_error(path, "SMPL parameters"):
        found = params_.from_container(containers.load_any(path), path, subject)
        offsets = None if model is None else body_model.rest_offsets(Path(model), found)
        return to_motion(found, path, fps=fps, up=up, offsets=offsets)


def to_motion(
    found: params_.Params,
    path: Path,
    *,
    fps: float | None,
    up: str,
    offsets: np.ndarray | None = None,
) -> Motion:
    """The Motion of one take's parameters (``fps``, ``up``: the reader's options;
    ``offsets``: rest offsets from the user's body model, else the neutral body's)."""
    if found.frame_count == 0:
        raise ReadError(path, "holds no frames")
    rate = fps or found.fps
    if rate is None:
        rate = 30.0
        warn(f"the file gives no frame rate ({found.layout}): 30 fps assumed; give -r fps=", path)
    family = found.family
    skeleton = family.skeleton(offsets)
    up_axis = found.up if up == "auto" else up
    root_rest = skeleton.rest_translations[0]
    root_pos = root_rest + found.trans
    rotations = found.rotations.copy()
    if up_axis == "Z":
        root_pos = rot.quat_apply(Z_TO_Y, root_pos)
        rotations[:, 0] = rot.quat_multiply(
            np.broadcast_to(Z_TO_Y, rotations[:, 0].shape), rotations[:, 0]
        )
    translations = np.broadcast_to(
        skeleton.rest_translations, (found.frame_count, family.joint_count, 3)
    ).copy()
    translations[:, 0] = root_pos
    meta: dict[str, Any] = {
        "units": "m",  # the joint names are the SMPL naming scheme's: roles need no table
        "smpl:family": family.name,
        "smpl:layout": found.layout,
        "smpl:gender": found.gender,
        "smpl:up": up_axis,
    }
    if found.betas is not None:
        meta["smpl:betas"] = found.betas.tolist()
    return Motion(
        skeleton=skeleton,
        fps=float(rate),
        rotations=rot.normalize(rotations),
        translations=translations,
        meta=meta,
    )
