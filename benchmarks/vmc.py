"""VMC timing on loopback (run by hand; not a test): ``play`` pacing over a long take,
``record`` taking a fast stream of every humanoid bone, and the CPU per frame of each,
side by side with the frame interval they must fit in.

    .venv/bin/python benchmarks/vmc.py               # play 10 minutes at 60 fps, record 60 s
    .venv/bin/python benchmarks/vmc.py --minutes 1   # shorter
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import threading
import time

import numpy as np

from motionconv import Motion, Skeleton

ALL_BONES = 55  # Unity's HumanBodyBones (LastBone less one)


def humanoid_take(seconds: float, fps: float) -> Motion:
    """Every humanoid bone swinging, ``seconds`` long at ``fps``."""
    from motionconv.plugin_api import HUMANOID_ROLES, parent_role
    from motionconv_vmc.protocol import BONE_OF_ROLE, humanoid_meta

    roles = list(HUMANOID_ROLES)
    parents = np.array([-1 if r == "hips" else roles.index(parent_role(r, roles)) for r in roles])
    rng = np.random.default_rng(0)
    offsets = rng.normal(scale=0.1, size=(len(roles), 3))
    offsets[0] = [0, 1, 0]
    frames = int(seconds * fps) + 1
    t = np.arange(frames) / fps
    axes = rng.normal(size=(len(roles), 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    half = 0.3 * np.sin(2 * np.pi * 0.5 * t)[:, None, None]
    q = np.concatenate([np.sin(half) * axes, np.cos(half) * np.ones((1, len(roles), 1))], -1)
    names = tuple(BONE_OF_ROLE[r] for r in roles)
    return Motion(
        skeleton=Skeleton(
            names=names,
            parents=parents,
            rest_translations=offsets,
            rest_rotations=np.tile([0.0, 0, 0, 1], (len(roles), 1)),
        ),
        fps=fps,
        rotations=q,
        translations=np.broadcast_to(offsets, (frames, len(roles), 3)).copy(),
        meta={**humanoid_meta(names), "units": "m"},
    )


def drain(port: int, stop: threading.Event, got: list[int]) -> None:
    """A receiver that only counts datagrams."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", port))
        sock.settimeout(0.2)
        while not stop.is_set():
            try:
                sock.recv(65536)
                got[0] += 1
            except TimeoutError:
                pass


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bench_play(minutes: float) -> None:
    from motionconv_vmc.performance import perform
    from motionconv_vmc.player import play
    from motionconv_vmc.protocol import Address

    fps = 60.0
    performance = perform(humanoid_take(minutes * 60, fps))
    port, stop, got = free_port(), threading.Event(), [0]
    sink = threading.Thread(target=drain, args=(port, stop, got), daemon=True)
    sink.start()
    time.sleep(0.2)
    cpu = time.thread_time()
    report = play(performance, Address("127.0.0.1", port))
    cpu = time.thread_time() - cpu
    time.sleep(0.3)
    stop.set()
    late = np.abs(report.late) * 1000
    step = 1000 / fps
    drift = (report.seconds - (report.frames - 1) / fps) * 1000
    print(f"play {minutes:g} min at {fps:g} fps, {len(performance.bones)} bones:")
    print(f"  frames sent {report.frames}, received {got[0]}")
    print(
        f"  send time off the grid: p50 {np.percentile(late, 50):.3f} ms, "
        f"p99 {np.percentile(late, 99):.3f} ms, max {late.max():.3f} ms "
        f"(target p99 <= 2 ms; the frame interval {step:.2f} ms)"
    )
    print(f"  the last frame's moment vs the grid's: {drift:+.3f} ms over {report.seconds:.0f} s")
    print(
        f"  CPU per frame {cpu / report.frames * 1000:.3f} ms vs the frame interval "
        f"{step:.2f} ms ({cpu / report.frames * fps:.0%} of a core, waiting spun included)"
    )


SENDER = """
import sys
sys.path[:0] = {paths!r}
from benchmarks.vmc import humanoid_take
from motionconv_vmc.performance import perform
from motionconv_vmc.player import play
from motionconv_vmc.protocol import Address
performance = perform(humanoid_take({seconds}, {fps}))
print(play(performance, Address("127.0.0.1", {port})).frames, flush=True)
"""


def bench_record(seconds: float) -> None:
    from motionconv_vmc.protocol import Address
    from motionconv_vmc.recorder import dropped, record

    fps, port = 120.0, free_port()
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])
    code = SENDER.format(paths=[root], seconds=seconds, fps=fps, port=port)
    cpu = [0.0]

    def ready() -> None:
        cpu[0] = time.thread_time()
        sender.append(
            subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        )

    sender: list[subprocess.Popen] = []
    recording = record(Address("127.0.0.1", port), idle=1.0, ready=ready)
    used = time.thread_time() - cpu[0]
    sent = int(sender[0].communicate()[0].strip())
    times = np.array(recording.times)
    print(f"record {seconds:g} s at {fps:g} fps, {ALL_BONES} bones, on loopback:")
    print(
        f"  frames sent {sent}, recorded {recording.frame_count}, "
        f"dropped {dropped(times, fps)} (target: none); skipped: {recording.skipped() or 'none'}"
    )
    step = 1000 / fps
    per = used / max(recording.frame_count, 1) * 1000
    print(
        f"  CPU per frame {per:.3f} ms vs the frame interval {step:.2f} ms "
        f"({per / step:.0%} of a core)"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="how long play runs")
    parser.add_argument("--record-seconds", type=float, default=60.0)
    args = parser.parse_args()
    print(f"motionconv VMC benchmarks, {time.strftime('%Y-%m-%d')}")
    bench_record(args.record_seconds)
    bench_play(args.minutes)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
