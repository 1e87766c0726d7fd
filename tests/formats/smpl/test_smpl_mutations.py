"""Fresh mutations of every research layout (AMASS .npz, AIST++ and estimator pickles, a
joblib container, HumanML3D joints and features, MDM's results.npy) raise only
MotionConvError, quickly (the property tests' own mutator and reader)."""

from __future__ import annotations

import io
import pickle

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ...integration.test_properties import SETTINGS, byte_edit, mutate, read_mutated
from .test_smpl import GVHMR, MDM, humanml3d_features, known_poses


def _npz(**arrays) -> bytes:
    out = io.BytesIO()
    np.savez(out, **arrays)
    return out.getvalue()


def _npy(array) -> bytes:
    out = io.BytesIO()
    np.save(out, array)
    return out.getvalue()


def _seeds() -> dict[str, tuple[bytes, str]]:
    poses = known_poses(8, 52, seed=1).reshape(8, -1)
    joints = np.cumsum(np.random.default_rng(2).normal(0, 0.05, (12, 22, 3)), axis=0)
    joints[:, :, 1] += np.linspace(0, 1.6, 22)
    seeds = {
        "amass": (_npz(trans=np.zeros((8, 3)), poses=poses, mocap_framerate=120.0), "smpl"),
        "aist": (
            pickle.dumps({"smpl_poses": poses[:, :72], "smpl_trans": np.zeros((8, 3))}),
            "smpl",
        ),
        "estimator": (
            pickle.dumps({"global_orient": poses[:, :3], "body_pose": poses[:, 3:72]}),
            "smpl",
        ),
        "humanml3d": (_npy(joints.astype(np.float32)), "joints"),
        "features": (_npy(humanml3d_features(joints).astype(np.float32)), "joints"),
        "mdm": (MDM.read_bytes(), "joints"),
        "gvhmr": (GVHMR.read_bytes(), "smpl"),
    }
    try:
        import joblib
    except ImportError:
        return seeds
    out = io.BytesIO()
    joblib.dump({0: {"pose_world": poses[:, :72], "trans_world": np.zeros((8, 3))}}, out)
    seeds["wham"] = (out.getvalue(), "smpl")
    return seeds


SEEDS = _seeds()


@SETTINGS
@given(st.sampled_from(sorted(SEEDS)), st.lists(byte_edit, min_size=1, max_size=4))
def test_mutated_research_files_raise_only_motionconv_errors(layout, byte_edits):
    data, fmt = SEEDS[layout]
    read_mutated(mutate(data, byte_edits, []), "take.bin", fmt)
