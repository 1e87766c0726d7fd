"""Two-bone leg IK on whole takes: the ankle brought to a goal by turning the thigh and the
shin, the knee kept in the plane the leg already bends in, never straighter than REACH of
thigh plus shin (or than the leg already is). Returns the turns (world-space quaternions,
per frame) to apply, so the caller composes them into its own joints; the foot's own world
rotation is the caller's to keep. Arrays over all frames; no loop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import rotations as rot

REACH = 0.995  # the farthest a leg stretches, of thigh plus shin


@dataclass(frozen=True)
class LegTurns:
    """World-space turns (F, 4) for the thigh (about the hip) and for the shin (about the
    knee, after the thigh's turn), and the new knee and ankle positions (F, 3)."""

    thigh: np.ndarray
    shin: np.ndarray
    knee: np.ndarray
    ankle: np.ndarray


def reach(
    hip: np.ndarray,
    knee: np.ndarray,
    ankle: np.ndarray,
    goal: np.ndarray,
    forward: np.ndarray | None = None,
    straightest: float = REACH,
) -> LegTurns:
    """The turns that bring ``ankle`` to ``goal`` (all (F, 3) world positions), the knee
    bending in the plane it bends in now (for a straight leg, toward ``forward``, the way
    the foot points, when given). The leg never stretches past ``straightest`` of thigh
    plus shin, unless it already does: a goal where the ankle stands leaves it as it is."""
    thigh_len = np.linalg.norm(knee - hip, axis=-1)
    shin_len = np.linalg.norm(ankle - knee, axis=-1)
    to_goal = goal - hip
    dist = np.linalg.norm(to_goal, axis=-1)
    shortest = np.abs(thigh_len - shin_len) + 1e-6
    longest = np.maximum(straightest * (thigh_len + shin_len), np.linalg.norm(ankle - hip, axis=-1))
    dist_c = np.clip(dist, shortest, longest)
    u = to_goal / np.maximum(dist, 1e-12)[:, None]
    # The bend plane: the knee's own (hip, knee, ankle), seen across the line to the goal;
    # a straight leg's bends toward ``forward``.
    normal = np.cross(knee - hip, ankle - knee)
    if forward is not None:
        scale = (thigh_len * shin_len)[:, None]
        normal = normal + 1e-3 * scale * rot.unit(np.cross(forward, knee - hip))
    normal = rot.unit(normal - np.sum(normal * u, axis=-1, keepdims=True) * u)
    bend = np.cross(u, normal)
    cos_hip = (thigh_len**2 + dist_c**2 - shin_len**2) / (2 * thigh_len * dist_c)
    cos_hip = np.clip(cos_hip, -1.0, 1.0)
    sin_hip = np.sqrt(1.0 - cos_hip**2)
    new_knee = hip + thigh_len[:, None] * (cos_hip[:, None] * u + sin_hip[:, None] * bend)
    new_ankle = hip + dist_c[:, None] * u
    thigh = rot.shortest_arc(rot.unit(knee - hip), rot.unit(new_knee - hip))
    turned_shin = rot.quat_apply(thigh, ankle - knee)
    shin = rot.shortest_arc(rot.unit(turned_shin), rot.unit(new_ankle - new_knee))
    return LegTurns(thigh, shin, new_knee, new_ankle)
