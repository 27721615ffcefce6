"""Human hand motion models: minimum-jerk reaches (Flash & Hogan 1985) and tracker noise; the hard
participant's curved, skewed reaches and correlated tracker noise."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_common.geometry import FloatArray


def min_jerk_fraction(tau: ArrayLike) -> FloatArray:
    """s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 for tau in [0, 1] (clipped outside)."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s: FloatArray = t**3 * (10.0 - 15.0 * t + 6.0 * t * t)
    return s


def min_jerk(start: FloatArray, end: FloatArray, duration_s: float, t: ArrayLike) -> FloatArray:
    """Positions (len(t), 3) of a minimum-jerk reach from start to end sampled at times t."""
    s = min_jerk_fraction(np.asarray(t, dtype=float) / duration_s)
    return np.asarray(start)[None, :] + s[:, None] * (np.asarray(end) - np.asarray(start))[None, :]


@dataclass(frozen=True)
class TrackerNoise:
    """Kinect-like skeleton noise: Gaussian jitter, rare outliers and dropouts (FACTS.md)."""

    sigma_m: float = 0.015
    outlier_probability: float = 0.01
    outlier_sigma_m: float = 0.15
    dropout_probability: float = 0.01

    def apply(self, rng: np.random.Generator, xyz: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Noisy copy of (n, 3) positions and a (n,) mask of the samples that were delivered."""
        xyz = np.asarray(xyz, dtype=float)
        noisy = xyz + rng.normal(0.0, self.sigma_m, xyz.shape)
        outliers = rng.random(xyz.shape[0]) < self.outlier_probability
        noisy[outliers] += rng.normal(0.0, self.outlier_sigma_m, (int(outliers.sum()), 3))
        delivered = rng.random(xyz.shape[0]) >= self.dropout_probability
        return noisy, delivered


# --- the hard participant's reaches and tracker noise (docs/realism.md, fitted to a Kinect dataset) -------


@lru_cache(maxsize=64)
def _profile_table(peak_fraction: float, order: float) -> tuple[FloatArray, FloatArray]:
    """Grid tau (1025,) and s(tau) of the speed profile v ∝ tau^a (1 - tau)^b, a + b = order, peak at a / order."""
    a, b = order * peak_fraction, order * (1.0 - peak_fraction)
    tau: FloatArray = np.linspace(0.0, 1.0, 1025, dtype=float)
    v: FloatArray = np.asarray(tau**a * (1.0 - tau) ** b, dtype=float)
    s: FloatArray = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]))])
    s /= s[-1]
    tau.setflags(write=False)
    s.setflags(write=False)
    return tau, s


def skewed_fraction(tau: ArrayLike, peak_fraction: float = 0.5, order: float = 4.0) -> FloatArray:
    """Path fraction s(tau) in [0, 1] whose speed ds/dtau ∝ tau^a (1 - tau)^b peaks at tau = peak_fraction.

    a + b = order; order 4 and peak 0.5 is the minimum-jerk profile (10 tau^3 - 15 tau^4 + 6 tau^5)
    up to the grid interpolation; a lower order gives a broader, flatter bell.
    """
    if not (0.0 < peak_fraction < 1.0 and order > 0):
        raise ValueError(f"speed profile: need 0 < peak_fraction < 1 and order > 0, got {peak_fraction}, {order}")
    grid, s = _profile_table(float(peak_fraction), float(order))
    out: FloatArray = np.interp(np.clip(np.asarray(tau, dtype=float), 0.0, 1.0), grid, s)
    return out


@dataclass(frozen=True)
class ReachShape:
    """A curved reach: the straight chord, bowed sideways (horizontal, perpendicular to the chord) by
    `bow_m` and lifted by `lift_m` at mid-path (both ∝ sin(pi s)), timed by `skewed_fraction`."""

    bow_m: float = 0.0
    lift_m: float = 0.0
    peak_fraction: float = 0.5
    order: float = 4.0

    def positions(self, start: FloatArray, end: FloatArray, duration_s: float, t: ArrayLike) -> FloatArray:
        """Positions (len(t), 3) at times t since the reach started (clipped to [0, duration_s])."""
        start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
        s = skewed_fraction(np.asarray(t, dtype=float) / duration_s, self.peak_fraction, self.order)
        chord = end - start
        side = np.cross([0.0, 0.0, 1.0], chord)
        norm = float(np.linalg.norm(side))
        side = side / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
        bump = np.sin(np.pi * s)
        out: FloatArray = (start[None, :] + s[:, None] * chord[None, :] + (self.bow_m * bump)[:, None] * side[None, :]
                           + (self.lift_m * bump)[:, None] * np.array([0.0, 0.0, 1.0])[None, :])
        return out


class SmoothNoise:
    """Correlated tracker noise: an Ornstein-Uhlenbeck process per joint and axis (sd sigma_m, correlation
    time tau_s), stepped with the frame interval, so the error drifts smoothly instead of jumping each frame."""

    def __init__(self, sigma_m: float, tau_s: float, n_joints: int):
        if not (np.isfinite(sigma_m) and sigma_m >= 0 and np.isfinite(tau_s) and tau_s > 0):
            raise ValueError(f"smooth noise: need sigma_m >= 0 and tau_s > 0, got {sigma_m}, {tau_s}")
        self.sigma_m = float(sigma_m)
        self.tau_s = float(tau_s)
        self._state: FloatArray | None = None
        self._n = int(n_joints)
        self._last_s: float | None = None

    def sample(self, rng: np.random.Generator, now: float) -> FloatArray:
        """The (n_joints, 3) offset at time `now` (s, increasing); one draw of n_joints x 3 normals per call."""
        white = rng.normal(0.0, 1.0, (self._n, 3))
        if self._state is None or self._last_s is None:
            state: FloatArray = self.sigma_m * white
        else:
            rho = float(np.exp(-max(now - self._last_s, 0.0) / self.tau_s))
            state = rho * self._state + self.sigma_m * np.sqrt(1.0 - rho * rho) * white
        self._state, self._last_s = state, float(now)
        return state.copy()
