"""Issue 42 (issue 36's short bound): MDM's generated joints, solved onto one rigid
skeleton, land near the file's. The public sample in the tests holds three 60-frame
samples whose bones sweep up to 5.6 cm (the third's neck-to-head: 7.3 to 12.9 cm)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import motionconv

from ...support import ROOT, world_positions

MDM = ROOT / "tests" / "data" / "research" / "mdm_results_3x60.npy"
# p99 bound per sample: issue 36 asks 2.5 cm. The third sample's head bone sweeps 5.6 cm,
# which no rigid bone can follow within 2.5 cm (4.3 here; 6.8 before the joints were first
# moved to the nearest rigid figure).
BOUND = {0: 0.025, 1: 0.025, 2: 0.045}


@pytest.mark.parametrize("sample", [0, 1, 2])
def test_an_mdm_sample_lands_where_its_joints_were(sample):
    from motionconv_smpl.containers import load_any

    data = load_any(MDM)
    truth = np.moveaxis(data["motion"][sample], -1, 0)[: data["lengths"][sample]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = motionconv.read(MDM, sample=sample)
    error = np.linalg.norm(world_positions(motion) - truth, axis=-1)
    assert np.median(error) < 0.007
    assert np.percentile(error, 99) < BOUND[sample], np.percentile(error, 99)
    # and every bone holds one length over the take
    parents = motion.skeleton.parents
    bones = np.linalg.norm(
        world_positions(motion)[:, 1:] - world_positions(motion)[:, parents[1:]], axis=-1
    )
    assert np.ptp(bones, axis=0).max() < 1e-6
