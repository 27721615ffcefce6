"""Detection on real photographs: the committed tag crops (tests/data/tag_crops, always run) and the AprilTag
library's three test photos (fetched by scripts/get_real_tag_photos; skipped when absent)."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

import cv2
import numpy as np
import pytest

from hrc_perception.detector import MODES, TagDetector
from hrc_perception.real_photos import ReferenceTag, data_dir, match, parse_reference, photos

CROPS = Path(__file__).resolve().parents[2] / "data" / "tag_crops"
# Expected corners are the library's own (unrefined) detections, checked by eye on the crops; both carry
# ~0.3 px of noise, so a corner within 1 px is the same corner and a wrong corner order is tens of px off.
CROP_CORNER_TOLERANCE_PX = 1.0
# A known miss (perception/README.md, "Real photographs"): a 29-41 px tag under a highlight whose outline the
# 19 px threshold window breaks. Strict: the test fails once it is found, so the list stays true.
KNOWN_MISSES = {"34139872896_tag02.png"}


def _camera(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return np.array([[float(w), 0.0, 0.5 * w - 0.5], [0.0, float(w), 0.5 * h - 0.5], [0.0, 0.0, 1.0]])


def _crops() -> list[dict]:
    return json.loads((CROPS / "expected.json").read_text(encoding="utf-8"))["tags"]


def _crop_params() -> list:
    return [pytest.param(c, id=c["image"], marks=pytest.mark.xfail(strict=True, reason="known miss"))
            if c["image"] in KNOWN_MISSES else pytest.param(c, id=c["image"]) for c in _crops()]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("crop", _crop_params())
def test_crop_tag_found_with_its_corners(crop: dict, mode: str) -> None:
    image = cv2.imread(str(CROPS / crop["image"]), cv2.IMREAD_COLOR)
    assert image is not None
    dets = TagDetector(mode, tag_size_m=0.1, track=False, all_duplicates=True).detect(image, _camera(image), encoding="bgr8")
    expected = np.array(crop["corners_px"])
    near = [d for d in dets if np.linalg.norm(d.corners_px.mean(axis=0) - expected.mean(axis=0)) < 5.0]
    assert len(near) == 1, f"{crop['image']}: {len(near)} detections at the tag, all: {[d.id for d in dets]}"
    assert near[0].id == crop["id"]
    err = np.linalg.norm(near[0].corners_px - expected, axis=1)
    assert err.max() < CROP_CORNER_TOLERANCE_PX, f"{crop['image']}: corner errors {err.round(2)} px"
    assert {d.id for d in dets} <= {0}   # every tag in these photos is id 0


def test_reference_lines_parsed_with_the_half_pixel_offset() -> None:
    (tag,) = parse_reference("0, (277.9247 327.4884), (250.3570 329.7265), (251.6721 357.3356), (279.4720 354.6839)\n")
    assert tag.id == 0
    np.testing.assert_allclose(tag.corners_px[0], [277.4247, 326.9884])
    np.testing.assert_allclose(tag.corners_px[3], [278.9720, 354.1839])
    with pytest.raises(ValueError, match="9 numbers"):
        parse_reference("0, (1 2), (3 4)\n")


def test_match_counts_found_wrong_and_extra() -> None:
    square = np.array([[0.0, 10.0], [10.0, 10.0], [10.0, 0.0], [0.0, 0.0]])
    ref = [ReferenceTag(0, square), ReferenceTag(0, square + 100.0), ReferenceTag(3, square + 200.0)]
    dets = [(0, square + 0.5), (0, square + 300.0), (4, square + 200.0)]
    m = match(dets, ref)
    assert (m.found, m.wrong_id, m.missed, m.extra) == (1, 1, [1], [1])
    assert m.corner_errors_px == pytest.approx([0.5 * np.sqrt(2.0)] * 4)


LIBRARY = photos("apriltag_test")


@pytest.mark.skipif(not LIBRARY, reason=f"AprilTag test photos not in {data_dir()}: run scripts/get_real_tag_photos")
@pytest.mark.parametrize("mode", MODES)
def test_library_photos_recall_ids_and_corners(mode: str) -> None:
    det = TagDetector(mode, tag_size_m=0.1, track=False, all_duplicates=True)
    found = total = 0
    errors: list[float] = []
    for shot in LIBRARY:
        image = cv2.imread(str(shot.path), cv2.IMREAD_GRAYSCALE)
        dets = det.detect(image, _camera(image))
        assert {d.id for d in dets} <= {0}, f"{shot.path.name}: a wrong id in {[d.id for d in dets]}"
        assert shot.reference is not None
        m = match([(d.id, d.corners_px) for d in dets], shot.reference)
        assert m.wrong_id == 0
        found += m.found
        total += len(shot.reference)
        errors += m.corner_errors_px
    assert total == 47
    assert found >= 44   # what the AprilTag library itself finds with edge refinement
    # The reference is the library's own unrefined corners; its edge-refined corners are 0.315 px from them
    # (ours 0.304: the steep but noisy edges keep the squared-derivative weights).
    assert statistics.median(errors) < 0.31
