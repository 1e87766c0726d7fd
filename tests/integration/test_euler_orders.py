"""Every Euler order through gimbal lock, in every client: smooth random rotations whose
middle angle passes through (or just short of) +-90 degrees, one joint per order, written
as BVH and as FBX. Our reader, three.js and (for FBX) the Autodesk FBX SDK all play them
within 1e-5 of the height on every frame: a writer that picks the wrong one of the two
Euler solutions after a lock shows a limb flung elsewhere."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motionconv
from motionconv import ops

from ..support import (
    EULER_ORDERS,
    fbx_sdk,
    gimbal_chain,
    read,
    three_name,
    threejs_play,
    world_positions,
)

CHAINS = st.builds(
    gimbal_chain,
    seed=st.integers(0, 2**31 - 1),
    frames=st.integers(30, 150),
    fps=st.sampled_from([24.0, 30.0, 60.0]),
    beyond=st.one_of(st.floats(-0.5, 0.5), st.floats(0.5, 60.0)),
    turns=st.floats(0.05, 1.0),
)


def off_by(motion: motionconv.Motion, names: list[str], positions: np.ndarray, unit: float):
    """The largest distance, as a share of the height, between ``positions`` (a client's,
    in file units of ``unit`` metres) and ours, every frame."""
    where = {three_name(n): i for i, n in enumerate(names)}
    ours = world_positions(motion)
    theirs = positions[:, [where[three_name(n)] for n in motion.skeleton.names]] * unit
    assert len(theirs) == motion.frame_count
    return float(np.abs(theirs - ours).max() / ops.skeleton_height(motion.skeleton))


def test_the_chain_passes_through_gimbal_lock_in_every_order():
    """The generator's own promise, checked with scipy: each joint's middle angle (in its
    own order) comes within a degree of +-90."""
    from scipy.spatial.transform import Rotation

    chain = gimbal_chain(seed=7, beyond=0.0)
    for k, order in enumerate(EULER_ORDERS):
        middle = Rotation.from_quat(chain.rotations[:, k + 1]).as_euler(order)[:, 1]
        assert np.abs(np.abs(np.degrees(middle)) - 90).min() < 1.0


@settings(
    max_examples=6,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(chain=CHAINS)
def test_every_order_plays_in_every_client(tmp_path, chain):
    bvh, fbx = tmp_path / "chain.bvh", tmp_path / "chain.fbx"
    motionconv.write(chain, bvh, force=True)
    motionconv.write(chain, fbx, units="m", force=True)
    for path in (bvh, fbx):
        back = read(path)
        kept = {n: back.meta["rotation_orders"][n] for n in chain.meta["rotation_orders"]}
        assert kept == chain.meta["rotation_orders"], path.suffix  # each joint keeps its order
        names = list(back.skeleton.names)
        assert off_by(chain, names, world_positions(back), 1.0) <= 1e-5, path.suffix
        played = threejs_play(path, chain.fps)
        assert off_by(chain, played.names, played.positions, 1.0) <= 1e-5, path.suffix
    sdk = fbx_sdk(fbx, int(chain.fps), tmp_path)
    played = threejs_play(sdk.glb, chain.fps, every_node=True)
    assert off_by(chain, played.names, played.positions, 1.0) <= 1e-5, sdk.describe()


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_a_bvh_written_in_one_order_plays_in_three_js(tmp_path, order):
    """The whole chain written with one order for every joint (``-w rotation_order``)."""
    chain = gimbal_chain(seed=11, beyond=5.0)
    out = tmp_path / "one.bvh"
    motionconv.write(chain, out, rotation_order=order)
    rotations = " ".join(f"{axis}rotation" for axis in order)
    channels = [line for line in out.read_text().splitlines() if "CHANNELS" in line]
    assert len(channels) == chain.skeleton.joint_count
    assert all(line.rstrip().endswith(rotations) for line in channels)
    played = threejs_play(out, chain.fps)
    assert off_by(chain, played.names, played.positions, 1.0) <= 1e-5
