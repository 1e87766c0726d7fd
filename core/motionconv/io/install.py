"""How to install an optional part, said the way that works where motionconv came from: a
checkout (``pip install '/path/to/motionconv[usd]'``) or an index (``'motionconv[usd]'``)."""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import metadata
from urllib.parse import unquote, urlparse


@lru_cache(maxsize=1)
def _source() -> tuple[str | None, bool]:
    """The folder motionconv was installed from (None: an index) and whether editable."""
    try:
        text = metadata.distribution("motionconv").read_text("direct_url.json")
    except metadata.PackageNotFoundError:
        return None, False
    if not text:
        return None, False
    try:
        info = json.loads(text)
    except ValueError:
        return None, False
    url = urlparse(info.get("url", ""))
    if url.scheme != "file":
        return None, False
    return unquote(url.path), bool(info.get("dir_info", {}).get("editable"))


def pip_install(extra: str) -> str:
    """The pip command that adds ``extra`` to this installation."""
    folder, editable = _source()
    if folder is None:
        return f"pip install 'motionconv[{extra}]'"
    return f"pip install {'-e ' if editable else ''}'{folder}[{extra}]'"
