"""Every shared corpus file reads, matches an independent evaluator, and round-trips."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops

from ...support import CORPUS, assert_same_positions, corpus_files, world_positions
from .independent import evaluate

# Files that need a reader option to be read at all (by default they are clear errors).
OPTIONS = {
    "nan_inf_values.bvh": {"nan": "interpolate"},
    "msvc_nan_tokens.bvh": {"nan": "interpolate"},
    "zero_frame_time.bvh": {"fps": 30},
}
# Real exporters' files with absolute position channels and ordinary layout.
REAL = [
    p
    for p in corpus_files()
    if "synthetic-quirks" not in str(p)
    and p.name not in ("walk1.bvh", "tilde-00_trailing_text.bvh")
]


def ids(paths):
    return [f"{p.parent.name}/{p.name}" for p in paths]


def read(path, **extra):
    return motionconv.read(path, **{**OPTIONS.get(path.name, {}), **extra})


def test_the_corpus_is_there():
    assert len(corpus_files()) >= 29  # the repository's own (more with the shared corpus)


@pytest.mark.parametrize("path", REAL, ids=ids(REAL))
def test_positions_match_an_independent_evaluator(path):
    motion = read(path)
    names, expected = evaluate(path)
    assert list(motion.skeleton.names) == names
    scale = ops.UNIT_METRES[motion.meta["units"]]
    got = world_positions(motion) / scale
    height = ops.skeleton_height(motion.skeleton) / scale
    assert got.shape == expected.shape
    assert np.abs(got - expected).max() <= 1e-9 * height


@pytest.mark.parametrize("path", corpus_files(), ids=ids(corpus_files()))
def test_rotations_are_unit_without_the_models_check(path):
    # The reader skips the model's unit-length check (Motion.with_unit_rotations).
    q = read(path).rotations
    assert np.abs(np.einsum("...i,...i->...", q, q) - 1).max(initial=0.0) <= 1e-14


@pytest.mark.parametrize("path", corpus_files(), ids=ids(corpus_files()))
def test_round_trip_keeps_positions_names_frames_fps_and_layout(path, tmp_path):
    motion = read(path)
    out = tmp_path / "out.bvh"
    motionconv.write(motion, out)
    back = motionconv.read(out)
    assert_same_positions(motion, back, rel=1e-6)
    assert back.fps == motion.fps
    assert back.meta["units"] == motion.meta["units"]
    assert back.meta["bvh:channels"] == expected_layouts(motion)
    assert back.skeleton.tip_parents.size >= motion.skeleton.tip_parents.size


@pytest.mark.parametrize("path", corpus_files(), ids=ids(corpus_files()))
def test_cli_convert_of_every_corpus_file(path, tmp_path):
    from motionconv.commands.main import main

    args = [f"-r{k}={v}" for k, v in OPTIONS.get(path.name, {}).items()]
    out = tmp_path / "c.bvh"
    assert main(["convert", str(path), str(out), *args, "-q"]) == 0
    assert_same_positions(read(path), motionconv.read(out))


def expected_layouts(motion):
    """The source layout, as written: unknown channels gone, 1- and 2-axis rotation lists
    completed to three axes (Blender cannot import them)."""
    out = {}
    sk = motion.skeleton
    for name, layout in motion.meta["bvh:channels"].items():
        known = [c for c in layout if "scale" not in c.lower()]
        axes = "".join(c[0] for c in known if c.endswith("rotation"))
        if 0 < len(axes) < 3:
            full = axes + "".join(a for a in "XYZ" if a not in axes)
            known = [c for c in known if c.endswith("position")] + [f"{a}rotation" for a in full]
        rotations = [c for c in known if c.endswith("rotation")]
        if len(rotations) < len(known):  # position channels: all three, or none if still
            j = sk.index(name)
            still = np.abs(motion.translations[:, j] - sk.rest_translations[j]).max(
                initial=0.0
            ) < 1e-9 * ops.skeleton_height(sk)
            known = (
                rotations
                if still and sk.parents[j] >= 0
                else ["Xposition", "Yposition", "Zposition"] + rotations
            )
        out[name] = known
    return out


def test_layouts_are_kept_exactly_on_request(tmp_path):
    path = CORPUS / "synthetic-quirks" / "one_dof_joint.bvh"
    motion = read(path)
    out = tmp_path / "kept.bvh"
    motionconv.write(motion, out, keep_partial_rotations=True)
    assert motionconv.read(out).meta["bvh:channels"] == motion.meta["bvh:channels"]


def test_corpus_frame_rates_snap_to_the_rate_the_exporter_meant():
    rates = {p.name: read(p).fps for p in corpus_files()}
    assert rates["01_01.bvh"] == 120  # "Frame Time: .0083333"
    assert rates["test_bvh.bvh"] == 24  # Blender's 0.041667
    assert rates["example.bvh"] in (30, 120)
    assert rates["Boxing_Toes.bvh"] == 100
    if "tilde-00_trailing_text.bvh" in rates:  # in the shared corpus only
        assert rates["tilde-00_trailing_text.bvh"] == 10
