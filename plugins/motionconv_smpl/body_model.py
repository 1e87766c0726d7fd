"""The rest joints of a take's own body, from the user's SMPL-family model file.

A model file (SMPL's, SMPL-H's or SMPL-X's ``.npz``; a ``.pkl`` where it unpickles
safely: the original chumpy pickles do not, and are refused by name) holds the template
mesh ``v_template`` (V, 3), the shape blend shapes ``shapedirs`` (V, 3, B), the joint
regressor ``J_regressor`` (J, V) and the tree ``kintree_table`` (2, J). The rest joints
are ``J_regressor · (v_template + shapedirs · betas)``: the take's ``betas`` give its bone
lengths, where the neutral table gives an average body's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionconv.plugin_api import ReadError

from . import containers
from .params import Params

KEYS = ("v_template", "shapedirs", "J_regressor")


def rest_joints(model: Path, betas: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(J, 3) the model's rest joints for ``betas``, and (J,) its parents."""
    if not model.is_file():
        raise ReadError(model, "no such model file (given as -r model=)")
    data = containers.load_any(model)
    if not isinstance(data, dict) or any(k not in data for k in KEYS):
        raise ReadError(model, f"is not an SMPL-family model: it needs {', '.join(KEYS)}")
    template = _array(data, "v_template", model)
    dirs = _array(data, "shapedirs", model)
    regressor = _array(data, "J_regressor", model)
    vertices = len(template)
    if template.shape != (vertices, 3) or dirs.ndim != 3 or dirs.shape[:2] != (vertices, 3):
        raise ReadError(model, "v_template and shapedirs do not describe one mesh")
    if regressor.ndim != 2 or regressor.shape[1] != vertices:
        raise ReadError(model, f"J_regressor has shape {regressor.shape} for {vertices} vertices")
    shape = np.zeros(dirs.shape[2])
    if betas is not None:
        count = min(len(betas), len(shape))
        shape[:count] = betas[:count]
    joints = regressor @ (template + dirs @ shape)
    parents = np.full(len(joints), -1, dtype=np.int64)
    if "kintree_table" in data:
        tree = np.asarray(data["kintree_table"]).astype(np.int64)
        if tree.shape == (2, len(joints)):
            parents = np.where(np.arange(len(joints)) == 0, -1, tree[0])
    return joints, parents


def rest_offsets(model: Path, found: Params) -> np.ndarray:
    """(J, 3) rest offsets for the take's skeleton (each joint from its parent, the root's
    its rest position) from the model, whose tree must be the take's family's."""
    joints, parents = rest_joints(model, found.betas)
    family = found.family
    count = family.joint_count
    if len(joints) < count:
        raise ReadError(
            model, f"has {len(joints)} joints; the take is {family.name} ({count} joints)"
        )
    joints, parents = joints[:count], parents[:count]
    expected = np.array(family.parents)
    if not np.array_equal(parents, expected) and (parents >= 0).any():
        raise ReadError(model, f"its joint tree is not {family.name}'s (kintree_table)")
    offsets = joints - joints[np.maximum(expected, 0)]
    offsets[0] = joints[0]
    return offsets


def _array(data: dict, key: str, model: Path) -> np.ndarray:
    try:
        value = np.asarray(data[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise ReadError(model, "is not an array of numbers", field=key) from None
    if not np.isfinite(value).all():
        raise ReadError(model, "holds a value that is not a finite number", field=key)
    return value
