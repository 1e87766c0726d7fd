"""Joint names as USD path identifiers, by a reversible rule.

A USD prim name must match ``[A-Za-z_][A-Za-z0-9_]*``. Every other character becomes
``_xHHHH_`` (its code point in hex), a leading digit gets a ``_`` in front, and the
original names are stored on the Skeleton (custom data ``motionconv:jointNames``) so the
reader restores them exactly: ``mixamorig:Hips`` -> ``mixamorig_x003A_Hips``.
"""

from __future__ import annotations

import re

from motionconv.plugin_api import unique_names

_INVALID = re.compile(r"[^A-Za-z0-9_]")
_ESCAPE = re.compile(r"_x([0-9A-F]{4})_")


def to_identifier(name: str) -> str:
    ident = _INVALID.sub(lambda m: f"_x{ord(m.group(0)):04X}_", name)
    if not ident or ident[0].isdigit():
        ident = "_" + ident
    return ident


def from_identifier(ident: str) -> str:
    """Undo ``to_identifier`` (used only when a file has no stored original names)."""
    if ident.startswith("_") and len(ident) > 1 and ident[1].isdigit():
        ident = ident[1:]
    return _ESCAPE.sub(lambda m: chr(int(m.group(1), 16)), ident)


def unique_identifiers(names: tuple[str, ...]) -> list[str]:
    """Identifiers for joint names; two names may map to one identifier, so later ones
    are made unique as every format does."""
    return unique_names(to_identifier(name) for name in names)[0]
