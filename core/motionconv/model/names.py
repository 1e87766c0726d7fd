"""Joint names made unique by one rule, for every format.

A file may repeat a joint name (a BVH exporter's two ``LeftHand``), and a writer's own
spelling of names (USD identifiers, three.js-safe names) may map two names onto one. The
first keeps its name; each later one gets ``_N``, the smallest N from 2 not yet taken.
"""

from __future__ import annotations

from collections.abc import Iterable

SUFFIX = "_{n}"


def unique_names(names: Iterable[str]) -> tuple[list[str], dict[str, str]]:
    """The names made unique, and each renamed one's original (new -> old)."""
    names = list(names)
    taken = set(names)
    used: set[str] = set()
    out: list[str] = []
    renamed: dict[str, str] = {}
    for name in names:
        if name not in used:
            used.add(name)
            out.append(name)
            continue
        n = 2
        while f"{name}{SUFFIX.format(n=n)}" in taken:
            n += 1
        candidate = f"{name}{SUFFIX.format(n=n)}"
        taken.add(candidate)
        used.add(candidate)
        out.append(candidate)
        renamed[candidate] = name
    return out, renamed
