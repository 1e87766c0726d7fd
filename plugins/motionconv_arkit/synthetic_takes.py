"""Takes in the layouts real iPhone recorder apps write, made from the synthetic performer.

Each writer does what its app does, on the performer's motion, so the true positions
are known:

- ``write_motcap``: the "Blender Motion Capture" app (versions 1.3 and 1.4): 15 joint
  positions, the anchor's position and its Euler triplet of the conjugate quaternion in
  float32 arithmetic, NaN written as 0, version 1.3's 1/24 s carry-over sampling of
  ARKit's ~60 Hz updates, version 1.4's rounding to integers and shared frame indices.
  Glitches of real takes can be added: heading snaps, joints zeroed, angle triplets
  broken as the app breaks them near a half turn.
- ``write_tmocap``: the tyraX app's binary ``.tmocap`` take (full local transforms).

    python -m motionconv_arkit.synthetic_takes motcap.json --seconds 600 --version 1.4
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motionconv.plugin_api import rotations as rot

from .motcap import ANGLE_SCALE_14, JOINTS, POSITION_SCALE_14, RATE
from .synthetic import Performance
from .tmocap import HEADER, frame_dtype


@dataclass
class Take:
    """What a writer recorded: true sample times and the positions it stored."""

    times: np.ndarray  # (N,) device time of each sample
    frames: np.ndarray | None  # (N,) version 1.4's frame indices
    world: np.ndarray  # (N, 91, 3) true world positions of every joint at those times
    gaps: np.ndarray  # (N,) samples the writer damaged (zeros, snaps, broken angles)


def update_times(
    seconds: float, rate: float = 60.0, start: float = 1000.0, jitter: float = 0.002, seed: int = 5
) -> np.ndarray:
    """Times of ARKit's body-anchor updates: about ``rate`` Hz, jittered."""
    count = int(round(seconds * rate)) + 1
    t = start + np.arange(count) / rate
    t[1:] += np.random.default_rng(seed).uniform(-jitter, jitter, size=count - 1)
    return t


def carry_over_samples(times: np.ndarray, interval: float = 1 / RATE) -> np.ndarray:
    """Indices of the updates version 1.3 keeps: one whenever ``interval`` has passed since
    the last, the remainder carried over (its ``time = newTime - (dif - frameRate)``)."""
    kept, clock = [], times[0] - interval
    for i, now in enumerate(times.tolist()):
        elapsed = now - clock
        if elapsed >= interval:
            kept.append(i)
            clock = now - (elapsed - interval)
    return np.asarray(kept, dtype=np.int64)


def app_euler_triplets(anchor_q: np.ndarray) -> np.ndarray:
    """The app's [pitch, yaw, roll] of each anchor rotation, in float32 as on the device:
    its quaternion (the conjugate of the rotation), then roll, pitch and yaw."""
    m = rot.quat_to_matrix(anchor_q).astype(np.float32)
    c = [m[:, :, k] for k in range(3)]  # columns.0 .. columns.2
    with np.errstate(invalid="ignore", divide="ignore"):
        qw = np.sqrt(np.float32(1) + c[0][:, 0] + c[1][:, 1] + c[2][:, 2]) / np.float32(2)
        four = qw * np.float32(4)
        qx = (c[2][:, 1] - c[1][:, 2]) / four
        qy = (c[0][:, 2] - c[2][:, 0]) / four
        qz = (c[1][:, 0] - c[0][:, 1]) / four
        roll = np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        sinp = 2 * (qw * qy - qz * qx)
        pitch = np.where(
            np.abs(sinp) >= 1,
            np.copysign(np.float32(np.pi / 2), sinp),
            np.arcsin(np.clip(sinp, -1, 1)),
        )
        yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    triplets = np.stack([pitch, yaw, roll], axis=-1).astype(np.float32)
    return np.where(np.isnan(triplets), np.float32(0), triplets)


