"""Issue 30: how a recording ends. ``--seconds`` cuts it that long after the first frame;
Ctrl-C ends it with what arrived kept (and stops ``play`` cleanly); a stream that never
sends a whole frame is one line of error, not an empty file."""

from __future__ import annotations

import signal
import threading
import time

import numpy as np
import pytest

from ...support import MIXAMO_NAMED, read, require_module
from .loopback import Listening, free_port

require_module("pythonosc")

from motionconv_vmc.performance import on_humanoid, perform  # noqa: E402
from motionconv_vmc.player import play  # noqa: E402
from motionconv_vmc.protocol import Address  # noqa: E402
from motionconv_vmc.recorder import record, to_motion  # noqa: E402


def walk_performance():
    return perform(on_humanoid(read(MIXAMO_NAMED)))  # 101 frames at 24 fps: 4.2 s


def test_seconds_cut_the_recording():
    sent = walk_performance()
    with Listening(seconds=1.0, idle=5.0) as listening:
        play(sent, listening.address, frames=48)  # 2 s
    frames = listening.recording.frame_count
    assert 23 <= frames <= 26  # a second's worth at 24 fps, from the first frame


def test_ctrl_c_keeps_what_arrived_and_stops_play():
    sent = walk_performance()
    port = free_port()
    sender = threading.Thread(target=lambda: play(sent, Address("127.0.0.1", port)), daemon=True)
    timer = threading.Timer(1.5, lambda: signal.raise_signal(signal.SIGINT))
    started = threading.Event()
    sender_started = []

    def ready():
        started.set()
        sender.start()
        sender_started.append(time.monotonic())
        timer.start()

    recording = record(Address("127.0.0.1", port), idle=None, ready=ready)
    sender.join(10)
    assert started.is_set() and 20 <= recording.frame_count <= 40  # about 1.4 s of 24 fps
    back = to_motion(recording, "vmc://127.0.0.1")
    assert back.frame_count == recording.frame_count
    # play, interrupted, says so and stops
    timer = threading.Timer(0.5, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    report = play(sent, Address("127.0.0.1", free_port()), loop=True)
    assert report.stopped and 5 <= report.frames <= 20
    assert np.all(np.abs(report.late) < 0.05)


def test_a_stream_with_no_whole_frame_is_one_line_of_error():
    from motionconv import MotionConvError

    with Listening(idle=0.3) as listening:
        import socket

        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(b"noise", (listening.address.host, listening.address.port))
    with pytest.raises(MotionConvError, match="no whole frame arrived"):
        to_motion(listening.recording, listening.address)


def test_ctrl_c_on_the_command_line_writes_what_arrived(tmp_path):
    """``motionconv record`` in its own process, stopped by SIGINT (Ctrl-C) after a play:
    the file is written, exit 0."""
    import subprocess
    import sys

    port = free_port()
    out = tmp_path / "take.bvh"
    command = [sys.executable, "-m", "motionconv", "record", f"vmc://127.0.0.1:{port}", str(out)]
    recorder = subprocess.Popen([*command, "--idle", "100"], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        line = recorder.stderr.readline()  # "listening": the port is bound
        assert "listening" in line and time.monotonic() < deadline
        sent = walk_performance()
        play(sent, Address("127.0.0.1", port), frames=30)
        time.sleep(0.3)
        recorder.send_signal(signal.SIGINT)
        said = recorder.communicate(timeout=20)[1]
    finally:
        recorder.kill()
    assert recorder.returncode == 0, said
    assert "30 frames received" in said and read(out).frame_count == 30
