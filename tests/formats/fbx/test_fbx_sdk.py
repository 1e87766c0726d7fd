"""The Autodesk FBX SDK, the reader inside Unity, Unreal and Maya (FBX2glTF 0.9.7, built on
FBX SDK 2019.2), plays every FBX we write: the take's whole span, every joint where our
forward kinematics puts it, and the figure skinned to the joints. It also reads the real
FBX files as we do. FBX2glTF bakes at 24, 30 or 60 fps and writes glTF in metres, which
three.js then samples; positions are compared where the two frame grids meet."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv import rotations as rot
from motionconv_fbx.codec import binary_encode as encode
from motionconv_fbx.codec import binary_parse as binary

from ...support import (
    CMU,
    CORPUS,
    EXAMPLE,
    MIXAMO_SHARED,
    SDK_RATES,
    Played,
    common_frames,
    corpus_file,
    fbx_sdk,
    figure_distance,
    first_frames,
    gimbal_chain,
    posed_figure,
    read,
    three_name,
    threejs_play,
    world_positions,
)

DATA = CORPUS.parent / "fbx"


def best_rate(fps: float, frames: int) -> int:
    """The baking rate whose frames meet the take's most often."""
    return max(SDK_RATES, key=lambda r: (len(common_frames(fps, r, frames)[0]), r == fps))


def sdk_play(path, fps: float, frames: int, tmp_path, skin: bool = True):
    rate = best_rate(fps, frames)
    sdk = fbx_sdk(path, rate, tmp_path)
    return sdk, threejs_play(sdk.glb, rate, skin=skin, every_node=True), rate


def compare(motion: motionconv.Motion, played: Played, rate: int) -> float:
    """The largest distance (as a share of the height) between a joint as the SDK played
    it and as our forward kinematics puts it, over the frames both grids have."""
    ours_at, theirs_at = common_frames(motion.fps, rate, motion.frame_count)
    assert len(theirs_at) and theirs_at[-1] < len(played.positions), (
        f"the SDK played {len(played.positions)} frames at {rate} fps for a take of "
        f"{motion.frame_count} at {motion.fps}"
    )
    where = {n: i for i, n in enumerate(played.names)}
    names = [n for n in motion.skeleton.names if three_name(n) in where]
    assert names == list(motion.skeleton.names), "the SDK lost joints"
    ours = world_positions(motion)[ours_at]
    theirs = played.positions[theirs_at][:, [where[three_name(n)] for n in names]]
    return float(np.abs(ours - theirs).max() / ops.skeleton_height(motion.skeleton))


def assert_figure_follows(motion: motionconv.Motion, played: Played, rate: int, unit=1.0):
    """The client's skinned figure is our bone mesh carried by the joints, at the frames
    it was sampled at that fall on the take's grid."""
    assert played.skin_frames, "the client shows no skinned mesh"
    per_frame = motion.fps / rate
    checked = 0
    for k, i in enumerate(played.skin_frames):
        f = i * per_frame
        if abs(f - round(f)) > 1e-9 or round(f) >= motion.frame_count:
            continue
        expected = posed_figure(motion, [round(f)])[0] / unit
        distance = figure_distance(played.skin_vertices[k], expected) * unit
        assert distance <= 1e-4 * ops.skeleton_height(motion.skeleton), f"frame {i}: {distance}"
        checked += 1
    assert checked


def animated_models(path) -> int:
    """How many models our file gives a curve node to."""
    nodes = binary.parse(path, path.read_bytes()).root.children
    links = next(n for n in nodes if n.name == "Connections").children
    objects = next(n for n in nodes if n.name == "Objects").children
    curve_nodes = {o.props[0] for o in objects if o.name == "AnimationCurveNode"}
    return len({c.props[2] for c in links if c.props[0] == "OP" and c.props[1] in curve_nodes})


