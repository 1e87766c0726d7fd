"""The noise model of a one-camera capture, for the grounding tests: a clean take made
monocular the way an iPhone take (or a video mocap app's) fails, and what is measured
against the clean take. No grounding code is used here."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

import motionconv
from motionconv.body.roles import match_roles
from motionconv.ground.grounding import MONOCULAR_KEY
from motionconv.model.signals import runs

from .support import feet, world_positions


def monocular(motion: motionconv.Motion, seed: int) -> motionconv.Motion:
    """``motion`` with only its root moved as a one-camera capture moves it: a float of
    10-35 cm, a bob of 3-6 cm at 0.2-0.7 Hz, a dip of 10-35 cm for 0.2-0.5 s every few
    seconds, 5 mm of jitter up and 6 mm across, and a wander of 1-2.5 cm."""
    rng = np.random.default_rng(seed)
    frames = motion.frame_count
    t = np.arange(frames) / motion.fps
    up = rng.uniform(0.10, 0.35) + rng.uniform(0.03, 0.06) * np.sin(
        2 * np.pi * rng.uniform(0.2, 0.7) * t + rng.uniform(0, 2 * np.pi)
    )
    for _ in range(max(1, int(t[-1] // 4))):
        middle, width = rng.uniform(0.5, max(0.6, t[-1] - 0.5)), rng.uniform(0.2, 0.5)
        up -= rng.uniform(0.10, 0.35) * np.sqrt(np.clip(1 - np.abs(t - middle) / (width / 2), 0, 1))
    up += rng.normal(0, 0.005, frames)
    phase = rng.uniform(0, 2 * np.pi, 2)
    across = rng.normal(0, 0.006, (frames, 2)) + rng.uniform(0.01, 0.025) * np.sin(
        2 * np.pi * 0.15 * t[:, None] + phase
    )
    moved = motion.translations.copy()
    moved[:, 0] += np.stack([across[:, 0], up, across[:, 1]], axis=-1)
    return motion.replace(translations=moved, meta={**motion.meta, MONOCULAR_KEY: True})


def resting_level(motion: motionconv.Motion) -> float:
    """Where a clean take's planted feet rest: its own floor, the median height of each
    foot's lowest point over the runs where its ankle is still (measured here)."""
    heights = [
        f["lowest"][a:b]
        for side, f in feet(motion).items()
        for a, b in planted_ankle_runs(motion, side)
    ]
    return float(np.median(np.concatenate(heights)))


def planted_ankle_runs(motion: motionconv.Motion, side: str) -> list[tuple[int, int]]:
    """Runs of at least 0.2 s where the clean take's ankle is still (under 0.1 m/s)."""
    ankle = world_positions(motion)[:, match_roles(motion.skeleton).roles[f"{side}Foot"]]
    speed = np.linalg.norm(np.diff(ankle, axis=0), axis=-1) * motion.fps
    still = np.concatenate([[False], speed < 0.1])
    return [(a, b) for a, b in runs(still) if b - a >= 0.2 * motion.fps]


def studio(motion: motionconv.Motion) -> motionconv.Motion:
    """``motion`` as a clean take (the synthetic walk is exact, not a phone's guess)."""
    return motion.replace(meta={k: v for k, v in motion.meta.items() if k != MONOCULAR_KEY})


def root_height_errors(
    clean: motionconv.Motion, grounded: motionconv.Motion
) -> tuple[float, float]:
    """How far (m) the grounded root's height is from the clean take's, its floor at
    y = 0: the 95th percentile over the clean take's still-ankle runs, and overall."""
    truth = clean.translations[:, 0, 1] - resting_level(clean)
    error = np.abs(grounded.translations[:, 0, 1] - truth)
    at_contacts = np.zeros(clean.frame_count, dtype=bool)
    for side in ("left", "right"):
        for a, b in planted_ankle_runs(clean, side):
            at_contacts[a:b] = True
    return float(np.percentile(error[at_contacts], 95)), float(np.percentile(error, 95))


