"""``motionconv check FILE [--against RAW] [--json]``: the measures a user needs to trust a
take (docs/check.md), as a table or JSON."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..api import read
from ..ground.measures import TakeMeasures, measure
from .common import add_reading_flags, parse_pairs

_POPS_SHOWN = 8


def add_command(sub: Any, common: argparse.ArgumentParser) -> None:
    check = sub.add_parser(
        "check", help="measure a take: planted-foot slide, floor contact, shake", parents=[common]
    )
    check.add_argument("file", metavar="FILE")
    check.add_argument(
        "--against", metavar="RAW", help="the take this one was made from (the same frames)"
    )
    add_reading_flags(check)
    check.add_argument("--json", action="store_true", help="machine-readable JSON")
    check.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    options = parse_pairs(args.read_option, "-r")
    motion = read(args.file, args.from_format, **options)
    raw = None if args.against is None else read(args.against, args.from_format, **options)
    found = measure(motion, raw)
    if args.json:
        print(json.dumps({"file": args.file, **found.as_dict()}, indent=2))
    else:
        print("\n".join(table(args.file, found)))
    return 0


def _cm(value: float) -> str:
    return "-" if value != value else f"{value * 100:.1f} cm"


def table(name: str, found: TakeMeasures) -> list[str]:
    """The measures as lines for a terminal."""
    lines = [f"file: {name}", "", f"{'foot':<8}{'stances':>8}{'slide p95':>12}"
             f"{'contact median':>16}{'p5':>10}{'p95':>10}"]  # fmt: skip
    for side, foot in found.feet.items():
        lines.append(
            f"{side:<8}{foot.stances:>8}{_cm(foot.slide_p95):>12}{_cm(foot.contact_median):>16}"
            f"{_cm(foot.contact_p5):>10}{_cm(foot.contact_p95):>10}"
        )
    lines += [
        "",
        f"lower foot's float (median):       {_cm(found.float_median)}",
        f"hips' acceleration p99 (24 fps):   {found.hips_accel_p99:.1f} m/s²",
        f"bone-length spread (largest):      {_cm(found.bone_spread)}"
        + (f" ({found.bone_spread_name})" if found.bone_spread_name else ""),
    ]
    shown = ", ".join(str(f) for f in found.pops[:_POPS_SHOWN])
    more = f" and {len(found.pops) - _POPS_SHOWN} more" if len(found.pops) > _POPS_SHOWN else ""
    lines.append(
        f"pops (faster than a person):       {len(found.pops)}"
        + (f": frames {shown}{more}" if shown else "")
    )
    if found.against is not None:
        a = found.against
        lines += [
            f"legs turned from the raw take:     {a.legs_max:.1f} deg (p99 {a.legs_p99:.1f})",
            f"upper body turned (about the hips): {a.upper_max:.2f} deg, "
            f"moved {a.upper_offset * 1000:.1f} mm",
        ]
    return lines