def write_motcap(
    path: Path,
    perf: Performance,
    seconds: float,
    *,
    version: str = "1.3",
    zero_joints: tuple[tuple[int, int], ...] = (),
    broken_angles: tuple[int, ...] = (),
    snaps: tuple[tuple[int, int, float], ...] = (),
    seed: int = 5,
) -> Take:
    """Record ``perf`` as the app would. ``zero_joints``: (sample, triplet) pairs written as
    0, 0, 0 (NaN); ``broken_angles``: samples whose angle triplet is broken (alternately
    NaN-as-zero and a garbage branch); ``snaps``: (first sample, count, degrees) heading
    snaps of the anchor."""
    updates = update_times(seconds, start=perf.start, seed=seed)
    if version == "1.3":
        times = updates[carry_over_samples(updates)]
        frames = None
    elif version == "1.4":
        times = updates
        frames = np.floor((updates - updates[0]) * RATE).astype(np.int64)
    else:
        raise ValueError(f"version must be 1.3 or 1.4, got {version!r}")
    _, model = perf.model(times)
    anchor_q, anchor_p = perf.anchor(times)
    gaps = np.zeros(len(times), dtype=bool)
    for first, count, degrees in snaps:
        turn = rot.axis_angle_to_quat(np.array([0.0, 1.0, 0.0]), np.radians(degrees))
        anchor_q[first : first + count] = rot.quat_multiply(turn, anchor_q[first : first + count])
        gaps[first : first + count] = True
    values = np.zeros((len(times), 17, 3), dtype=np.float32)
    values[:, :15] = model[:, list(JOINTS)]
    values[:, 15] = anchor_p
    values[:, 16] = app_euler_triplets(anchor_q)
    for n, sample in enumerate(broken_angles):
        values[sample, 16] = 0.0 if n % 2 == 0 else (np.pi / 2, 2.1, -0.7)
        gaps[sample] = True
    for sample, triplet in zero_joints:
        values[sample, triplet] = 0.0
        gaps[sample] = True
    if version == "1.3":
        text = _float32_lists(values)
    else:
        ints = np.empty(values.shape, dtype=np.int64)
        ints[:, :16] = np.rint(values[:, :16].astype(np.float64) / POSITION_SCALE_14)
        ints[:, 16] = np.rint(values[:, 16].astype(np.float64) / ANGLE_SCALE_14)
        text = json.dumps(
            {"moto": ints.tolist(), "frame": frames[:, None, None].tolist()}, separators=(",", ":")
        )
    Path(path).write_text(text)
    return Take(times=times, frames=frames, world=perf.world_positions(times), gaps=gaps)


def _float32_lists(values: np.ndarray) -> str:
    """The samples as JSON arrays of the float32 values' 9-digit forms (which read back as
    the same float32), as the app's JSON holds them."""
    numbers = ("%.9g," * values.size % tuple(values.ravel().tolist())).split(",")[:-1]
    triplets = [",".join(numbers[i : i + 3]) for i in range(0, len(numbers), 3)]
    samples = ["[[" + "],[".join(triplets[i : i + 17]) + "]]" for i in range(0, len(triplets), 17)]
    return "[" + ",".join(samples) + "]"


def write_tmocap(
    path: Path, perf: Performance, times: np.ndarray, *, version: int = 1, magic: bytes = b"TMCP"
) -> Path:
    """A tyraX ``.tmocap`` take of ``perf`` at device ``times``: header, joint table,
    neutral local transforms, then per frame its time, the anchor and local transforms."""
    names, parents = perf.names, perf.parents
    local_q, local_t = perf.local(times)
    local_q[:, 0] = rot.identity_quaternions()
    local_t[:, 0] = 0.0
    anchor_q, anchor_p = perf.anchor(times)
    rest = rot.column_major(perf.rest_rotations, perf.rest_translations)
    duration = float(times[-1] - times[0])
    header = np.zeros(1, dtype=HEADER)
    header[0] = (
        magic,
        version,
        0,
        len(times) / max(duration, 0.001),
        len(names),
        len(times),
        duration,
    )
    table = b"".join(
        len(n.encode()).to_bytes(2, "little")
        + n.encode()
        + int(p).to_bytes(2, "little", signed=True)
        for n, p in zip(names, parents)
    )
    frame = np.zeros(len(times), dtype=frame_dtype(len(names)))
    frame["t"] = times - times[0]
    frame["anchor"] = rot.column_major(anchor_q, anchor_p)
    frame["joints"] = rot.column_major(local_q, local_t)
    data = header.tobytes() + table + rest.astype("<f4").tobytes() + frame.tobytes()
    Path(path).write_bytes(data)
    return Path(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write a synthetic motcap or .tmocap take.")
    parser.add_argument("output", type=Path)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument(
        "--version",
        default="1.4",
        choices=("1.3", "1.4"),
        help="motcap version (ignored for .tmocap)",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    perf = Performance(seed=args.seed, hips_still=True)
    if args.output.suffix.lower() == ".tmocap":
        write_tmocap(args.output, perf, update_times(args.seconds, start=perf.start))
    else:
        write_motcap(args.output, perf, args.seconds, version=args.version)
    print(f"{args.output}: {args.seconds:g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
