"""``motionconv formats``: every format with its reader and writer options."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

from ..api import EVERY_WRITER, formats
from ..io.registry import Option


def add_command(sub: Any, common: argparse.ArgumentParser) -> None:
    fmts = sub.add_parser("formats", help="list formats and their options", parents=[common])
    fmts.add_argument("--json", action="store_true", help="machine-readable JSON")
    fmts.set_defaults(func=run_formats)


def _option_rows(options: Sequence[Option]) -> list[dict[str, Any]]:
    return [
        {
            "name": o.name,
            "type": o.type.__name__,
            "default": o.default,
            "choices": list(o.choices) if o.choices else None,
            "help": o.help,
        }
        for o in options
    ]


def run_formats(args: argparse.Namespace) -> int:
    rows = [
        {
            "name": f.name,
            "extensions": list(f.extensions),
            "read": f.can_read,
            "write": f.can_write,
            "description": f.description,
            "plugin": f.plugin,
            "read_options": _option_rows(f.read_options),
            "write_options": _option_rows(f.write_options),
            "cannot_hold": list(f.cannot_hold),
        }
        for f in formats()
    ]
    every_writer = _option_rows(EVERY_WRITER)
    if args.json:  # there, every writer lists the options all writers take
        for row in rows:
            row["write_options"] += every_writer if row["write"] else []
        print(json.dumps(rows, indent=2, default=str))
        return 0
    for row in rows:
        mode = ("r" if row["read"] else "-") + ("w" if row["write"] else "-")
        print(f"{row['name']:<8} {mode}  {' '.join(row['extensions']):<28} {row['description']}")
        for label, key in (("-r", "read_options"), ("-w", "write_options")):
            for opt in row[key]:
                choices = f" ({'|'.join(map(str, opt['choices']))})" if opt["choices"] else ""
                print(f"           {label} {opt['name']}={opt['default']}{choices}: {opt['help']}")
    print("every writer")
    for opt in every_writer:  # the rig's files have no default
        value = "FILE" if opt["default"] is None else opt["default"]
        choices = f" ({'|'.join(map(str, opt['choices']))})" if opt["choices"] else ""
        print(f"           -w {opt['name']}={value}{choices}: {opt['help']}")
    return 0
