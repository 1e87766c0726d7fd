"""How much a pickle may build, and what its result would expand to.

A pickle's memo lets one object stand in many places: ``x = [x0, x0]`` thirty levels
deep is a few hundred bytes and 2**30 leaves to whatever walks it (a ``str()``, a
``np.asarray``). So the machine counts every object it pushes (memo references
included) against ``Budget.objects``, and before a result is returned ``check`` measures
its expanded size, each shared object counted every time it is reached, in one pass over
the distinct objects: a result larger than the budget, nested deeper than it, or holding
itself is refused before anything expands it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .base import Pending, Refused

CONTAINERS = (list, tuple, dict, set, frozenset)


@dataclass
class Budget:
    """Limits for one file (shared by the pickles nested in it): objects pushed, the
    expanded result's objects and characters, its nesting, and the bytes a container's
    decompression or storages may take. Generous for research files (a 10-minute
    pose-estimator track is about a million objects)."""

    objects: int = 10_000_000
    expanded: int = 20_000_000
    characters: int = 256 << 20
    depth: int = 100
    inflated: int = 1 << 30

    def spend(self, count: int) -> None:
        """Count ``count`` pushes; refuse past ``objects``."""
        self.objects -= count
        if self.objects < 0:
            raise Refused("it builds more objects than a motion file holds")

    def take_bytes(self, count: int, what: str) -> None:
        """Count ``count`` bytes inflated or read for ``what``; refuse past ``inflated``."""
        if count > self.inflated:
            raise Refused(
                f"{what} would take {count:,} bytes (more than {self.inflated >> 20} MB: "
                "a decompression bomb or a damaged size)"
            )
        self.inflated -= count


ATOMS = (str, bytes, int, float, complex, bool, type(None), np.generic)


def key(value: Any) -> Any:
    """``value`` as a dict key or set item: a string, a number, or a tuple of those
    (hashing a deeply nested tuple recurses in C, past any stack)."""
    if isinstance(value, ATOMS) or (
        isinstance(value, tuple) and len(value) <= 64 and all(isinstance(v, ATOMS) for v in value)
    ):
        return value
    raise Refused(f"a dict key or set item that is a {type(value).__name__}")


LEAVES = frozenset((int, float, bool, complex, type(None)))
TEXT = frozenset((str, bytes, bytearray))


def _children(obj: Any) -> Any:
    """What a container holds (a dict's keys and values), or None for a leaf."""
    kind = type(obj)
    if kind is list or kind is tuple or kind is set or kind is frozenset:
        return obj
    if kind is dict:
        return [*obj.keys(), *obj.values()]
    if isinstance(obj, np.ndarray):
        return obj.ravel().tolist() if obj.dtype == np.dtype(object) else None
    if isinstance(obj, dict):
        return [*obj.keys(), *obj.values()]
    if isinstance(obj, CONTAINERS):
        return list(obj)
    if isinstance(obj, Pending):
        raise Refused("an object that was never finished (BUILD missing or misplaced)")
    return None


def _too_large(objects: int, characters: int, budget: Budget) -> None:
    if objects > budget.expanded or characters > budget.characters:
        raise Refused(
            f"its containers share their items so that, expanded, they hold "
            f"{objects:,} objects and {characters:,} characters (a nest of shared "
            f"lists?); at most {budget.expanded:,} and {budget.characters:,}"
        )


def check(root: Any, budget: Budget) -> None:
    """Refuse ``root`` if it holds itself or something unfinished, or if expanded (each
    shared object counted wherever it is reached) it passes the budget's objects,
    characters or depth: one pass over the distinct containers."""
    sizes: dict[int, tuple[int, int, int]] = {}  # id -> (objects, characters, depth)
    open_ids: set[int] = set()
    # (container, its children, or None before it is opened)
    stack: list[tuple[Any, Any]] = [(root, None)]
    while stack:
        obj, children = stack.pop()
        key = id(obj)
        if children is None:
            if key in sizes:
                continue
            found = _children(obj)
            if found is None:
                sizes[key] = (1, len(obj) if type(obj) in TEXT else 0, 0)
                continue
            open_ids.add(key)
            stack.append((obj, found))
            for child in found:
                kind = type(child)
                if kind in LEAVES or kind in TEXT:
                    continue
                ident = id(child)
                if ident in open_ids:
                    raise Refused("a container that holds itself")
                if ident not in sizes:
                    stack.append((child, None))
            continue
        objects, characters, depth = 1, 0, 0
        for child in children:
            kind = type(child)
            if kind in LEAVES:
                objects += 1
            elif kind in TEXT:
                objects += 1
                characters += len(child)
            else:
                o, c, d = sizes[id(child)]
                objects, characters = objects + o, characters + c
                depth = d if d > depth else depth
        depth += 1
        open_ids.discard(key)
        sizes[key] = (objects, characters, depth)
        _too_large(objects, characters, budget)
        if depth > budget.depth:
            raise Refused(f"containers nested more than {budget.depth} deep")
