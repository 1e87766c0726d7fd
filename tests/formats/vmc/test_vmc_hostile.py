"""Issue 30: hostile VMC streams change nothing but the report's counts. Between the
frames of a good stream come malformed packets, wrong argument types, unknown bones, NaN
and infinite values, a bundle of a thousand messages, names that are not UTF-8, bundles
nested two thousand deep, a flood of junk faster than we read, a frame missing a bone's
parent, and finally a sender that stops in the middle of a frame. The recorder keeps
exactly the good frames, says how many of each it skipped, prints none of python-osc's
warnings, and a port already taken is one line of error."""

from __future__ import annotations

import socket
import struct
import time

import numpy as np

from motionconv import ops

from ...support import require_module
from .loopback import Listening, free_port
from .test_vmc_independent import BONES, _message, expected_world, made_up_take

require_module("pythonosc")

from pythonosc.osc_bundle_builder import OscBundleBuilder  # noqa: E402

from motionconv_vmc import decode  # noqa: E402
from motionconv_vmc.recorder import to_motion  # noqa: E402

ROOT = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def frame(
    k: int, start: float, positions, rotations, skip: str | None = None, late: float = 0.0
) -> bytes:
    bundle = OscBundleBuilder(start + (k + late) / 60.0)
    bundle.add_content(_message("/VMC/Ext/Root/Pos", "root", *ROOT))
    for b, bone in enumerate(BONES):
        if bone != skip:
            values = list(positions[k, b]) + list(rotations[k, b])
            bundle.add_content(_message("/VMC/Ext/Bone/Pos", bone, *map(float, values)))
    return bundle.build().dgram


def nested(depth: int) -> bytes:
    """A bundle holding a bundle ... ``depth`` deep, a message at the bottom."""
    inner = _message("/VMC/Ext/T", 1.0).dgram
    for _ in range(depth):
        inner = b"#bundle\0" + b"\0" * 7 + b"\1" + struct.pack(">i", len(inner)) + inner
    return inner


def hostile() -> dict[str, list[bytes]]:
    """Junk by kind, as a hostile or broken sender sends it."""
    bone = _message("/VMC/Ext/Bone/Pos", "Hips", *([0.0] * 7)).dgram
    not_utf8 = bone.replace(b"Hips", b"\xff\xfe\xfd\xfc")
    wrong = OscBundleBuilder(0)
    m = _message("/VMC/Ext/Bone/Pos", "Hips", "x", 1.0, 2.0)
    wrong.add_content(m)
    thousand = OscBundleBuilder(0)
    for _ in range(1000):  # small ones, so that the bundle fits in one datagram
        thousand.add_content(_message("/VMC/Ext/T", 1.0))
    unknown = OscBundleBuilder(0)
    unknown.add_content(_message("/VMC/Ext/Bone/Pos", "Tail", *([0.0] * 7)))
    nan = OscBundleBuilder(0)
    nan.add_content(_message("/VMC/Ext/Bone/Pos", "Hips", float("nan"), 0.0, 0.0, 0, 0, 0, 1.0))
    inf = OscBundleBuilder(0)
    inf.add_content(_message("/VMC/Ext/Bone/Pos", "Hips", float("inf"), 0.0, 0.0, 0, 0, 0, 1.0))
    return {
        decode.MALFORMED: [b"garbage", b"#bundle\0\0\0", bone[:-6], not_utf8, nested(2000)],
        decode.TYPES: [wrong.build().dgram],
        decode.OVERSIZED: [thousand.build().dgram],
        decode.UNKNOWN: [unknown.build().dgram],
        decode.NONFINITE: [nan.build().dgram, inf.build().dgram],
    }


def test_a_hostile_stream_changes_nothing_but_the_counts(capfd):
    positions, rotations = made_up_take(60, vrm1_rest=False)
    junk = hostile()
    with Listening(idle=1.0) as listening:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        to = (listening.address.host, listening.address.port)
        start = time.time()
        for k in range(60):
            sock.sendto(frame(k, start, positions, rotations), to)
            for packets in junk.values():
                for packet in packets:
                    sock.sendto(packet, to)
            if k == 30:  # a frame whose arm has no upper arm: skipped whole
                sock.sendto(frame(30, start, positions, rotations, "LeftUpperArm", 0.5), to)
            time.sleep(0.002)
        for _ in range(5000):  # a flood of junk, faster than anyone reads
            sock.sendto(b"\0flood", to)
        time.sleep(0.2)
        for name in BONES[:5]:  # the sender stops in the middle of a (loose) frame
            sock.sendto(_message("/VMC/Ext/Bone/Pos", name, *([0.0] * 6 + [1.0])).dgram, to)
        sock.close()
    recording = listening.recording
    assert recording.frame_count == 60  # every good frame, nothing else
    counts = recording.counts
    for kind, packets in junk.items():
        if kind == decode.MALFORMED:
            assert counts[kind] >= 60 * len(packets)  # and the flood, what of it we read
        else:
            assert counts[kind] == 60 * len(packets), (kind, counts)
    assert counts["frames missing a bone (a parent, or any other)"] == 1
    assert counts["frames cut short by the sender stopping"] == 1
    back = to_motion(recording, listening.address)
    truth = expected_world(positions, rotations, ROOT)
    ours = ops.forward_kinematics(back)[0][:, [back.skeleton.index(b) for b in BONES]]
    assert np.abs(ours - truth).max() < 1e-5 * 1.7
    printed = capfd.readouterr()
    assert "WARNING" not in printed.err + printed.out  # python-osc's, kept off the terminal


def test_a_port_already_taken_is_one_line_of_error(tmp_path, capsys):
    from motionconv.commands.main import main

    port = free_port()
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", port))
    try:
        code = main(["record", f"vmc://127.0.0.1:{port}", str(tmp_path / "out.bvh")])
    finally:
        taken.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1
    assert err[0].startswith(f"motionconv: error: vmc://127.0.0.1:{port}: cannot listen there")


def test_a_bad_address_is_one_line_of_error(tmp_path, capsys):
    from motionconv.commands.main import main

    assert main(["record", "vmc://127.0.0.1:99999", str(tmp_path / "o.bvh")]) == 1
    assert main(["play", str(tmp_path / "none.bvh"), "osc://x"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "out of range" in err[0] and "vmc://HOST:PORT" in err[1]
