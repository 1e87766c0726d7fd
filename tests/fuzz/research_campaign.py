"""A mutation campaign through the command line, by hand: fresh mutants of each research
seed (tests/research_mutations.py) converted to BVH and shown by ``info``, each in this
process as a user's would run (the read in its child). A run is a finding when its exit
is not 0 or 1, its stderr has more than 3 lines, a traceback or an internal error.

    .venv/bin/python tests/fuzz/research_campaign.py [MUTANTS] [SEED]

Not collected by pytest (the file name does not start with test_).
"""

from __future__ import annotations

import contextlib
import io
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from motionconv.commands.main import main  # noqa: E402
from tests import research_mutations as rm  # noqa: E402


def one_run(args: list[str]) -> tuple[int, list[str]]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(args)
    return code, err.getvalue().splitlines()


def campaign(mutants: int, seed: int) -> int:
    findings = 0
    folder = Path(tempfile.mkdtemp(prefix="motionconv-campaign-"))
    for family in sorted(rm.FAMILIES):
        data, name, _ = rm.seed(family)
        rng = np.random.default_rng([seed, len(family)])
        codes: Counter = Counter()
        start = time.monotonic()
        for i in range(mutants):
            path = folder / f"{i}-{name}"
            path.write_bytes(rm.mutate(family, data, rng))
            for args in (
                ["convert", str(path), str(folder / "out.bvh"), "--force"],
                ["info", str(path)],
            ):
                code, lines = one_run(args)
                codes[(args[0], code)] += 1
                bad = code not in (0, 1) or len(lines) > 3
                bad |= any("Traceback" in ln or "internal error" in ln for ln in lines)
                if bad:
                    findings += 1
                    kept = folder / f"finding-{family}-{i}-{name}"
                    kept.write_bytes(path.read_bytes())
                    print(f"FINDING {kept} ({args[0]}, exit {code}):", *lines[:6], sep="\n  ")
            path.unlink()
        seconds = time.monotonic() - start
        said = ", ".join(f"{c} exit {k}: {n}" for (c, k), n in sorted(codes.items()))
        print(f"{family}: {mutants} mutants in {seconds:.0f} s; {said}")
    print(f"{findings} findings")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(
        campaign(
            int(sys.argv[1]) if len(sys.argv) > 1 else 120,
            int(sys.argv[2]) if len(sys.argv) > 2 else 1,
        )
    )