# ---- the feet as a phone sees them ----------------------------------------------------


def _shortest_arc(u: np.ndarray, v: np.ndarray) -> Rotation:
    """Per frame, the turn taking direction ``u`` (F, 3) onto ``v`` (F, 3)."""
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    axis = np.cross(u, v)
    angle = np.arctan2(np.linalg.norm(axis, axis=-1), np.sum(u * v, axis=-1))
    size = np.linalg.norm(axis, axis=-1, keepdims=True)
    axis = np.where(size > 1e-12, axis / np.maximum(size, 1e-12), [1.0, 0.0, 0.0])
    return Rotation.from_rotvec(axis * angle[:, None])


def moved_feet(
    motion: motionconv.Motion, shifts: dict[str, np.ndarray], yaws: dict[str, np.ndarray]
) -> motionconv.Motion:
    """``motion`` with each side's ankle moved by ``shifts[side]`` (F, 3, across the floor)
    and its foot turned about the vertical by ``yaws[side]`` (F,, radians), the rest of
    the figure as it was: the thigh swings about the hip to carry the ankle there (the
    shin keeps its bend), and the foot keeps its world tilt."""
    roles = match_roles(motion.skeleton).roles
    parents = motion.skeleton.parents
    pos, world = motionconv.ops.forward_kinematics(motion)
    rotations = motion.rotations.copy()
    for side in shifts:
        hip, shin, foot = (roles[f"{side}{p}"] for p in ("UpperLeg", "LowerLeg", "Foot"))
        swing = _shortest_arc(pos[:, foot] - pos[:, hip], pos[:, foot] + shifts[side] - pos[:, hip])
        above = Rotation.from_quat(world[:, parents[hip]])
        thigh = swing * Rotation.from_quat(world[:, hip])
        rotations[:, hip] = (above.inv() * thigh).as_quat()
        # the joints between the thigh and the foot keep their local turns: they swing too
        carried = swing * Rotation.from_quat(world[:, parents[foot]])
        turn = Rotation.from_rotvec(np.outer(yaws[side], [0.0, 1.0, 0.0]))
        rotations[:, foot] = (carried.inv() * turn * Rotation.from_quat(world[:, foot])).as_quat()
        assert shin in motion.skeleton.ancestors(foot)
    return motion.replace(rotations=rotations)


def _envelope(t: np.ndarray, start: float, stop: float, fade: float) -> np.ndarray:
    """1 over [start, stop], easing to 0 over ``fade`` seconds either side."""
    u = np.clip(1 - np.maximum(start - t, t - stop) / fade, 0.0, 1.0)
    return np.where((t >= start) & (t <= stop), 1.0, u * u * (3 - 2 * u))


