"""The VMC plugin's parts on their own: the datagram assembler (fed datagrams python-osc's
own builders make), the address parser, the stream-rate snap and the T-pose straightening,
each against what the VMC specification and a made-up skeleton say."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from motionconv import MotionConvError, MotionConvWarning, Skeleton
from motionconv import rotations as rot

from ..support import require_module

require_module("pythonosc")

from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder  # noqa: E402
from pythonosc.osc_message_builder import OscMessageBuilder  # noqa: E402

from motionconv_vmc.decode import Assembler  # noqa: E402
from motionconv_vmc.performance import t_posed  # noqa: E402
from motionconv_vmc.protocol import Address, parse_url  # noqa: E402
from motionconv_vmc.recorder import nominal_rate  # noqa: E402

# The specification's addresses, written out here.
BONE, ROOT, TIME = "/VMC/Ext/Bone/Pos", "/VMC/Ext/Root/Pos", "/VMC/Ext/T"
POSE = [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0]


def message(address: str, *args):
    builder = OscMessageBuilder(address=address)
    for arg in args:
        builder.add_arg(arg)
    return builder.build()


def bundle(tag, *messages) -> bytes:
    builder = OscBundleBuilder(tag)
    for m in messages:
        builder.add_content(m)
    return builder.build().dgram


# ---- the assembler -----------------------------------------------------------------


def test_a_bundle_is_one_frame_at_its_time_tag():
    asm = Assembler()
    frames = asm.feed(
        bundle(
            1000.25,
            message(ROOT, "root", *POSE),
            message(BONE, "Hips", *POSE),
            message(BONE, "Spine", *POSE),
        ),
        arrival=5.0,
    )
    assert len(frames) == 1
    frame = frames[0]
    assert frame.time == pytest.approx(1000.25, abs=1e-6)
    assert sorted(frame.bones) == ["Hips", "Spine"]
    np.testing.assert_allclose(frame.bones["Spine"], POSE)
    np.testing.assert_allclose(frame.root[:7], POSE)
    np.testing.assert_allclose(frame.root[7:10], 1.0)  # no scale sent: 1


def test_an_immediate_bundle_takes_its_arrival_time():
    frames = Assembler().feed(bundle(IMMEDIATELY, message(BONE, "Hips", *POSE)), arrival=7.5)
    assert [f.time for f in frames] == [7.5]


def test_loose_messages_close_at_the_senders_time_on_the_arrival_clock():
    asm = Assembler()
    assert asm.feed(message(BONE, "Hips", *POSE).dgram, 100.0) == []
    assert asm.feed(message(BONE, "Spine", *POSE).dgram, 100.001) == []
    first = asm.feed(message(TIME, 3.0).dgram, 100.002)
    asm.feed(message(BONE, "Hips", *POSE).dgram, 100.030)
    second = asm.feed(message(TIME, 3.0 + 1 / 30).dgram, 100.031)
    assert len(first) == 1 and sorted(first[0].bones) == ["Hips", "Spine"]
    # the second frame is 1/30 s after the first, as the sender's T says, whatever the
    # network did to the arrivals (OSC sends T as a float32)
    assert second[0].time - first[0].time == pytest.approx(1 / 30, abs=1e-6)  # float32 T


def test_a_bone_sent_again_begins_the_next_loose_frame():
    asm = Assembler()
    asm.feed(message(BONE, "Hips", *POSE).dgram, 1.0)
    asm.feed(message(BONE, "Spine", *POSE).dgram, 1.001)
    frames = asm.feed(message(BONE, "Hips", *POSE).dgram, 1.02)
    assert len(frames) == 1 and frames[0].time == 1.0
    assert sorted(frames[0].bones) == ["Hips", "Spine"]
    asm.flush()  # the sender stopped with a frame half sent: counted
    assert asm.counts["frames cut short by the sender stopping"] == 1


def test_what_is_not_the_protocol_is_counted_and_skipped():
    asm = Assembler()
    assert asm.feed(b"\x00garbage that is no OSC", 1.0) == []
    assert asm.feed(bundle(1.0, message(BONE, "Tail", *POSE)), 1.0) == []
    assert asm.feed(bundle(1.0, message(BONE, "Hips", *POSE[:6])), 1.0) == []
    assert asm.feed(bundle(1.0, message(BONE, "Hips", *POSE[:6], float("nan"))), 1.0) == []
    assert asm.feed(bundle(1.0, *[message(BONE, "Hips", *POSE)] * 600), 1.0) == []
    assert asm.counts == {
        "malformed packets": 1,
        "unknown bones": 1,
        "messages of the wrong types": 1,
        "messages with NaN or infinite values": 1,
        "oversized bundles": 1,
    }


# ---- the address -------------------------------------------------------------------


@pytest.mark.parametrize(
    "url, expected",
    [
        ("vmc://127.0.0.1:39540", Address("127.0.0.1", 39540)),
        ("vmc://:40000", Address("0.0.0.0", 40000)),
        ("vmc://studio-pc", Address("studio-pc", 39539)),
        ("vmc://", Address("0.0.0.0", 39539)),
        ("vmc://[::1]:39541/", Address("::1", 39541)),
    ],
)
def test_an_address_parses_with_its_defaults(url, expected):
    assert parse_url(url, "0.0.0.0") == expected


@pytest.mark.parametrize("url", ["vmc://host:0", "vmc://host:70000", "osc://host:1", "vmc://a:b"])
def test_a_bad_address_is_one_error(url):
    with pytest.raises(MotionConvError, match="vmc|port"):
        parse_url(url, "0.0.0.0")


# ---- the stream's rate -------------------------------------------------------------


def test_a_jittered_stream_snaps_to_its_common_rate():
    rng = np.random.default_rng(0)
    for rate in (30.0, 60.0, 120.0):
        times = np.arange(200) / rate + rng.uniform(-0.002, 0.002, 200) / rate * 10
        assert nominal_rate(np.sort(times)) == rate


def test_a_stream_near_no_common_rate_is_warned_of():
    times = np.arange(100) / 43.0
    with pytest.warns(MotionConvWarning, match="not near a common rate"):
        nominal_rate(times, "vmc://x:1")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert nominal_rate(np.arange(100) / 60.0, "vmc://x:1") == 60.0
    assert nominal_rate(np.array([1.0])) == 60.0  # one frame: the protocol's usual rate


# ---- the T-pose ----------------------------------------------------------------------


def a_pose_skeleton() -> tuple[Skeleton, dict[str, int]]:
    """Hips, a spine, arms hanging 40 degrees below level with bent elbows, and legs
    spread and bent at the knee; rest rotations turned, so joint frames are not world's."""
    names = ["hips", "spine", "lUpper", "lLower", "lHand", "lMid", "rUpper", "rLower",
             "rHand", "rMid", "lThigh", "lShin", "lFoot", "rThigh", "rShin", "rFoot"]  # fmt: skip
    parents = np.array([-1, 0, 1, 2, 3, 4, 1, 6, 7, 8, 0, 10, 11, 0, 13, 14])
    down40 = np.array([np.cos(np.radians(40)), -np.sin(np.radians(40)), 0.0])
    world = {
        "hips": [0, 1, 0], "spine": [0, 1.4, 0],
        "lUpper": [0.2, 1.4, 0], "rUpper": [-0.2, 1.4, 0],
        "lThigh": [0.1, 0.95, 0], "rThigh": [-0.1, 0.95, 0],
    }  # fmt: skip
    world["lLower"] = list(np.array(world["lUpper"]) + 0.3 * down40)
    world["lHand"] = list(np.array(world["lLower"]) + 0.25 * (down40 + [0, 0, 0.3]))
    world["lMid"] = list(np.array(world["lHand"]) + [0.08, -0.05, 0.02])
    mirror = np.array([-1.0, 1.0, 1.0])
    for part in ("Lower", "Hand", "Mid"):
        world[f"r{part}"] = list(np.array(world[f"l{part}"]) * mirror)
    world["lShin"] = [0.16, 0.52, 0.04]
    world["lFoot"] = [0.18, 0.1, -0.02]
    world["rShin"], world["rFoot"] = [-0.16, 0.52, 0.04], [-0.18, 0.1, -0.02]
    at = np.array([world[n] for n in names], dtype=float)
    rng = np.random.default_rng(1)
    r0 = rot.normalize(rng.normal(size=(len(names), 4)))  # joint frames of their own
    local_r = r0.copy()
    local_t = at.copy()
    for j, p in enumerate(parents):
        if p >= 0:
            local_r[j] = rot.quat_multiply(rot.quat_conjugate(r0[p]), r0[j])
            local_t[j] = rot.quat_apply(rot.quat_conjugate(r0[p]), at[j] - at[p])
    skeleton = Skeleton(tuple(names), parents, local_t, local_r)
    roles = {
        "hips": 0, "spine": 1,
        "leftUpperArm": 2, "leftLowerArm": 3, "leftHand": 4, "leftMiddleProximal": 5,
        "rightUpperArm": 6, "rightLowerArm": 7, "rightHand": 8, "rightMiddleProximal": 9,
        "leftUpperLeg": 10, "leftLowerLeg": 11, "leftFoot": 12,
        "rightUpperLeg": 13, "rightLowerLeg": 14, "rightFoot": 15,
    }  # fmt: skip
    return skeleton, roles, at


