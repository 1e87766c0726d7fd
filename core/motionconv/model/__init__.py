"""The neutral model and the operations on it: arrays over all frames and joints.

The lowest layer: it imports nothing of motionconv but ``errors``. Skeleton and Motion
(``motion``), quaternions and Euler angles (``rotations``), whole-motion operations
(``ops``), time grids (``sampling``), cache-sized blocks (``blocks``), rotations from
positions (``solve``) and what a format cannot hold (``losses``).
"""

from __future__ import annotations

from .motion import Motion, Skeleton, all_finite

__all__ = ["Motion", "Skeleton", "all_finite"]
