"""The participant's upper body: neutral joint positions, shoulder/elbow geometry, skeleton frames."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray
from hrc_tool.human.participant_params import ParticipantParams, ParticipantScene
from hrc_tool.human.skeleton import JOINT_INDEX, N_JOINTS

_NEUTRAL = {  # joint: (forward, lateral (+ = body's right), height above floor), for height_scale 1
    "head": (0.0, 0.0, "head_height_m"),
    "neck": (0.0, 0.0, "neck_height_m"),
    "torso": (0.0, 0.0, "torso_height_m"),
    "left_shoulder": (0.0, -1.0, "shoulder_height_m"),
    "right_shoulder": (0.0, 1.0, "shoulder_height_m"),
    "left_hip": (0.0, -1.0, "hip_height_m"),
    "right_hip": (0.0, 1.0, "hip_height_m"),
    "left_knee": (0.02, -1.0, "knee_height_m"),
    "right_knee": (0.02, 1.0, "knee_height_m"),
    "left_foot": (0.05, -1.1, "foot_height_m"),
    "right_foot": (0.05, 1.1, "foot_height_m"),
}
_UPPER_BODY = ("head", "neck", "torso", "left_shoulder", "right_shoulder")


def _rotate(v: FloatArray, axis: FloatArray, angle: NDArray[np.floating[Any]]) -> FloatArray:
    """Rodrigues rotation of vectors v (..., 3) about a unit axis (3,) by angle(s) (...,) or scalar."""
    c = np.cos(angle)[..., None]
    s = np.sin(angle)[..., None]
    rotated: FloatArray = v * c + np.cross(axis, v) * s + axis * (v @ axis)[..., None] * (1.0 - c)
    return rotated


def elbow_position(
    shoulder: FloatArray, hand: FloatArray, upper_m: float, fore_m: float, pole: FloatArray
) -> FloatArray:
    """Two-bone IK: elbow with |elbow - shoulder| = upper_m and, when reachable, |hand - elbow| = fore_m.

    The elbow bends toward `pole`; an unreachable hand gets a straight arm pointing at it.
    """
    to_hand = hand - shoulder
    dist = float(np.linalg.norm(to_hand))
    if dist < 1e-9:
        return shoulder + upper_m * pole / np.linalg.norm(pole)
    u = to_hand / dist
    d = float(np.clip(dist, abs(upper_m - fore_m) + 1e-9, upper_m + fore_m))
    along = (upper_m**2 - fore_m**2 + d**2) / (2.0 * d)
    radius = float(np.sqrt(max(upper_m**2 - along**2, 0.0)))
    p: NDArray[np.floating[Any]] = pole - (pole @ u) * u
    if np.linalg.norm(p) < 1e-9:
        p = np.cross(u, [0.0, 0.0, 1.0]) if abs(u[2]) < 0.99 else np.cross(u, [1.0, 0.0, 0.0])
    return shoulder + along * u + radius * p / np.linalg.norm(p)


class _Body:
    """Noise-free 15-landmark skeleton in robot_base for a given working-hand position."""

    def __init__(self, scene: ParticipantScene, params: ParticipantParams):
        b = params.body
        self.b = b
        home = scene.home_hand_xyz
        away = home[:2] - scene.robot_xyz[:2]
        if np.linalg.norm(away) < 1e-6:
            raise InputError("participant: home hand position is above the robot base; cannot place the body")
        away = away / np.linalg.norm(away)
        self.forward = np.array([-away[0], -away[1], 0.0])
        self.right = np.cross(self.forward, [0.0, 0.0, 1.0])
        centre = np.array([*(home[:2] + b.stand_back_m * away), scene.floor_z_m])
        s = b.height_scale
        self.neutral = {}
        for name, (fwd, lat, height_field) in _NEUTRAL.items():
            half = b.shoulder_half_width_m if "shoulder" in name else b.hip_half_width_m
            z = s * getattr(b, height_field)
            self.neutral[name] = centre + s * fwd * self.forward + s * lat * half * self.right + np.array([0, 0, z])
        self.hip_centre = 0.5 * (self.neutral["left_hip"] + self.neutral["right_hip"])
        self.upper_m = s * b.upper_arm_m
        self.fore_m = s * b.forearm_m
        self.reach_m = b.reach_margin * (self.upper_m + self.fore_m)
        self.side = params.handedness
        self.other = "left" if self.side == "right" else "right"
        other_sign = 1.0 if self.other == "right" else -1.0
        other_shoulder = self.neutral[f"{self.other}_shoulder"]
        self.other_rest = np.array([*(other_shoulder[:2] + 0.1 * self.forward[:2] + 0.05 * other_sign * self.right[:2]),
                                    home[2] - 0.03])
        self.lean_grid = np.linspace(0.0, b.max_lean_rad, 121)
        self._cache_key: bytes | None = None
        self._cache: FloatArray | None = None

    def _lean(self, hand: FloatArray) -> tuple[FloatArray, float]:
        shoulder = self.neutral[f"{self.side}_shoulder"]
        horizontal = (hand - self.hip_centre) * [1.0, 1.0, 0.0]
        direction = horizontal / np.linalg.norm(horizontal) if np.linalg.norm(horizontal) > 1e-6 else self.forward
        axis = np.cross([0.0, 0.0, 1.0], direction)
        if np.linalg.norm(hand - shoulder) <= self.reach_m:
            return axis, 0.0
        shoulders = self.hip_centre + _rotate(shoulder - self.hip_centre, axis, self.lean_grid)
        dist = np.linalg.norm(hand - shoulders, axis=1)
        inside = np.flatnonzero(dist <= self.reach_m)
        if inside.size == 0:
            return axis, float(self.lean_grid[int(np.argmin(dist))])
        k = int(inside[0])
        frac = (dist[k - 1] - self.reach_m) / (dist[k - 1] - dist[k])
        return axis, float(self.lean_grid[k - 1] + frac * (self.lean_grid[k] - self.lean_grid[k - 1]))

    def joints(self, hand: FloatArray) -> FloatArray:
        """(15, 3) joints in robot_base, m, with the working hand at `hand`."""
        key = hand.tobytes()
        if key == self._cache_key and self._cache is not None:
            return self._cache
        axis, angle = self._lean(hand)
        out = np.empty((N_JOINTS, 3))
        for name, xyz in self.neutral.items():
            if name in _UPPER_BODY and angle > 0:
                xyz = self.hip_centre + _rotate(xyz - self.hip_centre, axis, np.asarray(angle))
            out[JOINT_INDEX[name]] = xyz
        other_shoulder = out[JOINT_INDEX[f"{self.other}_shoulder"]]
        shift = (other_shoulder - self.neutral[f"{self.other}_shoulder"]) * [0.5, 0.5, 0.0]
        other_hand = self.other_rest + shift
        for side, hand_xyz in ((self.side, hand), (self.other, other_hand)):
            outward = self.right if side == "right" else -self.right
            pole = np.array([0.0, 0.0, -1.0]) + 0.5 * outward
            shoulder = out[JOINT_INDEX[f"{side}_shoulder"]]
            out[JOINT_INDEX[f"{side}_elbow"]] = elbow_position(shoulder, hand_xyz, self.upper_m, self.fore_m, pole)
            out[JOINT_INDEX[f"{side}_hand"]] = hand_xyz
        out.setflags(write=False)
        self._cache_key, self._cache = key, out
        return out
