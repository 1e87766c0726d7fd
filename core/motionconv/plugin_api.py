"""What a format plugin may import from motionconv: this module and the public API
(``import motionconv``). Everything else in the package is internal and may change.

A plugin's ``motionconv_register_formats(register)`` hook calls ``register(FormatSpec(...))``;
its reader and writer work on the neutral model with the helpers below.
"""

from __future__ import annotations

from . import ops, progress, sampling
from . import rotations as rotations
from .blocks import map_blocks, rows_per_block
from .bones import bone_mesh
from .cli import convert_script
from .errors import ModelError, MotionConvWarning, ReadError, WriteError, warn
from .hookspecs import hookimpl
from .humanoid import HUMANOID_KEY
from .model import Motion, Skeleton, all_finite
from .ops import UNIT_METRES
from .registry import FormatSpec, Option, read_head
from .solve import solve_rotations

__all__ = [
    "HUMANOID_KEY",
    "UNIT_METRES",
    "FormatSpec",
    "ModelError",
    "Motion",
    "MotionConvWarning",
    "Option",
    "ReadError",
    "Skeleton",
    "WriteError",
    "all_finite",
    "bone_mesh",
    "convert_script",
    "hookimpl",
    "map_blocks",
    "ops",
    "progress",
    "read_head",
    "rotations",
    "rows_per_block",
    "sampling",
    "solve_rotations",
    "warn",
]
