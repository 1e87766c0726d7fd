"""Regression tests: every damaged file of tests/data/hostile (one per failure class found,
with tests/data/hostile/README.md saying what is wrong and what must be named) is one clear
line naming the file and the field, exit 1, nothing left behind; or, where the README allows
it, a warning and a read."""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from motionconv.commands.main import main

from ..support import require_module

HOSTILE = Path(__file__).resolve().parents[1] / "data" / "hostile"


def cases() -> list[tuple[str, str]]:
    """(file, what the README's "name" column asks for) of every row."""
    rows = []
    for line in (HOSTILE / "README.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and cells[1].endswith(
            tuple(".glb .gltf .usda .usdc .usdz .bvh .fbx + .bin".split())
        ):
            rows.append((cells[1].split(" + ")[0], cells[3]))
    return rows


CASES = cases()


def test_every_class_of_the_readme_has_its_file():
    assert len(CASES) >= 60
    assert all((HOSTILE / name).is_file() for name, _ in CASES)


@pytest.mark.parametrize("name, wanted", CASES, ids=[n for n, _ in CASES])
def test_each_hostile_file_is_one_line_naming_it_and_the_field(name, wanted, tmp_path, capsys):
    src = HOSTILE / name
    fields = re.findall(r"`([^`]+)`", wanted)
    writes = name.startswith("W") or wanted.startswith("`convert`")
    out = tmp_path / "OUT.bvh"
    start = time.perf_counter()
    code = main(["convert", str(src), str(out)] if writes else ["info", str(src)])
    assert time.perf_counter() - start < 20
    err = [ln for ln in capsys.readouterr().err.splitlines() if ": warning: " not in ln]
    if code == 0:  # allowed only where the README accepts a warning and a read or repair
        assert "warning" in wanted, f"{name} was read, but the README asks for {wanted}"
        return
    assert code == 1 and len(err) == 1, err
    assert "Traceback" not in err[0] and "internal error" not in err[0]
    if writes:
        assert str(out) in err[0] and ".tmp" not in err[0]
    else:
        assert str(src) in err[0]
    named = [f for f in fields if f not in ("convert", "OUT.bvh")]
    if named:
        assert any(f in err[0] for f in named), f"{err[0]!r} names none of {named}"
    assert not list(tmp_path.iterdir())


FINDINGS = Path(__file__).resolve().parents[1] / "data" / "fuzz"


@pytest.mark.parametrize("name", sorted(p.name for p in FINDINGS.iterdir()))
def test_fuzz_findings_stay_fixed_in_little_memory(name):
    """Inputs the atheris targets found. usdc-claims-15GB: an 8 kB crate file whose tables
    make usd-core allocate 15 GB (the reader caps the address space while usd-core reads);
    usdc-segfault: a crate file usd-core crashes on (the reader tries it in a forked child
    first)."""
    require_module("pxr")
    import subprocess
    import sys

    code = (
        "import resource, sys, motionconv\n"
        "try:\n"
        f"    motionconv.read({str(FINDINGS / name)!r})\n"
        "except motionconv.MotionConvError as exc:\n"
        "    print('error:', exc)\n"
        # the peak of this process's own memory: getrusage's ru_maxrss carries the
        # parent's peak across exec on Linux, so a large pytest process would count
        "peak = [l for l in open('/proc/self/status') if l.startswith('VmHWM')]\n"
        "print('rss', peak[0].split()[1] if peak else "
        "resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-500:]
    assert f"error: {FINDINGS / name}" in run.stdout
    rss_kb = int(run.stdout.rsplit("rss", 1)[1])
    assert rss_kb < 1_500_000, f"{rss_kb / 1e6:.1f} GB"
