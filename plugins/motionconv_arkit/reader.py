"""Read an ARKit body capture into the neutral model."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from motionconv.plugin_api import Motion, read_head

from .capture import read_capture
from .convert import capture_to_motion
from .motcap import read_motcap
from .motcap import sniff as is_motcap
from .tmocap import MAGIC, read_tmocap


def read_arkit(path: Path, **options: Any) -> Motion:
    """Read ``path``. The options arrive validated, with their defaults, from the plugin's
    option table (``READ_OPTIONS``: their one definition) and go to the conversion."""
    return capture_to_motion(_read_any(Path(path)), **options)


def _read_any(path: Path):
    """Our capture format, a motcap take or a tyraX take, told apart by content."""
    head = read_head(path)
    if head.startswith(MAGIC) or path.suffix.lower() == ".tmocap":
        return read_tmocap(path)
    if is_motcap(head):
        return read_motcap(path)
    return read_capture(path)
