"""Loading built-in and third-party plugins; a broken plugin is reported, not fatal."""

from __future__ import annotations

import importlib
import os
import sys
from dataclasses import dataclass, field
from importlib import metadata

import pluggy

from . import hookspecs
from .registry import FormatSpec, Registry

ENTRY_POINT_GROUP = "motionconv.plugins"
PLUGINS_VARIABLE = "MOTIONCONV_PLUGINS"  # "bvh,usd": only these; "none": no plugin at all


@dataclass
class PluginInfo:
    """One plugin as ``motionconv plugins`` shows it."""

    name: str
    module: str
    source: str  # "built-in" or "entry point"
    formats: list[str] = field(default_factory=list)
    error: str | None = None


class PluginHost:
    """The plugin manager, the registry it filled, and what failed to load."""

    def __init__(self) -> None:
        self.manager = pluggy.PluginManager(hookspecs.PROJECT)
        self.manager.add_hookspecs(hookspecs)
        self.registry = Registry()
        self.plugins: list[PluginInfo] = []

    def add(self, name: str, module_name: str, source: str) -> None:
        info = PluginInfo(name=name, module=module_name, source=source)
        self.plugins.append(info)
        try:
            module = importlib.import_module(module_name)
            self.manager.register(module, name=module_name)
            self.manager.check_pending()
        except Exception as exc:  # any import or registration failure is reported
            if self.manager.has_plugin(module_name):
                self.manager.unregister(name=module_name)
            info.error = f"{type(exc).__name__}: {exc}"
            return
        collected: list[FormatSpec] = []
        try:
            self.manager.subset_hook_caller(
                "motionconv_register_formats",
                remove_plugins=[p for p in self.manager.get_plugins() if p is not module],
            )(register=collected.append)
            for spec in collected:
                spec.plugin = name
                self.registry.register(spec)
                info.formats.append(spec.name)
        except Exception as exc:
            info.error = f"{type(exc).__name__}: {exc}"
            self.manager.unregister(module)

    def load(self) -> PluginHost:
        """Every plugin from the entry-point group (motionconv's own formats are entry points
        of its distribution too), restricted by MOTIONCONV_PLUGINS when it is set."""
        allowed = _allowed()
        seen = set()
        points = sorted(
            _entry_points(), key=lambda ep: (_distribution(ep) != "motionconv", ep.name)
        )
        for ep in points:
            module_name = ep.value.split(":")[0]
            if module_name in seen or (allowed is not None and ep.name not in allowed):
                continue
            seen.add(module_name)
            source = "built-in" if _distribution(ep) == "motionconv" else "entry point"
            self.add(ep.name, module_name, source)
        return self


def _allowed() -> set[str] | None:
    """The plugin names MOTIONCONV_PLUGINS allows (None: all of them)."""
    value = os.environ.get(PLUGINS_VARIABLE)
    if value is None:
        return None
    names = {n.strip() for n in value.split(",") if n.strip()}
    return set() if names <= {"none"} else names


def _distribution(ep: metadata.EntryPoint) -> str | None:
    dist = getattr(ep, "dist", None)
    return dist.metadata["Name"].lower() if dist is not None else None


def _entry_points() -> list[metadata.EntryPoint]:
    try:
        return list(metadata.entry_points(group=ENTRY_POINT_GROUP))
    except Exception as exc:  # a broken distribution's metadata must not stop the CLI
        print(f"motionconv: warning: cannot list plugins: {exc}", file=sys.stderr)
        return []


_HOST: PluginHost | None = None


def host() -> PluginHost:
    """The process-wide plugin host, loaded on first use."""
    global _HOST
    if _HOST is None:
        _HOST = PluginHost().load()
    return _HOST


def registry() -> Registry:
    return host().registry


def reset() -> None:
    """Forget loaded plugins (tests install plugins and load again)."""
    global _HOST
    _HOST = None
