"""``motion2bvh IN OUT``: any readable motion to BVH, BVH options as flags."""

from __future__ import annotations

from motionconv.plugin_api import convert_script

main = convert_script("motion2bvh", "Convert any readable motion file to BVH.", to_format="bvh")