SOURCES = {
    "arkit capture": lambda: read(EXAMPLE),
    "cmu 01_01 (ZXY, 120 fps)": lambda: read(CMU),
    "walk01 (Mixamo names, 24 fps)": lambda: read(CORPUS / "bvh-toolbox" / "walk01.bvh"),
    "Boxing_Toes (ZXY, 100 fps)": lambda: first_frames(
        read(CORPUS / "assimp-testmodels" / "Boxing_Toes.bvh"), 600
    ),
    "mixamo bvh": lambda: read(corpus_file(MIXAMO_SHARED)),
    "gimbal chain, six orders": lambda: gimbal_chain(seed=3),
    "the example retargeted onto walk01's rig": lambda: motionconv.retarget(
        read(EXAMPLE), CORPUS / "bvh-toolbox" / "walk01.bvh"
    ),
}


@pytest.mark.parametrize("units", ["cm", "m"])
@pytest.mark.parametrize("name", sorted(SOURCES))
def test_the_sdk_plays_every_frame_of_what_we_write(tmp_path, name, units):
    motion = SOURCES[name]()
    out = tmp_path / "take.fbx"
    motionconv.write(motion, out, units=units)
    sdk, played, rate = sdk_play(out, motion.fps, motion.frame_count, tmp_path)
    duration = (motion.frame_count - 1) / motion.fps
    assert sdk.span is not None and sdk.span[0] == 0, sdk.describe()
    assert abs(sdk.span[1] / rate - duration) <= 1 / rate, sdk.describe()
    assert sdk.channels == animated_models(out) > 0, sdk.describe()
    assert any(m.startswith("figure (skinned") for m in sdk.meshes), sdk.describe()
    assert compare(motion, played, rate) <= 1e-5, sdk.describe()
    assert_figure_follows(motion, played, rate)


def test_the_skeleton_alone_plays_too(tmp_path):
    motion = read(CORPUS / "bvh-toolbox" / "walk01.bvh")
    out = tmp_path / "walk01.fbx"
    motionconv.write(motion, out, mesh=False)
    sdk, played, rate = sdk_play(out, motion.fps, motion.frame_count, tmp_path, skin=False)
    assert sdk.meshes == [] and sdk.span == (0, motion.frame_count - 1), sdk.describe()
    assert compare(motion, played, rate) <= 1e-5


def steady_turns(fps: float, seconds: float = 1.5) -> motionconv.Motion:
    """Joints turning at steady rates about one axis each (several whole turns) and a
    root moving at a steady speed: the truth at any time, whatever a player's
    interpolation between keys, so that rates whose grids never meet can be checked."""
    chain = gimbal_chain(frames=2)
    times = np.arange(int(round(seconds * fps)) + 1) / fps
    frames, joints = len(times), chain.skeleton.joint_count
    rates = np.radians([0.0, 400.0, -250.0, 300.0, 520.0, -610.0, 180.0])
    axes = np.eye(3)[np.arange(joints) % 3]
    angles = rates[None, :] * times[:, None]
    rotations = rot.axis_angle_to_quat(np.broadcast_to(axes, (frames, joints, 3)), angles)
    moves = np.tile(chain.skeleton.rest_translations, (frames, 1, 1))
    moves[:, 0] += times[:, None] * np.array([0.4, 0.1, -0.3])
    return chain.replace(fps=fps, rotations=rotations, translations=moves, meta={})


@pytest.mark.parametrize("units", ["cm", "m"])
@pytest.mark.parametrize("fps", [24.0, 30.0, 60.0, 100.0, 120.0, 30000 / 1001])
def test_the_sdk_plays_every_frame_rate_in_either_unit(tmp_path, fps, units):
    motion = steady_turns(fps)
    out = tmp_path / "rate.fbx"
    motionconv.write(motion, out, units=units)
    rate = 30 if fps == 30000 / 1001 else best_rate(fps, motion.frame_count)
    sdk = fbx_sdk(out, rate, tmp_path)
    played = threejs_play(sdk.glb, rate, every_node=True)
    duration = (motion.frame_count - 1) / fps
    assert abs(sdk.span[1] / rate - duration) <= 1 / rate, sdk.describe()
    shown = np.arange(len(played.positions)) / rate
    inside = shown <= duration + 1e-9
    assert inside.sum() >= duration * rate  # the whole take, to its last frame
    truth = world_positions(steady_turns(rate, duration))[: inside.sum()]
    where = [played.names.index(n) for n in motion.skeleton.names]
    err = np.abs(played.positions[inside][:, where] - truth).max()
    assert err <= 1e-5 * ops.skeleton_height(motion.skeleton), sdk.describe()


