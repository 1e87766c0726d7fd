"""The path of a root-relative take from its planted feet (ground/feet_path.py), on
synthetic gaits: a walker whose stance foot stays put in the world, seen from its hips."""

from __future__ import annotations

import numpy as np

from motionconv.ground.feet_path import path_from_feet, root_never_moves

FPS = 30.0


def walker(speed: float, frames: int, height_noise: float = 0.0, seed: int = 0):
    """(F, 2, 3) two ankles of a walk at ``speed`` m/s along +Z, seen from the hips (the
    root's path taken out), and the root's true path (F, 2). Each foot stands still in the
    world for 0.6 s, then swings 5 cm up to its next spot in 0.4 s, half a cycle apart."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / FPS
    root = np.stack([np.zeros(frames), speed * t], axis=1)
    cycle, stance = 1.0, 0.6
    feet = np.zeros((frames, 2, 3))
    for k, shift in enumerate((0.0, 0.5)):
        phase = (t + shift) % cycle
        start = t - phase  # when this cycle's stance began
        step = speed * cycle
        spot = speed * (start + cycle / 2) + 0.0  # where the foot stands this cycle
        swing = np.clip((phase - stance) / (cycle - stance), 0.0, 1.0)
        z = np.where(phase < stance, spot, spot + step * (0.5 - 0.5 * np.cos(np.pi * swing)))
        y = 0.08 + 0.05 * np.sin(np.pi * swing) * (phase >= stance)
        feet[:, k] = np.stack([np.full(frames, 0.1 * (1 - 2 * k)), y, z], axis=1)
    feet[..., 2] -= root[:, None, 1]
    feet[..., 1] += rng.normal(0.0, height_noise, feet[..., 1].shape)
    return feet, root


def test_a_walk_seen_from_its_hips_walks_its_distance_again():
    feet, root = walker(1.2, 300)
    path = path_from_feet(feet, FPS)
    walked = np.linalg.norm(path[-1] - path[0])
    assert abs(walked / np.linalg.norm(root[-1] - root[0]) - 1.0) < 0.03
    assert np.abs(path[:, 0]).max() < 0.02  # straight ahead, not sideways
    # the stance foot is still in the world on the path found
    world = feet[..., 2] + path[:, None, 1]
    lower = feet[..., 1].argmin(axis=1)
    still = world[np.arange(len(world)), lower]
    assert np.percentile(np.abs(np.diff(still)) * FPS, 50) < 0.05


def test_a_centimetre_of_height_jitter_does_not_shorten_the_walk():
    feet, root = walker(1.0, 300, height_noise=0.005, seed=1)
    walked = np.linalg.norm(path_from_feet(feet, FPS)[-1])
    assert abs(walked / np.linalg.norm(root[-1]) - 1.0) < 0.05


def test_only_a_root_that_stays_put_while_the_feet_sweep_is_root_relative():
    feet, root = walker(1.0, 120)
    hips = np.zeros((120, 3))
    assert root_never_moves(hips, feet)
    moving = hips.copy()
    moving[:, 2] = root[:, 1]
    assert not root_never_moves(moving, feet)
    assert not root_never_moves(hips, np.zeros_like(feet))  # standing still: nothing to do
