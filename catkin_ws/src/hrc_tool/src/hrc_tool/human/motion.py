"""Human hand motion models: minimum-jerk reaches (Flash & Hogan 1985) and tracker noise."""

from __future__ import annotations

from dataclasses import dataclass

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
