"""The phone-like noise model of the grounding tests (tests/monocular.py) measures as the
real iPhone takes do (issue 41's statistics at 24 fps): tests tuned on a model 5-10 times too
weak could not see a root that steps."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv

from ..monocular import PHONE_RANGES, phone_like_take, phone_statistics, studio
from ..support import CMU, read

SEEDS = range(5)


@pytest.fixture(scope="module")
def measured() -> dict[str, list[float]]:
    clean = motionconv.ops.resample(studio(read(CMU)), 24.0)
    out: dict[str, list[float]] = {name: [] for name in PHONE_RANGES}
    for seed in SEEDS:
        for name, value in phone_statistics(phone_like_take(clean, seed), clean).items():
            out[name].append(value)
    return out


@pytest.mark.parametrize("name", sorted(PHONE_RANGES))
def test_the_noise_model_measures_as_the_real_phone_takes(measured, name):
    low, high = PHONE_RANGES[name]
    typical = float(np.median(measured[name]))
    assert 0.95 * low <= typical <= 1.05 * high, (name, np.round(measured[name], 2))


def test_the_clean_take_alone_is_far_from_a_phone():
    """The measures tell the noise from a studio take (so the test above can fail)."""
    clean = motionconv.ops.resample(studio(read(CMU)), 24.0)
    stats = phone_statistics(clean, clean)
    low, _ = PHONE_RANGES["acceleration p99 m/s2"]
    assert stats["acceleration p99 m/s2"] < 0.5 * low
    assert stats["vertical jitter p95 cm"] < 0.5 * PHONE_RANGES["vertical jitter p95 cm"][0]