# ---- real files: our reading is the SDK's ------------------------------------------------

REAL = sorted(DATA.glob("*.fbx"))


@pytest.mark.parametrize("path", REAL, ids=[p.name for p in REAL])
def test_we_read_real_files_as_the_sdk_does(tmp_path, path):
    motion = read(path)
    sdk, played, rate = sdk_play(path, motion.fps, motion.frame_count, tmp_path, skin=False)
    where = {n: i for i, n in enumerate(played.names)}
    shared = [n for n in motion.skeleton.names if three_name(n) in where]
    # FBX2glTF drops only end markers (leaf joints Maya names *_end) and an unused root
    lost = set(motion.skeleton.names) - set(shared)
    assert all(n.endswith("_end") or n == "Root" for n in lost), lost
    ours_at, theirs_at = common_frames(motion.fps, rate, motion.frame_count)
    theirs_at = theirs_at[theirs_at < len(played.positions)]
    ours = world_positions(motion)[ours_at[: len(theirs_at)]]
    theirs = played.positions[theirs_at][:, [where[three_name(n)] for n in shared]]
    ours = ours[:, [motion.skeleton.index(n) for n in shared]]
    assert len(ours) == motion.frame_count if rate == motion.fps else len(ours)
    height = ops.skeleton_height(motion.skeleton)
    assert np.abs(ours - theirs).max() <= 2e-5 * height, sdk.describe()


@pytest.mark.parametrize("rrs", [False, True], ids=["RrSs and RSrs", "Rrs, Maya's way"])
def test_scale_inheritance_is_read_as_the_sdk_reads_it(tmp_path, rrs):
    """Scaled joints under each inheritance rule. RrSs and RSrs: random scales on every
    joint. Rrs (Maya's segment scale compensation): every joint scaled alike under a
    scaled root, as Maya writes a scene in another unit; a joint stands where its parent's
    whole scale puts it. (FBX2glTF carries Rrs into glTF only approximately, exact for
    this pattern: random scales under Rrs are no test of the SDK.)"""
    motion = first_frames(read(CMU), 60)
    plain = tmp_path / "plain.fbx"
    motionconv.write(motion, plain, mesh=False)
    nodes = binary.parse(plain, plain.read_bytes()).root.children
    objects = next(n for n in nodes if n.name == "Objects")
    models = [o for o in objects.children if o.name == "Model"]
    rng = np.random.default_rng(2)
    for i, model in enumerate(models):
        block = model.find("Properties70")
        gone = ("InheritType", "Lcl Scaling")
        block.children = [p for p in block.children if p.props[0] not in gone]
        inherit = (2 if i else 1) if rrs else i % 2
        scale = 0.5 if rrs else float(rng.uniform(0.7, 1.4))
        block.add("P", "InheritType", "enum", "", "", inherit)
        block.add("P", "Lcl Scaling", "Lcl Scaling", "", "A", scale, scale, scale)
    edited = tmp_path / "scaled.fbx"
    edited.write_bytes(encode.encode(nodes))
    back = read(edited)
    assert np.abs(world_positions(back) - world_positions(motion)).max() > 0.05  # it changed
    sdk, played, rate = sdk_play(edited, back.fps, back.frame_count, tmp_path, skin=False)
    assert compare(back, played, rate) <= 1e-5, sdk.describe()
