"""``motion2fbx IN OUT``: any motion to FBX (Unity, Unreal, Maya, MotionBuilder, Blender)."""

from __future__ import annotations

from motionconv.plugin_api import convert_script

main = convert_script(
    "motion2fbx",
    "Convert a motion file (BVH, ARKit capture, glTF, USD, FBX) to binary FBX 7.4.",
    to_format="fbx",
)
