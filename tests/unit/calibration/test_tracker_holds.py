"""Holds found in the two streams of a tracker calibration (hrc_calibration.tracker_holds) on a hand-made
time series with known holds, moves between them, an untracked stretch, a too-short stop, a stop without hand
samples; HOLDS.yaml written and read back; the parameters checked."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_calibration import tracker as tr
from hrc_calibration import tracker_holds as th

# EE at 100 Hz from 0 to 23 s: a 1 s linear move before every stop, stops at these (start, end, position).
STOPS = [(1.0, 4.0, [0.40, -0.20, 0.10]),     # A: hand tracked throughout                    -> kept
         (5.0, 8.0, [0.60, -0.10, 0.20]),     # B: 0.5 s untracked inside (5 of 22 samples)   -> kept
         (9.0, 12.0, [0.50, 0.20, 0.30]),     # C: untracked 9.3-11.5 s (19 of 22 samples)    -> untracked
         (13.0, 14.2, [0.40, 0.30, 0.15]),    # D: still 1.1 s < 1.5 s                        -> too short
         (15.0, 18.0, [0.55, 0.00, 0.35]),    # E: no hand messages 14.9-18.1 s (stream lost) -> too few samples
         (19.0, 22.0, [0.65, 0.25, 0.25])]    # F: hand tracked                               -> kept
START, END = [0.30, -0.30, 0.05], [0.50, 0.00, 0.40]


def ee_stream() -> tuple[np.ndarray, np.ndarray]:
    t = np.round(np.arange(0, 2301) * 0.01, 6)
    knots_t, knots_p = [0.0], [START]
    for t0, t1, p in STOPS:
        knots_t += [t0, t1]
        knots_p += [p, p]
    knots_t.append(23.0)
    knots_p.append(END)
    kp = np.asarray(knots_p)
    return t, np.stack([np.interp(t, knots_t, kp[:, k]) for k in range(3)], axis=1)


def hand_at(p_base: np.ndarray) -> np.ndarray:
    """The tracker sees the base point p at R p + t (any rigid map will do here)."""
    R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    return p_base @ R.T + [0.1, 0.4, 1.6]


def hand_stream(t_ee: np.ndarray, p_ee: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """10 Hz, at x.x25 s (never on an interval edge), the hand at the EE throughout (tracker frame)."""
    t = np.round(0.025 + 0.1 * np.arange(230), 6)
    p = hand_at(np.stack([np.interp(t, t_ee, p_ee[:, k]) for k in range(3)], axis=1))
    p[(t >= 6.0) & (t < 6.5)] = np.nan
    p[(t >= 9.3) & (t < 11.5)] = np.nan
    keep = ~((t > 14.9) & (t < 18.1))
    return t[keep], p[keep]


def test_holds_in_a_hand_made_series():
    te, pe = ee_stream()
    t, p = hand_stream(te, pe)
    seg = th.segment_holds(te, pe, t, p)
    assert (seg.still_intervals, len(seg.holds), seg.too_short, seg.too_few_samples, seg.untracked) == (6, 3, 1, 1, 1)
    assert seg.rejected == 3
    assert "3 holds kept of 6 still intervals; rejected: 1 still < 1.5 s, 1 with < 15 hand samples, 1 with the hand " \
           "tracked in < 50% of the samples" == seg.summary()
    # Still from T + 0.05 s (the 0.1 s speed window clears the move) to T' - 0.05 s; trimmed by 0.5 s / 0.2 s:
    # hand samples T + 0.625 ... T' - 0.275 at 10 Hz = 22 per 3 s stop.
    for hold, (t0, t1, pos) in zip(seg.holds, [STOPS[0], STOPS[1], STOPS[5]], strict=True):
        assert hold.start_s == pytest.approx(t0 + 0.55, abs=0.011) and hold.end_s == pytest.approx(t1 - 0.25, abs=0.011)
        np.testing.assert_allclose(hold.ee_m, pos, atol=1e-12)
        assert hold.hand_tracker_m.shape == (22, 3)
    ok = [int(np.all(np.isfinite(h.hand_tracker_m), axis=1).sum()) for h in seg.holds]
    assert ok == [22, 17, 22]
    np.testing.assert_allclose(tr.hold_position(seg.holds[1].hand_tracker_m), hand_at(np.asarray(STOPS[1][2])), atol=1e-12)
    # the existing solver runs on the holds unchanged (3 holds, not on a line): the rigid map recovered
    r = tr.register([h.ee_m for h in seg.holds], [tr.hold_position(h.hand_tracker_m) for h in seg.holds])
    assert r.rms_mm < 1e-6


def test_parameters_change_what_is_kept():
    te, pe = ee_stream()
    t, p = hand_stream(te, pe)
    seg = th.segment_holds(te, pe, t, p, th.HoldParams(min_still_s=1.0, trim_start_s=0.3, min_hand_samples=5))
    # D (still 13.05-14.15 s) now long enough: trimmed to 13.35-13.95 s, 6 samples (13.425 ... 13.925)
    assert (len(seg.holds), seg.too_short, seg.too_few_samples, seg.untracked) == (4, 0, 1, 1)
    assert seg.holds[2].hand_tracker_m.shape == (6, 3)
    seg = th.segment_holds(te, pe, t, p, th.HoldParams(still_speed_mps=0.5))   # the 0.2-0.4 m/s moves look still
    assert seg.still_intervals < 6


def test_holds_yaml_round_trip(tmp_path):
    te, pe = ee_stream()
    t, p = hand_stream(te, pe)
    seg = th.segment_holds(te, pe, t, p)
    path = th.save_holds(seg.holds, tmp_path / "holds.yaml", comment="test\nholds")
    text = path.read_text()
    assert text.startswith("# test\n# holds\n") and "null" in text
    ee, hand = th.load_holds(path)
    assert len(ee) == 3
    for h, e, k in zip(seg.holds, ee, hand, strict=True):
        np.testing.assert_allclose(e, h.ee_m, atol=1e-6)
        np.testing.assert_allclose(k, h.hand_tracker_m, atol=1e-6)    # NaN rows compare equal


def test_no_hold_and_too_few_holds_say_what_to_do():
    te = np.arange(0, 500) * 0.01
    pe = np.stack([0.3 + 0.1 * te, np.zeros_like(te), np.zeros_like(te)], axis=1)   # always moving at 0.1 m/s
    seg = th.segment_holds(te, pe, te[::3], np.zeros((len(te[::3]), 3)))
    with pytest.raises(tr.TrackerCalibrationError, match=r"no hold found: the EE was never still \(speed < 5 mm/s\)"):
        seg.require()
    te2, pe2 = ee_stream()
    t, p = hand_stream(te2, pe2)
    with pytest.raises(tr.TrackerCalibrationError, match=r"only 3 usable holds, need at least 4 \(3 holds kept of 6"):
        th.segment_holds(te2, pe2, t, p).require(4)


def test_an_ee_stream_gap_ends_a_still_interval():
    te, pe = ee_stream()
    gap = (te > 2.0) & (te < 2.5)                    # 0.5 s without EE samples in the middle of A
    t, p = hand_stream(te, pe)
    seg = th.segment_holds(te[~gap], pe[~gap], t, p)
    # A split in two too-short intervals (1.05-1.99 s, 2.5-3.95 s), D too short as before; B and F kept
    assert (seg.still_intervals, seg.too_short, len(seg.holds)) == (7, 3, 2)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"still_speed_mps": 0.0}, r"still_speed_mps must be > 0"),
    ({"trim_start_s": -0.1}, r"trim_start_s must be >= 0"),
    ({"trim_start_s": 1.0, "trim_end_s": 0.5}, r"must be below min_still_s \(1.5 s\)"),
    ({"min_hand_samples": 0}, r"min_hand_samples must be >= 1"),
])
def test_bad_parameters(kwargs, message):
    with pytest.raises(tr.TrackerCalibrationError, match=message):
        th.HoldParams(**kwargs)


def test_bad_series():
    with pytest.raises(tr.TrackerCalibrationError, match=r"hand positions: expected 4 positions of 3 numbers"):
        th.segment_holds([0, 1], np.zeros((2, 3)), [0, 1, 2, 3], np.zeros((4, 2)))
    with pytest.raises(tr.TrackerCalibrationError, match=r"EE positions: times contain NaN"):
        th.segment_holds([0, np.nan], np.zeros((2, 3)), [0], np.zeros((1, 3)))
