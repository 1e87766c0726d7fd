"""FBX (Autodesk Filmbox) reader and writer for motionconv, on numpy and zlib alone.

Layers, as Blender's FBX add-on has them: ``codec`` (the node tree; binary parse and
encode, ASCII parse), ``facts`` (what both directions know of FBX), then ``read`` and
``write``, which share nothing but those two."""

from __future__ import annotations

from motionconv.plugin_api import FormatSpec, Option, hookimpl

READ_OPTIONS = (
    Option(
        "take",
        str,
        None,
        "the take (AnimationStack) to read, by name or index (default: the first; "
        "`motionconv info` lists them)",
    ),
)
WRITE_OPTIONS = (
    Option(
        "units", str, "cm", "the file's unit (UnitScaleFactor): cm, FBX's own, or m", ("cm", "m")
    ),
    Option(
        "mesh",
        bool,
        True,
        "a skinned bone mesh (Geometry, Skin, Clusters, BindPose) so Unity and Unreal import "
        "a skeletal mesh and viewers show a figure; off writes the skeleton alone",
    ),
)


def sniff(head: bytes) -> bool:
    """Binary FBX by its magic, ASCII FBX by its header comment or first node."""
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    return (
        head.startswith(b"Kaydara FBX Binary")
        or text.startswith(b"; FBX")
        or text.startswith(b"FBXHeaderExtension:")
    )


@hookimpl
def motionconv_register_formats(register) -> None:
    register(
        FormatSpec(
            name="fbx",
            extensions=(".fbx",),
            description="Autodesk FBX: binary and ASCII 7.x read, binary 7.4 written",
            reader="motionconv_fbx.read.reader:read_fbx",
            writer="motionconv_fbx.write.writer:write_fbx",
            sniff=sniff,
            claims=(".fbx",),
            read_options=READ_OPTIONS,
            write_options=WRITE_OPTIONS,
            cannot_hold=("timestamps", "tracking flags", "scale"),
            layout_meta=("rotation_orders",),
            extra="fbx",
        )
    )
