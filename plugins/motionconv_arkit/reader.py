"""Read an ARKit body capture into the neutral model."""

from __future__ import annotations

from pathlib import Path

from motionconv.plugin_api import Motion, ReadError, read_head

from .capture import read_capture
from .convert import capture_to_motion
from .motcap import read_motcap
from .motcap import sniff as is_motcap
from .smoothing import SMOOTH_BETA, SMOOTH_MIN_CUTOFF_HZ
from .tmocap import MAGIC, read_tmocap


def read_arkit(
    path: Path,
    *,
    fps: float | None = None,
    max_gap: float = 0.25,
    origin: str = "floor",
    joints: str = "tracked",
    smooth: bool = False,
    smooth_min_cutoff: float = SMOOTH_MIN_CUTOFF_HZ,
    smooth_beta: float = SMOOTH_BETA,
    scale_factor: str = "apply",
) -> Motion:
    """Read ``path``; see the plugin's option help for each option."""
    if max_gap < 0:
        raise ReadError(path, f"max_gap must not be negative, got {max_gap}")
    if smooth_min_cutoff <= 0:
        raise ReadError(path, f"smooth_min_cutoff must be positive, got {smooth_min_cutoff}")
    capture = _read_any(Path(path))
    return capture_to_motion(
        capture,
        fps=fps,
        max_gap=max_gap,
        origin=origin,
        joints=joints,
        smooth=smooth,
        smooth_min_cutoff=smooth_min_cutoff,
        smooth_beta=smooth_beta,
        scale_factor=scale_factor,
    )


def _read_any(path: Path):
    """Our capture format, a motcap take or a tyraX take, told apart by content."""
    head = read_head(path)
    if head.startswith(MAGIC) or path.suffix.lower() == ".tmocap":
        return read_tmocap(path)
    if is_motcap(head):
        return read_motcap(path)
    return read_capture(path)
