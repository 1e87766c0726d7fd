"""What a format plugin may import from motionconv: this module and the public API
(``import motionconv``). Everything else in the package is internal and may change.

A plugin's ``motionconv_register_formats(register)`` hook calls ``register(FormatSpec(...))``;
its reader and writer work on the neutral model with the helpers below.
"""

from __future__ import annotations

from .body.humanoid import (
    HUMANOID_BONES_KEY,
    HUMANOID_PARENT,
    HUMANOID_ROLES,
    humanoid_roles,
    parent_role,
)
from .body.schemes import HUMANOID_KEY
from .commands.common import (
    add_ground_flag,
    add_reading_flags,
    add_writing_flags,
    parse_pairs,
    writing_options,
)
from .commands.script import convert_script
from .errors import ModelError, MotionConvWarning, ReadError, WriteError, warn
from .ground.feet_path import path_from_feet, root_never_moves
from .ground.grounding import MONOCULAR_KEY
from .ground.leaf_tips import leaf_tips
from .ground.upright import up_axis as rest_up_axis
from .io import progress
from .io.hookspecs import hookimpl
from .io.isolated import memory_cap, read_isolated
from .io.pickles import BASE_GLOBALS as PICKLE_GLOBALS
from .io.pickles import Allowed, Pending, is_plain_dtype, load_pickle
from .io.pickles import Budget as PickleBudget
from .io.pickles import Refused as PickleRefused
from .io.registry import FormatSpec, Option, read_head
from .model import Motion, Skeleton, all_finite, ops, sampling
from .model import rotations as rotations
from .model.blocks import map_blocks, rows_per_block
from .model.names import unique_names
from .model.ops import UNIT_METRES
from .model.signals import smooth as smooth_frames
from .model.solve import solve_pose, solve_rotations
from .render.bones import bone_mesh

__all__ = [
    "PICKLE_GLOBALS",
    "Allowed",
    "Pending",
    "PickleBudget",
    "PickleRefused",
    "is_plain_dtype",
    "load_pickle",
    "HUMANOID_BONES_KEY",
    "HUMANOID_KEY",
    "HUMANOID_PARENT",
    "HUMANOID_ROLES",
    "MONOCULAR_KEY",
    "UNIT_METRES",
    "FormatSpec",
    "ModelError",
    "Motion",
    "MotionConvWarning",
    "Option",
    "ReadError",
    "Skeleton",
    "WriteError",
    "add_ground_flag",
    "add_reading_flags",
    "add_writing_flags",
    "all_finite",
    "bone_mesh",
    "convert_script",
    "hookimpl",
    "leaf_tips",
    "humanoid_roles",
    "map_blocks",
    "ops",
    "memory_cap",
    "parent_role",
    "parse_pairs",
    "path_from_feet",
    "progress",
    "rest_up_axis",
    "root_never_moves",
    "read_isolated",
    "read_head",
    "rotations",
    "rows_per_block",
    "sampling",
    "smooth_frames",
    "solve_pose",
    "solve_rotations",
    "unique_names",
    "warn",
    "writing_options",
]
