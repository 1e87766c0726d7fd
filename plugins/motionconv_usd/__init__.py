"""USD (UsdSkel) writer and reader for motionconv; usd-core loads only when used."""

from __future__ import annotations

from motionconv.plugin_api import FormatSpec, Option, hookimpl

WRITE_OPTIONS = (
    Option("units", str, "m", "stage length unit (metersPerUnit)", ("m", "cm", "mm", "in")),
    Option(
        "mesh",
        str,
        "auto",
        "a skinned bone mesh so viewers show a figure: auto (on for .usdz), on, off",
        ("auto", "on", "off"),
    ),
)
READ_OPTIONS = (
    Option("skeleton", str, None, "path of the Skeleton prim to read (default: the first)"),
)


@hookimpl
def motionconv_register_formats(register) -> None:
    register(
        FormatSpec(
            name="usd",
            extensions=(".usda", ".usdc", ".usdz", ".usd"),
            description="Universal Scene Description, UsdSkel (usd-core)",
            reader="motionconv_usd.reader:read_usd",
            writer="motionconv_usd.writer:write_usd",
            read_options=READ_OPTIONS,
            write_options=WRITE_OPTIONS,
            extra="usd",
            cannot_hold=("timestamps", "tracking flags"),
            layout_meta=("units", "usd:meters_per_unit", "usd:up_axis"),
        )
    )
