"""The research fuzz families (.npy, .npz, .pkl, joblib, .pt): mutants of the research
files in tests/data/research, their pickles mutated opcode by opcode
(tests/research_mutations.py), each read through the real boundary. Every read gives a
Motion or a ReadError: no other exception, no child ended by a signal, out of time or
with a bad status, no read slower than the child's timeout. Each family's count of reads,
results and ReadErrors is printed.

``MOTIONCONV_FUZZ_SEED`` and ``MOTIONCONV_FUZZ_READS`` run a fresh or longer campaign.
"""

from __future__ import annotations

import os
import time
import warnings

import numpy as np
import pytest

import motionconv
from motionconv import Motion, MotionConvError

from ... import research_mutations as rm

READS = int(os.environ.get("MOTIONCONV_FUZZ_READS", "40"))
SEED = int(os.environ.get("MOTIONCONV_FUZZ_SEED", "40"))
ENDED = ("it was ended by", "no answer in", "it exited with status", "without an answer")


@pytest.mark.parametrize("family", sorted(rm.FAMILIES))
def test_a_fuzz_family_ends_each_read_in_a_motion_or_a_read_error(family, tmp_path, capsys):
    data, name, fmt = rm.seed(family)
    rng = np.random.default_rng([SEED, sorted(rm.FAMILIES).index(family)])
    counts = {"reads": 0, "motions": 0, "ReadErrors": 0}
    ended = []
    for i in range(READS):
        path = tmp_path / f"{i}-{name}"
        path.write_bytes(rm.mutate(family, data, rng))
        start = time.monotonic()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                motion = motionconv.read(path, format=fmt)
            except MotionConvError as exc:
                counts["ReadErrors"] += 1
                if any(phrase in str(exc) for phrase in ENDED):
                    ended.append(f"{path.name}: {exc}")
            else:
                assert isinstance(motion, Motion)
                counts["motions"] += 1
        counts["reads"] += 1
        assert time.monotonic() - start < 15, path
        path.unlink()
    with capsys.disabled():
        print(f"\n  {family}: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    assert not ended, ended[:3]
    assert counts["reads"] == READS
