"""Two-bone leg IK on whole takes: the ankle brought to a goal by turning the thigh and the
shin, the knee kept in the plane the leg already bends in, never straighter than REACH of
thigh plus shin (or than the leg already is). Returns the turns (world-space quaternions,
per frame) to apply, so the caller composes them into its own joints; the foot's own world
rotation is the caller's to keep. Arrays over all frames; no loop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model import rotations as rot

REACH = 0.995  # the farthest a leg stretches, of thigh plus shin


@dataclass(frozen=True)
class LegTurns:
    """World-space turns (F, 4) for the thigh (about the hip) and for the shin (about the
    knee, after the thigh's turn), and the new knee and ankle positions (F, 3)."""

    thigh: np.ndarray
    shin: np.ndarray
    knee: np.ndarray
    ankle: np.ndarray


def reach(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, goal: np.ndarray) -> LegTurns:
    """The turns that bring ``ankle`` to ``goal`` (all (F, 3) world positions), the knee
    bending in the plane of hip, knee and ankle (its bend direction kept)."""
    thigh_len = np.linalg.norm(knee - hip, axis=-1)
    shin_len = np.linalg.norm(ankle - knee, axis=-1)
    to_goal = goal - hip
    dist = np.linalg.norm(to_goal, axis=-1)
    shortest = np.abs(thigh_len - shin_len) + 1e-6
    # Never straighter than REACH, unless the leg already is: a goal where the ankle
    # stands leaves the leg as it is.
    longest = np.maximum(REACH * (thigh_len + shin_len), np.linalg.norm(ankle - hip, axis=-1))
    dist_c = np.clip(dist, shortest, longest)
    u = to_goal / np.maximum(dist, 1e-12)[:, None]
    # The bend direction: the knee's offset from the hip-goal line, as it is now.
    bend = knee - hip
    bend = bend - np.sum(bend * u, axis=-1, keepdims=True) * u
    bend_len = np.linalg.norm(bend, axis=-1, keepdims=True)
    fallback = np.cross(u, ankle - hip)  # a straight leg: any side, the current one's
    fallback = np.cross(fallback, u)
    bend = np.where(bend_len > 1e-9, bend / np.maximum(bend_len, 1e-12), rot.unit(fallback))
    cos_hip = (thigh_len**2 + dist_c**2 - shin_len**2) / (2 * thigh_len * dist_c)
    cos_hip = np.clip(cos_hip, -1.0, 1.0)
    sin_hip = np.sqrt(1.0 - cos_hip**2)
    new_knee = hip + thigh_len[:, None] * (cos_hip[:, None] * u + sin_hip[:, None] * bend)
    new_ankle = hip + dist_c[:, None] * u
    thigh = rot.shortest_arc(rot.unit(knee - hip), rot.unit(new_knee - hip))
    turned_shin = rot.quat_apply(thigh, ankle - knee)
    shin = rot.shortest_arc(rot.unit(turned_shin), rot.unit(new_ankle - new_knee))
    return LegTurns(thigh, shin, new_knee, new_ankle)
