"""AprilTag 36h11 images and textured quads, in one fixed tag-frame convention.

Tag frame (used by every module of this package, the renderer's ground truth and the detector):
- origin at the centre of the tag, on its face;
- x to the right and y up in the *official* AprilTag image (``tag36h11_00000.png`` ... as published
  by the AprilTag project, upright), z out of the printed face towards the viewer (right-handed);
- ``tag_size_m`` is the edge of the black square (8 cells of the 10-cell image); the white border
  (1 cell each side) is extra, so the printed tag is ``tag_size_m * 10 / 8`` wide.

Corner order (``TAG_CORNERS_TAG`` and every ``corners_px`` array): bottom-left, bottom-right,
top-right, top-left of the official image, i.e. counter-clockwise seen from the front, starting at
(-s/2, -s/2). This is the AprilTag library's own order, so its corners can be compared directly.

OpenCV's ``DICT_APRILTAG_36h11`` draws every marker rotated by 180 degrees against the official
image; ``official_tag_cells`` undoes that, so the textures here look like the official tags.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray

TAG_FAMILY = "tag36h11"
DATA_CELLS = 6
BLACK_CELLS = DATA_CELLS + 2
TOTAL_CELLS = BLACK_CELLS + 2
PRINTED_PER_TAG_SIZE = TOTAL_CELLS / BLACK_CELLS
"""Printed width (with the white border) divided by ``tag_size_m`` (the black square)."""

# OpenCV reports corners TL, TR, BR, BL of its own (180-degree rotated) marker image; these indices
# pick bottom-left, bottom-right, top-right, top-left of the official image out of them.
OPENCV_TO_TAG_CORNER_ORDER = (1, 0, 3, 2)


def tag_corners_tag(tag_size_m: float) -> FloatArray:
    """Black-square corners in the tag frame, (4, 3) metres, in this package's corner order."""
    h = 0.5 * tag_size_m
    return np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])


def aruco_dictionary() -> cv2.aruco.Dictionary:
    return cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)


def num_tags() -> int:
    return int(aruco_dictionary().bytesList.shape[0])


def official_tag_cells(tag_id: int) -> NDArray[np.uint8]:
    """The official 10x10-cell tag image (white border included), uint8 0 = black, 255 = white."""
    n = num_tags()
    if not 0 <= tag_id < n:
        raise ValueError(f"tag id {tag_id} outside {TAG_FAMILY} range 0..{n - 1}")
    opencv_cells = cv2.aruco.generateImageMarker(aruco_dictionary(), int(tag_id), BLACK_CELLS, borderBits=1)
    official = np.rot90(opencv_cells, 2)
    return np.pad(official, 1, constant_values=255).astype(np.uint8)


def tag_image(tag_id: int, px_per_cell: int = 16) -> NDArray[np.uint8]:
    """Official tag image scaled up with sharp cell edges, (10*px_per_cell, 10*px_per_cell) uint8."""
    if px_per_cell < 1:
        raise ValueError(f"px_per_cell must be >= 1, got {px_per_cell}")
    cells = official_tag_cells(tag_id)
    return np.kron(cells, np.ones((px_per_cell, px_per_cell), dtype=np.uint8))


def _tag_stem(tag_id: int) -> str:
    return f"{TAG_FAMILY}_{tag_id:05d}"


def write_tag_texture(tag_id: int, cache_dir: Path, px_per_cell: int = 16) -> Path:
    """Write (or reuse) the tag's PNG texture in ``cache_dir``; returns its path."""
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    path = cache_dir / f"{_tag_stem(tag_id)}_{px_per_cell}px.png"
    if not path.exists():
        if not cv2.imwrite(str(path), tag_image(tag_id, px_per_cell)):
            raise OSError(f"could not write tag texture {path}")
    return path


def write_tag_quad(tag_id: int, cache_dir: Path, px_per_cell: int = 16) -> tuple[Path, Path]:
    """Write (or reuse) a unit quad OBJ (+ MTL) textured with the tag; returns (obj path, png path).

    The quad spans [-0.5, 0.5]^2 in its x-y plane, faces +z, and its vertices carry explicit UVs so
    that quad x/y are the tag frame's x/y; scale it by ``tag_size_m * PRINTED_PER_TAG_SIZE``. One OBJ
    file name per tag id and texture size: pybullet's EGL renderer caches textures by OBJ file name.
    """
    cache_dir = Path(cache_dir)
    png = write_tag_texture(tag_id, cache_dir, px_per_cell)
    stem = png.stem
    obj = cache_dir / f"{stem}.obj"
    mtl = cache_dir / f"{stem}.mtl"
    if not obj.exists() or not mtl.exists():
        mtl.write_text(
            f"newmtl {stem}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd {png.name}\n", encoding="ascii"
        )
        # OBJ texture coordinates have v = 0 at the bottom row of the image.
        obj.write_text(
            f"mtllib {mtl.name}\n"
            "v -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\n"
            "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
            "vn 0 0 1\n"
            f"usemtl {stem}\n"
            "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n",
            encoding="ascii",
        )
    return obj, png
