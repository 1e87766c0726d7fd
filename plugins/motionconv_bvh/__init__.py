"""BVH (Biovision Hierarchy) reader and writer for motionconv."""

from __future__ import annotations

from motionconv.plugin_api import FormatSpec, Option, hookimpl

UNITS = ("auto", "m", "dm", "cm", "mm", "in", "cmu")

READ_OPTIONS = (
    Option(
        "units",
        str,
        "auto",
        "length unit of the file (cmu: the CMU database's 1/0.45 "
        "inch); auto: CMU or MakeHuman skeletons by their joint names, else the unit that "
        "makes the rest skeleton about a person's height",
        UNITS,
    ),
    Option(
        "scale",
        float,
        None,
        "metres per file unit, for any other unit (overrides units)",
        above=0,
    ),
    Option(
        "up",
        str,
        "auto",
        "the file's up axis; auto: Z when the hips-to-head direction "
        "of the rest pose is +Z (MakeHuman, AnimatedDrawings), else Y",
        ("auto", "Y", "Z"),
    ),
    Option(
        "position_channels",
        str,
        "auto",
        "position channel values include the OFFSET "
        "(absolute) or are added to it (additive); auto decides from frame 0",
        ("auto", "absolute", "additive"),
    ),
    Option(
        "nan",
        str,
        "error",
        "non-finite values: error naming frame and channel, or "
        "interpolate from neighbouring frames",
        ("error", "interpolate"),
    ),
    Option(
        "fps",
        float,
        None,
        "frame rate to use instead of the file's Frame Time (needed when it is 0)",
        above=0,
    ),
)

WRITE_OPTIONS = (
    Option(
        "units",
        str,
        "auto",
        "length unit to write; auto: the source BVH's units, else metres",
        UNITS,
    ),
    Option(
        "rotation_order",
        str,
        None,
        "Euler order for every joint (e.g. ZXY); default: "
        "each joint's order from a BVH source, else XYZ",
        ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"),
    ),
    Option(
        "positions",
        str,
        "auto",
        "position channels: auto (a BVH source's layout, "
        "else root + joints whose translation moves), root, or moving",
        ("auto", "root", "moving"),
    ),
    Option(
        "precision",
        int,
        None,
        "decimals written for every number; default 8 in metres, 6 in other units",
        min=0,
        max=17,
    ),
    Option(
        "keep_partial_rotations",
        bool,
        False,
        "write a BVH source's 1- and 2-axis "
        "rotation channel lists as they are (Blender's importer cannot read them; by "
        "default they become 3 axes)",
    ),
    Option(
        "up",
        str,
        "auto",
        "the up axis to write: auto keeps a BVH source's own (a Z-up file stays Z-up), else Y",
        ("auto", "Y", "Z"),
    ),
    Option(
        "safe_names",
        bool,
        False,
        "replace ': . / [ ]' and spaces in joint names with "
        "'_' (three.js cannot animate joints named like mixamorig:Hips)",
    ),
)


@hookimpl
def motionconv_register_formats(register) -> None:
    register(
        FormatSpec(
            name="bvh",
            extensions=(".bvh",),
            description="Biovision Hierarchy motion capture",
            reader="motionconv_bvh.reader:read_bvh",
            writer="motionconv_bvh.writer:write_bvh",
            read_options=READ_OPTIONS,
            write_options=WRITE_OPTIONS,
            cannot_hold=("scale", "tracking flags", "timestamps"),
            # What a motion retargeted onto a BVH rig keeps of the rig's file, so that it is
            # written as the rig was: channel orders, units, up axis, original names.
            layout_meta=(
                "units",
                "rotation_orders",
                "bvh:channels",
                "bvh:up_axis",
                "bvh:original_names",
            ),
        )
    )
