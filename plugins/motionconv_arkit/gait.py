"""The synthetic walk's legs, as a person walks: each foot planted on a footprint for
STANCE of its stride (heel strike, flat, then the heel rising while the ball stays), then
swung to the next footprint; the legs reach their feet with two-bone IK in the body's
frame, the knees forward. All frames at once."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

STANCE = 0.6  # of a stride, each foot is planted
CLEARANCE = 0.06  # m: how high a swinging foot lifts
REACH = 0.97  # of thigh plus shin: how straight a planted leg stands at its straightest
HEEL_STRIKE = np.radians(-10.0)  # the foot's pitch as its heel lands (toes up)
HEEL_OFF = np.radians(25.0)  # its pitch as it leaves (heel up, on the ball)


@dataclass(frozen=True)
class LegShape:
    """One leg in the body's frame (+Y up, +Z ahead): the hip, the thigh and shin lengths,
    and the ankle's height and the foot's length ahead of it at rest."""

    hip: np.ndarray  # (3,)
    thigh: float
    shin: float
    foot: float


@dataclass(frozen=True)
class LegAngles:
    """Per frame: the thigh's turn about +Z (out to the side) and about +X (negative
    swings it forward), the knee's bend and the foot's turn about +X, in radians; and the
    ankle's height below the hip before the heel rises (what the feet stand on)."""

    abduct: np.ndarray
    thigh: np.ndarray
    knee: np.ndarray
    foot: np.ndarray
    base: np.ndarray


def _smooth(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3 - 2 * u)


def leg_angles(
    s: np.ndarray,
    leg: LegShape,
    period: float,
    offset: float,
    path: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
) -> LegAngles:
    """The leg's angles at seconds ``s`` for a stride of ``period`` seconds whose heel
    strikes fall at ``(k - offset) * period``; ``path(s)`` gives the body's heading
    (radians about +Y) and its position across the floor (x, z) at ``s``."""
    cycles = s / period + offset
    step = np.floor(cycles)
    frac = cycles - step
    planted = frac < STANCE

    def footprint(k: np.ndarray) -> np.ndarray:
        """(F, 2) where step ``k`` lands: under the hip at mid-stance."""
        heading, xz = path((k + STANCE / 2 - offset) * period)
        return xz + _turn(heading, leg.hip[[0, 2]])

    def in_body(k: np.ndarray, when: np.ndarray) -> np.ndarray:
        heading, xz = path(when)
        return _turn(-heading, footprint(k) - xz)

    on_floor = in_body(step, s)
    lift_off = in_body(step, (step + STANCE - offset) * period)
    landing = in_body(step + 1, (step + 1 - offset) * period)
    swing = _smooth((frac - STANCE) / (1 - STANCE))
    flat = np.where(planted[:, None], on_floor, lift_off + (landing - lift_off) * swing[:, None])
    length = leg.thigh + leg.shin
    rel = flat - leg.hip[[0, 2]]
    ahead = np.hypot(rel[:, 0], rel[:, 1])
    base = -np.sqrt(np.maximum((REACH * length) ** 2 - ahead**2, (0.6 * length) ** 2))
    stance = frac / STANCE
    pitch = np.where(
        planted,
        np.where(
            stance < 0.15,
            HEEL_STRIKE * (1 - stance / 0.15),
            np.where(stance < 0.7, 0.0, HEEL_OFF * (stance - 0.7) / 0.3),
        ),
        HEEL_OFF + (HEEL_STRIKE - HEEL_OFF) * swing,
    )
    # The heel rising on a planted ball lifts the ankle and brings it forward.
    rise = np.where(planted & (pitch > 0), leg.foot * np.sin(np.maximum(pitch, 0)), 0.0)
    forward = np.where(planted & (pitch > 0), leg.foot * (1 - np.cos(np.maximum(pitch, 0))), 0.0)
    lift = np.where(planted, 0.0, CLEARANCE * np.sin(np.pi * swing))
    dx = rel[:, 0]
    dy = base + rise + lift
    dz = rel[:, 1] + forward
    return _ik(leg, dx, dy, dz, pitch, base)


def _turn(angle: np.ndarray, xz: np.ndarray) -> np.ndarray:
    """(F, 2) the (x, z) ``xz`` turned by ``angle`` (F,) about +Y."""
    c, s = np.cos(angle), np.sin(angle)
    xz = np.broadcast_to(xz, np.shape(angle) + (2,))
    x, z = xz[..., 0], xz[..., 1]
    return np.stack([c * x + s * z, -s * x + c * z], axis=-1)


def _ik(leg: LegShape, dx, dy, dz, pitch, base) -> LegAngles:
    """Two-bone IK from the hip to the ankle offset (dx, dy, dz): the leg turned out to the
    side, then swung and bent in its own plane, the knee ahead; the foot pitched."""
    abduct = np.arctan2(dx, -dy)
    down = np.hypot(dx, dy)
    dist = np.clip(
        np.hypot(down, dz), abs(leg.thigh - leg.shin) + 1e-6, 0.999 * (leg.thigh + leg.shin)
    )
    toward = np.arctan2(dz, down)
    at_hip = np.arccos(
        np.clip((leg.thigh**2 + dist**2 - leg.shin**2) / (2 * leg.thigh * dist), -1, 1)
    )
    inner = np.arccos(
        np.clip((leg.thigh**2 + leg.shin**2 - dist**2) / (2 * leg.thigh * leg.shin), -1, 1)
    )
    thigh = -(toward + at_hip)
    knee = np.pi - inner
    return LegAngles(abduct, thigh, knee, pitch - thigh - knee, base)
