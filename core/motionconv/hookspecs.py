"""pluggy hook specifications of the ``motionconv`` project."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pluggy

PROJECT = "motionconv"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def motionconv_register_formats(register: Callable[[Any], None]) -> None:
    """Call ``register(FormatSpec(...))`` once for every format the plugin provides."""


@hookspec
def motionconv_add_commands(subparsers: Any) -> None:
    """Add subcommands to the ``motionconv`` CLI (an argparse subparsers object).

    A command sets ``func=callable(args) -> int`` as its parser default.
    """
