"""What a conversion would lose: the kinds of data a format cannot hold (its
``FormatSpec.cannot_hold``), checked on the motion about to be written."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .motion import Motion
from .ops import skeleton_height, translation_deviation


def _moving_joint_translations(motion: Motion) -> bool:
    moves = translation_deviation(motion) > 1e-9 * max(skeleton_height(motion.skeleton), 1e-9)
    return bool(np.any(moves & (motion.skeleton.parents >= 0)))


# key -> (what the warning calls it, whether the motion has any of it)
CHECKS: dict[str, tuple[str, Callable[[Motion], bool]]] = {
    "scale": (
        "per-joint scale",
        lambda m: m.scales is not None and float(np.abs(m.scales - 1.0).max(initial=0.0)) > 1e-9,
    ),
    "tracking flags": (
        "tracking flags (joints marked untracked in some frames)",
        lambda m: m.valid is not None and not bool(m.valid.all()),
    ),
    "timestamps": (
        "the original timestamps (only the frame grid is written)",
        lambda m: m.times is not None,
    ),
    "joint translations": ("moving translations of non-root joints", _moving_joint_translations),
    "multiple roots": ("more than one root joint", lambda m: len(m.skeleton.roots) > 1),
}


def losses(motion: Motion, cannot_hold: tuple[str, ...]) -> list[str]:
    """What of ``cannot_hold`` this motion actually has (and a write would drop). Entries
    that are not keys of CHECKS are free text and cannot be checked."""
    return [CHECKS[key][0] for key in cannot_hold if key in CHECKS and CHECKS[key][1](motion)]
