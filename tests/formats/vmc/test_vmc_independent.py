"""Issue 30: our VMC against the specification, not against itself.

- An independent receiver: python-osc's own dispatcher and server take what ``play``
  sends; the test applies the specification's rules (written in ``loopback``: Unity's
  axes, local poses, HumanBodyBones' parents) and finds every bone where our forward
  kinematics puts the humanoid.
- An independent sender: packets the test builds with python-osc's builders from a made-up
  humanoid (bundles and loose messages, the root with and without scale and offset, bones
  at rest as VRM 0.x normalizes them and with rest rotations as VRM 1.0 keeps them) are
  recorded with every bone where the specification puts it.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motionconv
from motionconv import ops

from ...support import MIXAMO_NAMED, read, require_module
from .loopback import Listening, free_port, receiver_world, unity_parent, unity_to_model

require_module("pythonosc")

from pythonosc import dispatcher, osc_server  # noqa: E402
from pythonosc.osc_bundle_builder import OscBundleBuilder  # noqa: E402
from pythonosc.osc_message_builder import OscMessageBuilder  # noqa: E402
from pythonosc.udp_client import UDPClient  # noqa: E402

from motionconv_vmc.performance import on_humanoid, perform  # noqa: E402
from motionconv_vmc.player import play  # noqa: E402
from motionconv_vmc.protocol import Address  # noqa: E402
from motionconv_vmc.recorder import to_motion  # noqa: E402


def test_an_independent_receiver_sees_every_bone_where_our_kinematics_puts_it():
    take = read(MIXAMO_NAMED)
    take = take.replace(rotations=take.rotations[:30], translations=take.translations[:30])
    humanoid = on_humanoid(take)
    sent = perform(humanoid)
    frames: dict[float, dict[str, tuple]] = {}
    current: dict[str, float] = {}

    def on_time(_address, t):
        current["t"] = t
        frames.setdefault(t, {})

    def on_bone(_address, name, *values):
        frames[current["t"]][name] = values

    routes = dispatcher.Dispatcher()
    routes.map("/VMC/Ext/T", on_time)
    routes.map("/VMC/Ext/Bone/Pos", on_bone)
    port = free_port()
    server = osc_server.BlockingOSCUDPServer(("127.0.0.1", port), routes)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        play(sent, Address("127.0.0.1", port))
        time.sleep(0.3)
    finally:
        server.shutdown()
        server.server_close()
    assert len(frames) == 30
    bones = list(frames[min(frames)])
    assert bones == list(sent.bones)  # the message order is the hierarchy's
    values = np.array([[frames[t][b] for b in bones] for t in sorted(frames)])
    p, q = unity_to_model(values[..., :3], values[..., 3:])
    theirs = receiver_world(bones, p, q)
    roles = motionconv.plugin_api.humanoid_roles(humanoid.skeleton, humanoid.meta)
    # the model is in metres, whatever unit its file was in
    ours = ops.forward_kinematics(humanoid)[0][:, list(roles.values())]
    height = ops.skeleton_height(humanoid.skeleton)
    assert np.abs(theirs - ours).max() < 1e-5 * height


# A made-up humanoid in Unity's axes: bone -> rest local position (m).
FIGURE = {
    "Hips": (0.0, 0.95, 0.0),
    "Spine": (0.0, 0.1, 0.0),
    "Chest": (0.0, 0.12, 0.0),
    "UpperChest": (0.0, 0.12, 0.0),
    "Neck": (0.0, 0.15, 0.0),
    "Head": (0.0, 0.1, 0.0),
    "LeftUpperLeg": (-0.09, -0.05, 0.0),
    "LeftLowerLeg": (0.0, -0.42, 0.0),
    "LeftFoot": (0.0, -0.41, 0.0),
    "RightUpperLeg": (0.09, -0.05, 0.0),
    "RightLowerLeg": (0.0, -0.42, 0.0),
    "RightFoot": (0.0, -0.41, 0.0),
    "LeftShoulder": (-0.03, 0.1, 0.0),
    "LeftUpperArm": (-0.1, 0.0, 0.0),
    "LeftLowerArm": (-0.25, 0.0, 0.0),
    "LeftHand": (-0.24, 0.0, 0.0),
    "LeftIndexProximal": (-0.08, 0.0, 0.02),
    "RightShoulder": (0.03, 0.1, 0.0),
    "RightUpperArm": (0.1, 0.0, 0.0),
    "RightLowerArm": (0.25, 0.0, 0.0),
    "RightHand": (0.24, 0.0, 0.0),
}
BONES = list(FIGURE)


def made_up_take(frames: int, vrm1_rest: bool, seed: int = 0):
    """(F, B, 3) local positions and (F, B, 4) local rotations in Unity's axes: bones
    swinging smoothly; with ``vrm1_rest``, every bone's rotation also carries a rest
    rotation of its own (as VRM 1.0 avatars keep their bones' rest)."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / 60.0
    axes = rng.normal(size=(len(BONES), 3))
    swing = np.sin(2 * np.pi * 0.7 * t)[:, None, None] * 0.6 * axes[None]
    rotations = Rotation.from_rotvec(swing.reshape(-1, 3))
    if vrm1_rest:
        own = rng.normal(scale=0.5, size=(len(BONES), 3))
        rest = Rotation.from_rotvec(np.tile(own, (frames, 1)))
        rotations = rest * rotations
    positions = np.tile(np.array([FIGURE[b] for b in BONES]), (frames, 1, 1))
    positions[:, 0, 0] += 0.5 * t  # the hips walk along x
    return positions, rotations.as_quat().reshape(frames, len(BONES), 4)


def _message(address: str, *args):
    builder = OscMessageBuilder(address)
    for a in args:
        builder.add_arg(a, "s" if isinstance(a, str) else "f")
    return builder.build()


def send_take(to: Address, positions, rotations, root, loose: bool) -> None:
    """Frames at 60 fps: bundles time-tagged a sixtieth apart, or loose messages each
    frame closed by /VMC/Ext/T; ``root``: the Root/Pos arguments after its name."""
    client = UDPClient(to.host, to.port)
    start = time.time()
    for k in range(len(positions)):
        messages = [_message("/VMC/Ext/Root/Pos", "root", *root)]
        for b, bone in enumerate(BONES):
            values = list(positions[k, b]) + list(rotations[k, b])
            messages.append(_message("/VMC/Ext/Bone/Pos", bone, *map(float, values)))
        messages.append(_message("/VMC/Ext/T", float(k / 60.0)))
        if loose:
            for m in messages:
                client.send(m)
        else:
            bundle = OscBundleBuilder(start + k / 60.0)
            for m in messages:
                bundle.add_content(m)
            client.send(bundle.build())
        time.sleep(1 / 240)  # faster than real time; the time tags say when


def expected_world(positions, rotations, root) -> np.ndarray:
    """Where the specification puts every bone (the model's axes): local poses carried by
    their parents, the hips by the root's pose, scaled by its scale and moved back by its
    offset (as EVMC4U applies them)."""
    p, q = unity_to_model(positions, rotations)
    root = np.asarray(root, dtype=float)
    scale = root[7:10] if len(root) >= 10 else np.ones(3)
    offset = root[10:13] if len(root) >= 13 else np.zeros(3)
    root_p, root_q = unity_to_model(root[:3][None], root[3:7][None])
    (offset_p,), _ = unity_to_model(offset[None], np.array([[0.0, 0, 0, 1]]))
    local = receiver_world(BONES, p * scale, q)  # the figure, scaled, on the root
    return Rotation.from_quat(root_q[0]).apply(local.reshape(-1, 3)).reshape(local.shape) + (
        root_p[0] - offset_p
    )


@pytest.mark.parametrize("loose", [False, True], ids=["bundles", "loose"])
@pytest.mark.parametrize("vrm1_rest", [False, True], ids=["vrm0", "vrm1"])
@pytest.mark.parametrize(
    "root",
    [
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
        (0.3, 0.0, -0.2, 0.0, 0.3826834, 0.0, 0.9238795, 1.2, 1.2, 1.2, 0.1, 0.0, 0.05),
    ],
    ids=["root", "root-scale-offset"],
)
def test_an_independent_sender_is_recorded_where_the_spec_puts_every_bone(loose, vrm1_rest, root):
    positions, rotations = made_up_take(90, vrm1_rest)
    with Listening() as listening:
        send_take(listening.address, positions, rotations, root, loose)
    recording = listening.recording
    assert recording.frame_count == 90, recording.skipped()
    back = to_motion(recording, listening.address)
    assert back.fps == 60.0 and back.frame_count == 90
    assert sorted(back.skeleton.names) == sorted(BONES)
    for bone in BONES:  # named and parented as Unity's humanoid is
        up = unity_parent(bone, BONES)
        parent = back.skeleton.parents[back.skeleton.index(bone)]
        assert (up is None and parent < 0) or back.skeleton.names[parent] == up
    truth = expected_world(positions, rotations, root)
    ours = ops.forward_kinematics(back)[0][:, [back.skeleton.index(b) for b in BONES]]
    assert np.abs(ours - truth).max() < 1e-5 * 1.7
    roles = motionconv.plugin_api.humanoid_roles(back.skeleton, back.meta)
    assert {"hips", "upperChest", "leftIndexProximal", "rightHand"} <= set(roles)
