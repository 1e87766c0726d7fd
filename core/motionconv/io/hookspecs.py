"""pluggy hook specifications of the ``motionconv`` project."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .registry import FormatSpec

import pluggy

PROJECT = "motionconv"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def motionconv_register_formats(register: Callable[[FormatSpec], None]) -> None:
    """Call ``register(FormatSpec(...))`` once for every format the plugin provides."""


@hookspec
def motionconv_add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add subcommands to the ``motionconv`` CLI (an argparse subparsers object).

    A command sets ``func=callable(args) -> int`` as its parser default; giving it
    ``parents=[subparsers.motionconv_common]`` adds the ``--debug`` and ``-q`` every command
    takes.
    """