def unit(v):
    return v / np.linalg.norm(v)


def test_the_t_pose_holds_arms_out_and_legs_down_with_the_bones_lengths():
    skeleton, roles, at = a_pose_skeleton()
    rest, _, turned = t_posed(skeleton, roles)
    out = {"left": np.array([1.0, 0, 0]), "right": np.array([-1.0, 0, 0])}
    for side in ("left", "right"):
        for bone, toward in (("UpperArm", "LowerArm"), ("LowerArm", "Hand"),
                             ("Hand", "MiddleProximal")):  # fmt: skip
            a, b = roles[f"{side}{bone}"], roles[f"{side}{toward}"]
            np.testing.assert_allclose(unit(rest[b] - rest[a]), out[side], atol=1e-9)
            assert np.linalg.norm(rest[b] - rest[a]) == pytest.approx(np.linalg.norm(at[b] - at[a]))
        for bone, toward in (("UpperLeg", "LowerLeg"), ("LowerLeg", "Foot")):
            a, b = roles[f"{side}{bone}"], roles[f"{side}{toward}"]
            np.testing.assert_allclose(unit(rest[b] - rest[a]), [0, -1, 0], atol=1e-9)
    # the trunk stays as it rests, and each joint's turn carries its rest bones onto the
    # T-pose's
    np.testing.assert_allclose(rest[:2], at[:2], atol=1e-12)
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            carried = rot.quat_apply(turned[p], at[j] - at[p])
            np.testing.assert_allclose(carried, rest[j] - rest[p], atol=1e-9)
