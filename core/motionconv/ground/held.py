"""The one reader of the feet grounding held: the frames each foot was held on the floor,
as grounding wrote them into the motion's meta (``HELD_KEY``), for the viewer's and the
preview's dots and the retarget's plants."""

from __future__ import annotations

import numpy as np

from ..model import Motion
from .feet.stillness import HELD_KEY


def held_feet(motion: Motion, feet: list[int]) -> list[np.ndarray] | None:
    """(F,) per foot joint the frames grounding held it, when this motion is what
    grounding made (every foot named, every mask one per frame); else None (the feet are
    to be analysed afresh)."""
    held = motion.meta.get(HELD_KEY)
    if not isinstance(held, dict):
        return None
    masks = [np.asarray(held.get(motion.skeleton.names[f], ()), dtype=bool) for f in feet]
    if any(m.shape != (motion.frame_count,) for m in masks):
        return None
    return masks
