"""``motion2gltf IN OUT``: any readable motion to glTF 2.0 (.glb or .gltf)."""

from __future__ import annotations

from motionconv.plugin_api import convert_script

main = convert_script(
    "motion2gltf", "Convert any readable motion file to glTF 2.0.", to_format="gltf"
)
