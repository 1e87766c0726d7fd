"""``arkit2bvh IN OUT``: the reference path, ARKit body capture to BVH."""

from __future__ import annotations

from motionconv.plugin_api import convert_script

main = convert_script(
    "arkit2bvh",
    "Convert an ARKit body-tracking capture to BVH (Blender, MotionBuilder, Unity, Unreal).",
    to_format="bvh",
    from_format="arkit",
)
