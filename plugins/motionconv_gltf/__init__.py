"""glTF 2.0 (skinned, animated) writer and reader for motionconv; pygltflib loads on use."""

from __future__ import annotations

from motionconv.plugin_api import FormatSpec, Option, hookimpl

WRITE_OPTIONS = (
    Option(
        "embed", bool, False, ".gltf only: embed the buffer as base64 instead of a .bin beside it"
    ),
    Option(
        "mesh",
        bool,
        True,
        "a skinned bone mesh at the scene root (Blender builds an "
        "armature only with one; viewers show nothing without geometry)",
    ),
)
READ_OPTIONS = (
    Option("skin", int, None, "index of the skin whose joints to read (default: the first)", min=0),
    Option("animation", int, 0, "index of the animation to read", min=0),
)


@hookimpl
def motionconv_register_formats(register) -> None:
    register(
        FormatSpec(
            name="gltf",
            extensions=(".glb", ".gltf"),
            description="glTF 2.0 skinned animation (pygltflib)",
            reader="motionconv_gltf.reader:read_gltf",
            writer="motionconv_gltf.writer:write_gltf",
            read_options=READ_OPTIONS,
            write_options=WRITE_OPTIONS,
            extra="gltf",
            cannot_hold=("timestamps", "tracking flags"),
            # A binary glTF by its magic, whatever its extension: a VRM avatar (.vrm) or
            # animation (.vrma) is read as the glTF it is (and never written: it is not VRM).
            sniff=lambda head: head[:4] == b"glTF",
            claims=(".glb", ".gltf"),
        )
    )