def phone_feet(motion: motionconv.Motion, seed: int) -> motionconv.Motion:
    """``motion``'s feet as an iPhone tracks them (what the real takes show):

    - drags of 2-6 cm along the floor at 0.15-0.25 m/s at the edges of a stance (its end
      more often than its start), at the height the foot stands at, undone over the
      swing;
    - the foot's heading wandering over each stance by 1-10 degrees (a few near 10, most
      near 2), turning about the ankle or about the ball (the ankle swinging round it);
    - every couple of seconds, a frame or two where an ankle jumps 3-8 cm and comes back.
    """
    rng = np.random.default_rng(1000 + seed)
    fps, frames = motion.fps, motion.frame_count
    t = np.arange(frames) / fps
    pos = motionconv.ops.forward_kinematics(motion)[0]
    roles = match_roles(motion.skeleton).roles
    shifts, yaws = {}, {}
    for side in ("left", "right"):
        shift, yaw = np.zeros((frames, 3)), np.zeros(frames)
        ankle = pos[:, roles[f"{side}Foot"]]
        toes = roles.get(f"{side}Toes")
        ball = pos[:, toes] if toes is not None else ankle
        for a, b in still_ankle_runs(motion, side):
            start, stop = t[a], t[b - 1]
            for edge, chance in ((stop, 0.7), (start, 0.4)):
                if rng.uniform() > chance:
                    continue
                pace = rng.uniform(0.15, 0.25)  # a short stance drags less far, as slowly
                dist = min(rng.uniform(0.02, 0.06), pace * 0.6 * (stop - start))
                span = dist / pace
                way = rng.uniform(0, 2 * np.pi)
                direction = np.array([np.cos(way), 0.0, np.sin(way)])
                if edge == stop:  # slides for ``span`` before lift-off, undone in the air
                    inside = np.clip((t - (stop - span)) / span, 0, 1)
                    after = _envelope(t, stop - span, stop, 0.25)
                    amount = np.where(t <= stop, inside, after)
                else:  # lands that far off and slides onto its spot
                    inside = np.clip(1 - (t - start) / span, 0, 1)
                    before = _envelope(t, start, start + span, 0.25)
                    amount = np.where(t >= start, inside, before)
                shift += dist * amount[:, None] * direction
            amplitude = np.radians(min(10.0, rng.lognormal(np.log(2.0), 0.7)))
            wobble = np.sin(2 * np.pi * (t - start) / rng.uniform(0.8, 2.0) + rng.uniform(0, 6.3))
            turn = amplitude * wobble * _envelope(t, start, stop, 0.1)
            yaw += turn
            if rng.uniform() < 0.5:  # about the ball: the ankle swings round it
                arm = (ankle - ball) * [1.0, 0.0, 1.0]
                c, s = np.cos(turn)[:, None], np.sin(turn)[:, None]
                turned = np.stack(
                    [c[:, 0] * arm[:, 0] + s[:, 0] * arm[:, 2], arm[:, 1],
                     -s[:, 0] * arm[:, 0] + c[:, 0] * arm[:, 2]], -1
                )  # fmt: skip
                shift += turned - arm
        for _ in range(max(1, int(t[-1] // 2))):
            k = int(rng.integers(1, frames - 3))
            way = rng.uniform(0, 2 * np.pi)
            jump = rng.uniform(0.03, 0.08) * np.array([np.cos(way), 0.0, np.sin(way)])
            shift[k : k + int(rng.integers(1, 3))] += jump
        shifts[side], yaws[side] = shift, yaw
    return moved_feet(motion, shifts, yaws)


def phone_take(motion: motionconv.Motion, seed: int) -> motionconv.Motion:
    """``motion`` as an iPhone records it: its feet (``phone_feet``), then its root
    (``monocular``)."""
    return monocular(phone_feet(motion, seed), seed)


# ---- measures of the hold ---------------------------------------------------------------


def still_ankle_runs(motion: motionconv.Motion, side: str) -> list[tuple[int, int]]:
    """The clean take's own still frames (issue 35's truth check): its ankle slower than
    0.1 m/s over both neighbouring frames, its foot's lowest point within 3 cm of its
    floor, for 0.1 s or more."""
    roles = match_roles(motion.skeleton).roles
    ankle = world_positions(motion)[:, roles[f"{side}Foot"]]
    step = np.linalg.norm(np.diff(ankle, axis=0), axis=-1) * motion.fps
    slow = np.zeros(motion.frame_count, dtype=bool)
    slow[1:-1] = (step[:-1] < 0.1) & (step[1:] < 0.1)
    floor = _floor_level(motion)
    low = feet(motion)[side]["lowest"] - floor < 0.03
    return [(a, b) for a, b in runs(slow & low) if b - a >= 0.1 * motion.fps]


def _floor_level(motion: motionconv.Motion) -> float:
    lowest = np.minimum(*(f["lowest"] for f in feet(motion).values()))
    return float(np.percentile(lowest, 5))


def hold_drifts(clean: motionconv.Motion, out: motionconv.Motion) -> np.ndarray:
    """Per still run of the clean take (``still_ankle_runs``, both feet): how far the
    output's ankle drifts from the clean take's over the run, across the floor (twice the
    largest distance of their difference from its mean). Where the output stands across
    the floor is not judged, only that it holds as the clean take does."""
    ours, theirs = world_positions(out), world_positions(clean)
    roles = match_roles(clean.skeleton).roles
    out_roles = match_roles(out.skeleton).roles
    drifts = []
    for side in ("left", "right"):
        a_clean, a_out = roles[f"{side}Foot"], out_roles[f"{side}Foot"]
        for a, b in still_ankle_runs(clean, side):
            apart = (ours[a:b, a_out] - theirs[a:b, a_clean])[:, [0, 2]]
            drifts.append(2 * np.linalg.norm(apart - apart.mean(axis=0), axis=-1).max())
    return np.array(drifts)


def planted_slides(out: motionconv.Motion) -> np.ndarray:
    """The real takes' measure, with no truth: runs of 5 frames or more where an ankle moves
    under 0.25 m/s (in 3D, frame to frame) and is no higher than 5 cm above the other
    ankle; over each, the slide is twice the largest distance of the ankle (across the
    floor) from its mean."""
    both = feet(out)
    slides = []
    for side, found in stance_runs_of(out).items():
        for a, b in found:
            across = both[side]["ankle"][a:b][:, [0, 2]]
            slides.append(2 * np.linalg.norm(across - across.mean(axis=0), axis=-1).max())
    return np.array(slides)


def heading_drifts(clean: motionconv.Motion, out: motionconv.Motion) -> np.ndarray:
    """Per still run of the clean take (``still_ankle_runs``, both feet): how far (degrees)
    the output foot's heading (ankle to ball, across the floor) turns against the clean
    take's over the run (the range of their difference)."""
    ours, theirs = feet(out), feet(clean)
    turns = []
    for side in ("left", "right"):
        apart = np.unwrap(_facing(ours[side]) - _facing(theirs[side]))
        turns += [np.degrees(np.ptp(apart[a:b])) for a, b in still_ankle_runs(clean, side)]
    return np.array(turns)


def _facing(foot: dict[str, np.ndarray]) -> np.ndarray:
    """A foot's heading across the floor (radians about +Y), from its ankle to its ball."""
    ahead = foot["ball"] - foot["ankle"]
    return np.arctan2(ahead[:, 0], ahead[:, 2])


def planted_lowest(clean: motionconv.Motion, out: motionconv.Motion) -> np.ndarray:
    """The output's lowest foot point (joints and end sites) over the clean take's still
    runs, both feet: where a planted foot stands against the floor (y = 0)."""
    ours = feet(out)
    return np.concatenate(
        [ours[side]["lowest"][a:b] for side in ours for a, b in still_ankle_runs(clean, side)]
    )


# ---- a phone's root, as the real takes measure (issue 41) -------------------------------

# What four real iPhone takes measure at 24 fps (the recordings stay private): the ranges
# the noise model is held to (``phone_statistics``), as (low, high).
PHONE_RANGES = {
    "residual median cm": (0.6, 2.3),  # hips across the floor against a 0.15 s Gaussian
    "residual p95 cm": (3.9, 7.2),
    "residual p99 cm": (7.6, 12.2),
    "autocorrelation lag 1": (0.69, 0.80),
    "autocorrelation lag 3": (0.05, 0.36),
    "vertical jitter p95 cm": (0.9, 4.4),
    "acceleration p99 m/s2": (46.0, 70.0),  # hips across the floor
    "stance slide median cm": (1.7, 3.1),
    "stance slide p95 cm": (3.1, 10.0),
    "stance drift cm/s": (3.5, 5.2),
}


def _smooth_noise(rng: np.random.Generator, frames: int, sigma: float, dims: int) -> np.ndarray:
    """(frames, dims) white noise smoothed by a Gaussian of ``sigma`` frames, unit std."""
    white = rng.normal(0.0, 1.0, (frames + 8 * int(sigma + 1), dims))
    taps = np.exp(-0.5 * (np.arange(-4 * int(sigma + 1), 4 * int(sigma + 1) + 1) / sigma) ** 2)
    out = np.stack([np.convolve(white[:, d], taps, mode="valid") for d in range(dims)], -1)
    return out[:frames] / out[:frames].std(axis=0)


def phone_root(motion: motionconv.Motion, seed: int) -> motionconv.Motion:
    """``motion`` with its root moved as the real phone takes move it (at any frame rate,
    calibrated at 24 fps): a float of 10-35 cm, a bob of 2-4 cm at 0.2-0.7 Hz and a dip of
    3-8 cm for 0.3-0.6 s every few seconds; across the floor a jitter correlated over about
    three frames at 24 fps, pops of 5-12 cm lasting 2-3 such frames every second or two,
    and a drift of about 4 cm/s that turns every half second or so (the take's slow wander
    taken out, so it does not walk away); up and down a correlated jitter of a centimetre."""
    rng = np.random.default_rng(5000 + seed)
    fps, frames = motion.fps, motion.frame_count
    t = np.arange(frames) / fps
    per_24 = fps / 24.0  # frames of this take per frame at 24 fps
    across = rng.uniform(0.006, 0.008) * _smooth_noise(rng, frames, 2.5 * per_24, 2)
    for _ in range(rng.poisson(max(1.0, t[-1] * 0.45))):  # the pops
        middle, width = rng.uniform(0, t[-1]), rng.uniform(1.5, 2.0) / 24.0
        way = rng.uniform(0, 2 * np.pi)
        bump = np.clip(1 - np.abs(t - middle) / width, 0, 1)
        bump = 0.5 - 0.5 * np.cos(np.pi * bump)
        across += rng.uniform(0.07, 0.12) * bump[:, None] * [np.cos(way), np.sin(way)]
    velocity = rng.uniform(0.025, 0.035) * _smooth_noise(rng, frames, 0.3 * fps, 2) / np.sqrt(2)
    drift = np.cumsum(velocity, axis=0) / fps
    drift -= _gaussian(drift, 1.0 * fps)
    up = rng.uniform(0.10, 0.35) + rng.uniform(0.02, 0.04) * np.sin(
        2 * np.pi * rng.uniform(0.2, 0.7) * t + rng.uniform(0, 2 * np.pi)
    )
    for _ in range(max(1, int(t[-1] // 4))):
        middle, width = rng.uniform(0.5, max(0.6, t[-1] - 0.5)), rng.uniform(0.3, 0.6)
        dip = np.clip(1 - np.abs(t - middle) / (width / 2), 0, 1)
        up -= rng.uniform(0.03, 0.08) * (0.5 - 0.5 * np.cos(np.pi * dip))
    up += rng.uniform(0.006, 0.01) * _smooth_noise(rng, frames, 1.3 * per_24, 1)[:, 0]
    moved = motion.translations.copy()
    moved[:, 0] += np.stack([across[:, 0] + drift[:, 0], up, across[:, 1] + drift[:, 1]], -1)
    return motion.replace(translations=moved, meta={**motion.meta, MONOCULAR_KEY: True})


def phone_like_take(motion: motionconv.Motion, seed: int) -> motionconv.Motion:
    """``motion`` as the real phone takes measure: its feet (``phone_feet``), then its root
    (``phone_root``)."""
    return phone_root(phone_feet(motion, seed), seed)


def _gaussian(values: np.ndarray, sigma: float) -> np.ndarray:
    half = int(4 * sigma + 1)
    kernel = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    kernel /= kernel.sum()
    padded = np.pad(values, ((half, half), (0, 0)), mode="edge")
    return np.stack(
        [np.convolve(padded[:, d], kernel, mode="valid") for d in range(values.shape[1])], -1
    )


def phone_statistics(
    motion: motionconv.Motion, clean: motionconv.Motion | None = None
) -> dict[str, float]:
    """The measures of ``PHONE_RANGES``, of ``motion`` resampled to 24 fps: the hips (the
    root) against their 0.15 s Gaussian-smoothed path, and the ankles over stance runs (an
    ankle under 0.25 m/s and no more than 5 cm above the other ankle, 5 frames or more).
    With ``clean`` (the take before its noise), the vertical jitter is the noise's alone
    (a studio take's jumps are no phone's jitter)."""
    take = motionconv.ops.resample(motion, 24.0) if motion.fps != 24.0 else motion
    hips = world_positions(take)[:, 0]
    height = hips[:, 1:2]
    if clean is not None:
        before = motionconv.ops.resample(clean, 24.0) if clean.fps != 24.0 else clean
        height = height - world_positions(before)[:, 0, 1:2]
    smooth = _gaussian(hips, 0.15 * 24)
    residual = hips[:, [0, 2]] - smooth[:, [0, 2]]
    size = np.linalg.norm(residual, axis=-1) * 100
    lag = [
        float(np.mean([np.corrcoef(residual[:-k, d], residual[k:, d])[0, 1] for d in range(2)]))
        for k in (1, 3)
    ]
    vertical = np.abs(height - _gaussian(height, 0.15 * 24))[:, 0] * 100
    accel = np.linalg.norm(np.diff(hips[:, [0, 2]], 2, axis=0), axis=-1) * 24**2
    slides, drifts = stance_slides(take)
    return {
        "residual median cm": float(np.median(size)),
        "residual p95 cm": float(np.percentile(size, 95)),
        "residual p99 cm": float(np.percentile(size, 99)),
        "autocorrelation lag 1": lag[0],
        "autocorrelation lag 3": lag[1],
        "vertical jitter p95 cm": float(np.percentile(vertical, 95)),
        "acceleration p99 m/s2": float(np.percentile(accel, 99)),
        "stance slide median cm": float(np.median(slides)) * 100 if len(slides) else np.nan,
        "stance slide p95 cm": float(np.percentile(slides, 95)) * 100 if len(slides) else np.nan,
        "stance drift cm/s": float(np.median(drifts)) * 100 if len(slides) else np.nan,
    }


def stance_slides(motion: motionconv.Motion) -> tuple[np.ndarray, np.ndarray]:
    """Over the stance runs of ``phone_statistics``: each run's slide (m, the largest
    distance across the floor between two of its ankle positions) and drift (m/s, its
    ankle's straight-line speed fitted over the run)."""
    both = feet(motion)
    slides, drifts = [], []
    for side, found in stance_runs_of(motion).items():
        for a, b in found:
            across = both[side]["ankle"][a:b][:, [0, 2]]
            apart = np.linalg.norm(across[:, None] - across[None], axis=-1)
            slides.append(apart.max())
            t = np.arange(b - a) / motion.fps
            t = t - t.mean()
            drifts.append(np.linalg.norm(t @ (across - across.mean(axis=0)) / (t @ t)))
    return np.array(slides), np.array(drifts)


def stance_runs_of(motion: motionconv.Motion) -> dict[str, list[tuple[int, int]]]:
    """Per side, the stance runs of ``phone_statistics`` (an ankle under 0.25 m/s and no
    more than 5 cm above the other ankle, 5 frames or more)."""
    both = feet(motion)
    out = {}
    for side, other in (("left", "right"), ("right", "left")):
        ankle = both[side]["ankle"]
        step = np.linalg.norm(np.diff(ankle, axis=0), axis=-1) * motion.fps
        slow = np.concatenate([[False], step < 0.25])
        low = ankle[:, 1] - both[other]["ankle"][:, 1] <= 0.05
        out[side] = [(a, b) for a, b in runs(slow & low) if b - a >= 5]
    return out
