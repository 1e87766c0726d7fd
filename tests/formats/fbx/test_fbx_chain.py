"""The parts of FBX that Maya and 3ds Max files use and ours do not: pivots, offsets,
pre- and post-rotations, rotation orders, inheritance, Z-up axes, cubic keys, several
takes and layers. Files are made here by editing one of ours; three.js's FBXLoader, an
independent reader, is the judge where it reads the same thing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionconv
from motionconv import ops
from motionconv_fbx.codec import binary_encode as encode
from motionconv_fbx.codec import binary_parse as binary
from motionconv_fbx.codec.tree import Node
from motionconv_fbx.facts import CONSTANT, CUBIC, LINEAR
from motionconv_fbx.read.curves import Curve

from ...support import CORPUS, read, threejs_positions, world_positions


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> bytes:
    motion = read(CORPUS / "biovision-example-bvhio" / "example.bvh")
    path = tmp_path_factory.mktemp("chain") / "w.fbx"
    motionconv.write(motion, path, mesh=False)
    return path.read_bytes()


def edited(data: bytes, edit, path: Path) -> Path:
    nodes = binary.parse(path, data).root.children
    edit({n.name: n for n in nodes})
    path.write_bytes(encode.encode(nodes))
    return path


def set_props(model: Node, **values) -> None:
    """Set (or add) Properties70 entries of a model: name -> (type, values...)."""
    block = model.find("Properties70")
    for name, (kind, *numbers) in values.items():
        name = name.replace("_", " ") if name.startswith("Lcl") else name
        for p in list(block.children):
            if p.props[0] == name:
                block.children.remove(p)
        block.add("P", name, kind, "", "A", *numbers)


def models(sections) -> list[Node]:
    return [o for o in sections["Objects"].children if o.name == "Model"]


ANIMATION = ("AnimationStack", "AnimationLayer", "AnimationCurveNode", "AnimationCurve")


def dress_up(sections, pivots: bool = True) -> None:
    """Pre/post-rotations and orders on every joint, and (``pivots``) pivots and offsets
    and a still pose: three.js composes pivots only for a pose, not in its tracks."""
    rng = np.random.default_rng(5)
    for i, model in enumerate(models(sections)):
        v = lambda scale: [float(x) for x in rng.normal(scale=scale, size=3)]  # noqa: E731
        set_props(
            model,
            RotationActive=("bool", 1),
            PreRotation=("Vector3D", *v(20)),
            PostRotation=("Vector3D", *v(20)),
            RotationOrder=("enum", i % 6),
            InheritType=("enum", 1),
        )
        if pivots:
            set_props(
                model,
                Lcl_Rotation=("Lcl Rotation", *v(30)),
                RotationPivot=("Vector3D", *v(2)),
                RotationOffset=("Vector3D", *v(2)),
                ScalingPivot=("Vector3D", *v(2)),
                ScalingOffset=("Vector3D", *v(2)),
            )
    if pivots:
        objects = sections["Objects"]
        gone = {o.props[0] for o in objects.children if o.name in ANIMATION}
        objects.children = [o for o in objects.children if o.name not in ANIMATION]
        links = sections["Connections"]
        links.children = [c for c in links.children if not gone & set(c.props[1:3])]


@pytest.mark.parametrize("pivots", [True, False], ids=["pivots, a pose", "pre/post, a take"])
def test_the_whole_transform_chain_reads_as_threejs_reads_it(written, tmp_path, pivots):
    path = edited(written, lambda s: dress_up(s, pivots), tmp_path / "chain.fbx")
    motion = read(path)
    names, played, _ = threejs_positions(path, motion.fps)
    played = played * motion.meta["fbx:unit_scale_factor"] / 100
    ours = world_positions(motion)[:, [motion.skeleton.index(n) for n in names]]
    assert np.abs(played - ours).max() <= 1e-4 * ops.standing_height(motion.skeleton)
    # and the pivots moved something: the dressed-up file is not the plain one
    original = tmp_path / "plain.fbx"
    original.write_bytes(written)
    assert np.abs(world_positions(read(original)) - world_positions(motion)).max() > 0.01


def z_up(sections) -> None:
    settings = sections["GlobalSettings"].find("Properties70")
    for p in settings.children:
        if p.props[0] == "UpAxis":
            p.props[4] = 2
        if p.props[0] == "FrontAxis":
            p.props[4] = 1
        if p.props[0] == "FrontAxisSign":
            p.props[4] = -1


def test_a_z_up_file_is_turned_to_y_up(written, tmp_path):
    plain = tmp_path / "y.fbx"
    plain.write_bytes(written)
    path = edited(written, z_up, tmp_path / "z.fbx")
    y, z = world_positions(read(plain)), world_positions(read(path))
    # the same numbers, read with Z up and -Y front: (x, y, z) -> (x, z, -y)
    assert np.allclose(z, np.stack([y[..., 0], y[..., 2], -y[..., 1]], axis=-1), atol=1e-9)
    names, played, _ = threejs_positions(path, 30.0)  # three.js turns Z-up scenes too
    motion = read(path)
    ours = world_positions(motion)[:, [motion.skeleton.index(n) for n in names]]
    assert np.abs(played / 100 - ours).max() <= 1e-4 * ops.standing_height(motion.skeleton)


def test_cubic_constant_and_linear_keys():
    # keys on f(t) = t^3 - t with its exact slopes: a cubic span gives f back exactly
    t = np.array([0.0, 0.5, 1.5, 2.0])
    f, df = t**3 - t, 3 * t**2 - 1
    flags = np.array([CUBIC, CUBIC, CUBIC, CUBIC])
    curve = Curve(t, f, flags, df, np.append(df[1:], 0.0))
    s = np.linspace(0, 2, 41)
    assert np.allclose(curve.at(s), s**3 - s, atol=1e-12)
    steps = Curve(t, f, np.full(4, CONSTANT), np.zeros(4), np.zeros(4))
    assert np.allclose(steps.at(np.array([0.25, 1.0, 1.75, 2.0])), [f[0], f[1], f[2], f[3]])
    lines = Curve(t, f, np.full(4, LINEAR), np.zeros(4), np.zeros(4))
    assert lines.at(np.array([1.0]))[0] == pytest.approx((f[1] + f[2]) / 2)
    assert lines.at(np.array([-1.0, 3.0])).tolist() == [f[0], f[-1]]  # held outside


@pytest.mark.parametrize("right, left", [(0.1, 0.8), (0.6, 0.05), (0.3332, 0.3332), (1.0, 1.0)])
def test_weighted_cubic_keys_follow_their_bezier(right, left):
    """A weighted span is the Bezier whose time control points stand ``right`` and
    ``left`` of the span inside it: checked against the Bezier drawn densely and read off
    at the sample times (the SDK's evaluation; Blender and three.js drop the weights)."""
    t0, t1, v0, v1, s0, s1 = 0.2, 1.4, -3.0, 5.0, 12.0, -4.0
    keys = {
        "times": np.array([t0, t1]),
        "values": np.array([v0, v1]),
        "flags": np.array([CUBIC, CUBIC]),
        "right_slope": np.array([s0, 0.0]),
        "next_left_slope": np.array([s1, 0.0]),
    }
    curve = Curve(
        **keys, right_weight=np.array([right, 0.0]), next_left_weight=np.array([left, 0.0])
    )
    u = np.linspace(0, 1, 200_001)
    span = t1 - t0
    xs = [t0, t0 + right * span, t1 - left * span, t1]
    ys = [v0, v0 + right * span * s0, v1 - left * span * s1, v1]
    bern = [(1 - u) ** 3, 3 * (1 - u) ** 2 * u, 3 * (1 - u) * u**2, u**3]
    x, y = sum(b * c for b, c in zip(bern, xs)), sum(b * c for b, c in zip(bern, ys))
    samples = np.linspace(t0, t1, 37)
    assert np.allclose(curve.at(samples), np.interp(samples, x, y), atol=1e-6)
    if (right, left) != (1.0, 1.0):
        unweighted = Curve(**keys)
        assert np.abs(unweighted.at(samples) - curve.at(samples)).max() > 1e-4


def second_take(sections) -> None:
    """A second AnimationStack, "Run", whose layer drives the hips' rotation only."""
    objects, links = sections["Objects"], sections["Connections"]
    hips = models(sections)[0].props[0]
    stack = objects.add("AnimationStack", encode.Long(9001), "Run\x00\x01AnimStack", "")
    layer = objects.add("AnimationLayer", encode.Long(9002), "Run\x00\x01AnimLayer", "")
    node = objects.add("AnimationCurveNode", encode.Long(9003), "R\x00\x01AnimCurveNode", "")
    curve = objects.add("AnimationCurve", encode.Long(9004), "\x00\x01AnimCurve", "")
    curve.add("KeyTime", np.array([0, 46186158000], dtype=np.int64))
    curve.add("KeyValueFloat", np.array([0.0, 90.0], dtype=np.float32))
    del stack, layer, node
    for child, parent, prop in (
        (9002, 9001, None),
        (9003, 9002, None),
        (9004, 9003, "d|Y"),
        (9003, hips, "Lcl Rotation"),
    ):
        if prop is None:
            links.add("C", "OO", encode.Long(child), encode.Long(parent))
        else:
            links.add("C", "OP", encode.Long(child), encode.Long(parent), prop)


def test_takes_by_name_and_index(written, tmp_path):
    path = edited(written, second_take, tmp_path / "takes.fbx")
    first, run = read(path), read(path, take="Run")
    assert first.meta["fbx:takes"] == ["w", "Run"] and first.meta["fbx:take"] == "w"
    assert read(path, take="1").meta["fbx:take"] == "Run"
    plain = tmp_path / "plain.fbx"
    plain.write_bytes(written)
    assert first.frame_count == read(plain).frame_count
    assert run.frame_count == 31  # one second at the file's 30 fps
    # the hips turn from 0 to 90 degrees about Y over the take's second
    hips = run.skeleton.index(run.skeleton.names[0])
    angle = np.degrees(2 * np.arccos(np.clip(np.abs(run.rotations[-1, hips, 3]), 0, 1)))
    assert angle == pytest.approx(90.0, abs=1e-3)


def second_layer(sections) -> None:
    objects, links = sections["Objects"], sections["Connections"]
    stack = next(o for o in objects.children if o.name == "AnimationStack").props[0]
    objects.add("AnimationLayer", encode.Long(9100), "Extra\x00\x01AnimLayer", "")
    links.add("C", "OO", encode.Long(9100), encode.Long(stack))


def test_a_second_layer_is_named_not_blended(written, tmp_path):
    path = edited(written, second_layer, tmp_path / "layers.fbx")
    with pytest.warns(motionconv.MotionConvWarning, match="first layer only; not blended: Extra"):
        motionconv.read(path)
