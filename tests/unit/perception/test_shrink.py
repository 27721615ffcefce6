"""camera_throttle's shrink (hrc_perception.image.shrink): the recorded small camera image and the intrinsics
that go with it (a point projects onto the pixel that averages the full-size pixels it was seen on)."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_perception.image import shrink

K = np.array([[900.0, 0.0, 641.3], [0.0, 905.0, 359.7], [0.0, 0.0, 1.0]])
P = np.hstack([K, np.array([[-45.0], [0.0], [0.0]])])   # a Tx, as a stereo right camera's


def test_a_4x4_block_becomes_one_pixel_of_its_mean_and_the_sizes_shrink_by_the_scale() -> None:
    rng = np.random.default_rng(3)
    full = rng.integers(0, 256, size=(720, 1280, 3), dtype=np.uint8)
    small, _, _ = shrink(full, K, P, 0.25)
    assert small.shape == (180, 320, 3) and small.dtype == np.uint8
    block = full[40:44, 100:104].reshape(-1, 3).astype(float).mean(axis=0)   # small pixel (row 10, col 25)
    assert np.all(np.abs(small[10, 25].astype(float) - block) <= 0.5 + 1e-9)


def test_a_point_projects_onto_the_small_pixel_that_holds_it() -> None:
    """A 3D point seen at full-size pixel centre (4a + 1.5, 4b + 1.5), the middle of block (a, b), must land
    on small pixel (a, b) exactly; scaling cx, cy by the scale alone puts it 0.375 px off."""
    _, K2, P2 = shrink(np.zeros((720, 1280), dtype=np.uint8), K, P, 0.25)
    assert P2 is not None
    a, b = 57, 131
    u, v = 4 * a + 1.5, 4 * b + 1.5
    z = 1.7
    point = np.array([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z])
    uvw = K2 @ point
    assert uvw[:2] / uvw[2] == pytest.approx([a, b], abs=1e-9)
    assert K2[0, 0] == pytest.approx(225.0) and K2[1, 1] == pytest.approx(226.25)
    assert np.allclose(P2[:, :3], K2) and P2[0, 3] == pytest.approx(-45.0 * 0.25) and P2[2, 3] == 0.0


def test_a_scale_outside_0_1_is_refused() -> None:
    with pytest.raises(ValueError, match=r"scale must be in \(0, 1\], got 1.5"):
        shrink(np.zeros((4, 4), dtype=np.uint8), K, None, 1.5)
