"""ARKit body-tracking captures (ARBodyAnchor / ARSkeleton3D) for motionconv."""

from __future__ import annotations

from motionconv.plugin_api import FormatSpec, Option, hookimpl

from .motcap import sniff as is_motcap
from .smoothing import SMOOTH_BETA, SMOOTH_MIN_CUTOFF_HZ

READ_OPTIONS = (
    Option(
        "fps",
        float,
        None,
        "resample onto exactly t0 + k/fps; default: the capture's "
        "nominal rate (median interval snapped to a common rate, 24 to 240 Hz; 24 for "
        "motcap takes)",
        above=0,
    ),
    Option(
        "max_gap",
        float,
        0.25,
        "seconds of missing or untracked frames to interpolate; "
        "longer gaps hold the last pose and are reported",
        min=0,
    ),
    Option(
        "origin",
        str,
        "floor",
        "floor: first frame's hips above the origin facing +Z, "
        "lowest foot joint on y=0; first-frame: first frame's root at the origin facing "
        "+Z; world: ARKit's world coordinates",
        ("floor", "first-frame", "world"),
    ),
    Option(
        "joints",
        str,
        "tracked",
        "the 28 tracked joints ARKit solves (every command's "
        "default), body (all but fingers and face), or all 91",
        ("tracked", "body", "all"),
    ),
    Option("smooth", bool, False, "One Euro filter on rotations and root position"),
    Option(
        "smooth_min_cutoff",
        float,
        SMOOTH_MIN_CUTOFF_HZ,
        "One Euro cutoff at rest, Hz (lower: smoother)",
        above=0,
    ),
    Option(
        "smooth_beta",
        float,
        SMOOTH_BETA,
        "One Euro speed coefficient (higher: less lag)",
        min=0,
    ),
    Option(
        "scale_factor",
        str,
        "apply",
        "estimated_scale_factor: scale the bones by its "
        "median, or ignore it (our captures only: recorder apps do not store it)",
        ("apply", "ignore"),
    ),
)


def sniff(head: bytes) -> bool:
    """Recognised by content, not by the extension: our capture's header format field,
    a tyraX take's magic number, or a motcap take's layout."""
    return b'"arkit-body-capture"' in head[:8192] or head.startswith(b"TMCP") or is_motcap(head)


@hookimpl
def motionconv_register_formats(register) -> None:
    register(
        FormatSpec(
            name="arkit",
            extensions=(".jsonl", ".json", ".jsonl.gz", ".json.gz", ".tmocap"),
            description="ARKit body tracking: our capture (JSON Lines / JSON, gzip), Blender "
            "Motion Capture takes (motcap), tyraX takes (.tmocap)",
            reader="motionconv_arkit.reader:read_arkit",
            sniff=sniff,
            read_options=READ_OPTIONS,
            claims=(".tmocap",),
        )
    )
