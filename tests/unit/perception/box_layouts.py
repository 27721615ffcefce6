"""Test fixtures: rows and random sets of tagged boxes for the test renderer (hrc_tool.sim.render)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hrc_tool.sim.render import BoxSpec


def row_of_boxes(n: int = 4, spacing_m: float = 0.15, tag_size_m: float = 0.03, first_tag_id: int = 0,
                 size_xyz_m: tuple[float, float, float] = (0.04, 0.3, 0.07), y_m: float = 0.0) -> list[BoxSpec]:
    """``n`` boxes side by side along world x, centred on x = 0, each with a tag on top."""
    x0 = -spacing_m * (n - 1) / 2.0
    return [
        BoxSpec(center_xyz_m=(x0 + i * spacing_m, y_m, size_xyz_m[2] / 2.0), size_xyz_m=size_xyz_m,
                tag_id=first_tag_id + i, tag_size_m=tag_size_m)
        for i in range(n)
    ]


def random_boxes(rng: np.random.Generator, n: int = 6, tag_size_m: float = 0.03,
                 size_xyz_m: tuple[float, float, float] = (0.04, 0.3, 0.07), extent_m: float = 0.35,
                 min_gap_m: float = 0.1, tag_ids: Sequence[int] | None = None) -> list[BoxSpec]:
    """``n`` boxes at random non-overlapping (by ``min_gap_m`` between centres) positions and yaws."""
    ids = list(tag_ids) if tag_ids is not None else [int(i) for i in rng.choice(587, size=n, replace=False)]
    centres: list[np.ndarray] = []
    for _ in range(10000):
        if len(centres) == n:
            break
        c = rng.uniform(-extent_m, extent_m, size=2)
        if all(np.linalg.norm(c - o) >= min_gap_m for o in centres):
            centres.append(c)
    else:
        raise ValueError("could not place the boxes; enlarge extent_m or lower min_gap_m")
    if len(centres) < n:
        raise ValueError("could not place the boxes; enlarge extent_m or lower min_gap_m")
    return [
        BoxSpec(center_xyz_m=(float(c[0]), float(c[1]), size_xyz_m[2] / 2.0), size_xyz_m=size_xyz_m,
                yaw_rad=float(rng.uniform(-math.pi, math.pi)), tag_id=ids[i], tag_size_m=tag_size_m)
        for i, c in enumerate(centres)
    ]
