"""Skeleton frames and sessions: file round trips, bad files, closest hand, playback timing."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrc_common.errors import InputError
from hrc_common.geometry import camera_looking_at, check_transform, transform_points
from hrc_tool.human.playback import PlaybackSchedule, frames_due
from hrc_tool.human.session_file import SessionFileError, SkeletonSession
from hrc_tool.human.skeleton import (
    INFERRED,
    JOINT_INDEX,
    JOINT_NAMES,
    LEFT_HAND,
    N_JOINTS,
    NOT_TRACKED,
    RIGHT_HAND,
    TRACKED,
    SkeletonFrame,
    closest_hand,
    frame_problems,
    select_closest_hand,
)


def make_session(n: int = 40, seed: int = 0, t0: float = 10.0) -> SkeletonSession:
    rng = np.random.default_rng(seed)
    times = t0 + np.arange(n) / 30.0 + rng.uniform(0, 1e-3, n)
    positions = rng.normal(0.0, 0.5, (n, N_JOINTS, 3))
    tracking = np.full((n, N_JOINTS), TRACKED, dtype=np.int8)
    if n > 7:
        tracking[3, LEFT_HAND] = INFERRED
        tracking[5, :] = NOT_TRACKED
        positions[5] = np.nan
        positions[7, RIGHT_HAND] = np.nan
    return SkeletonSession(times, positions, tracking, "kinect_depth_optical_frame", {"seed": seed, "note": "x"})


def test_landmarks_are_the_fifteen_openni_joints() -> None:
    assert len(JOINT_NAMES) == N_JOINTS == 15
    assert len(set(JOINT_NAMES)) == 15
    assert all(re.fullmatch(r"[a-z]+(_[a-z]+)?", name) for name in JOINT_NAMES)
    for side in ("left", "right"):
        for part in ("shoulder", "elbow", "hand", "hip", "knee", "foot"):
            assert f"{side}_{part}" in JOINT_INDEX
    assert {"head", "neck", "torso"} <= set(JOINT_NAMES)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_round_trip_is_exact(tmp_path: Path, suffix: str) -> None:
    session = make_session()
    path = session.save(tmp_path / f"session{suffix}")
    loaded = SkeletonSession.load(path)
    assert loaded == session
    assert loaded.times_s.tobytes() == session.times_s.tobytes()  # timing bit-identical
    assert loaded.frame_id == "kinect_depth_optical_frame"
    assert loaded.metadata == {"seed": 0, "note": "x"}
    assert not (tmp_path / f"session{suffix}.part").exists()


def test_npz_and_csv_hold_the_same_session(tmp_path: Path) -> None:
    session = make_session(seed=4)
    from_npz = SkeletonSession.load_npz(session.save_npz(tmp_path / "a.npz"))
    from_csv = SkeletonSession.load_csv(from_npz.save_csv(tmp_path / "b.csv"))
    assert from_csv == session


def test_csv_is_documented_layout(tmp_path: Path) -> None:
    path = make_session(n=3).save_csv(tmp_path / "s.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "# hrc_tool.skeleton_session"
    assert lines[1] == "# format_version: 1"
    assert lines[2] == "# frame_id: kinect_depth_optical_frame"
    assert lines[3] == "# frames: 3"
    header = lines[5].split(",")
    assert header[:5] == ["time_s", "head_x", "head_y", "head_z", "head_state"]
    assert len(header) == 1 + 4 * 15 and len(lines) == 6 + 3


@pytest.mark.parametrize("keep_fraction", [0.0, 0.1, 0.5, 0.9, 0.99])
def test_truncated_npz_raises_session_file_error(tmp_path: Path, keep_fraction: float) -> None:
    path = make_session(n=200).save_npz(tmp_path / "s.npz")
    data = path.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: int(len(data) * keep_fraction)])
    with pytest.raises(SessionFileError, match=re.escape(str(cut))):
        SkeletonSession.load_npz(cut)


def test_corrupt_npz_bytes_raise(tmp_path: Path) -> None:
    path = make_session(n=200).save_npz(tmp_path / "s.npz")
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = bytes(64)
    path.write_bytes(bytes(data))
    with pytest.raises(SessionFileError, match="corrupt or truncated"):
        SkeletonSession.load_npz(path)
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    with pytest.raises(SessionFileError, match=r"garbage.npz: cannot read NPZ session \(corrupt or truncated\?\)"):
        SkeletonSession.load(garbage)


def test_missing_file_raises(tmp_path: Path) -> None:
    with pytest.raises(SessionFileError, match=re.escape("missing.npz")):
        SkeletonSession.load(tmp_path / "missing.npz")
    with pytest.raises(SessionFileError, match=re.escape("missing.csv")):
        SkeletonSession.load(tmp_path / "missing.csv")


def _npz_fields(session: SkeletonSession) -> dict[str, np.ndarray]:
    return {
        "format": np.array("hrc_tool.skeleton_session"),
        "format_version": np.array(1),
        "frame_id": np.array(session.frame_id),
        "joint_names": np.array(JOINT_NAMES),
        "times_s": session.times_s,
        "positions_m": session.positions_m,
        "tracking": session.tracking,
        "metadata_json": np.array("{}"),
    }


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"times_s": np.arange(41) / 30.0}, "positions_m has shape"),
        ({"tracking": np.full((39, N_JOINTS), 2, dtype=np.int8)}, "tracking has shape"),
        ({"times_s": np.r_[np.arange(20), np.arange(20)] / 30.0}, "strictly increase"),
        ({"times_s": np.r_[np.nan, np.arange(1, 40) / 30.0]}, "NaN"),
        ({"tracking": np.full((40, N_JOINTS), 7, dtype=np.int8)}, "unknown tracking state"),
        ({"format_version": np.array(2)}, "format_version 2 is not supported"),
        ({"format": np.array("something_else")}, "format is"),
        ({"joint_names": np.array(JOINT_NAMES[::-1])}, "joint_names"),
        ({"metadata_json": np.array("[1, 2]")}, "metadata_json"),
    ],
)
def test_inconsistent_npz_is_rejected(tmp_path: Path, change: dict[str, np.ndarray], message: str) -> None:
    fields = _npz_fields(make_session()) | change
    path = tmp_path / "bad.npz"
    np.savez(path, **fields)
    with pytest.raises(SessionFileError, match=message):
        SkeletonSession.load_npz(path)


def test_npz_without_session_keys_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3))
    with pytest.raises(SessionFileError, match="missing key"):
        SkeletonSession.load_npz(path)


def test_truncated_csv_raises(tmp_path: Path) -> None:
    path = make_session(n=30).save_csv(tmp_path / "s.csv")
    text = path.read_text()
    mid_row = tmp_path / "mid_row.csv"
    mid_row.write_text(text[: len(text) - 200])
    with pytest.raises(SessionFileError, match=r"line \d+: expected 61 fields.*truncated"):
        SkeletonSession.load_csv(mid_row)
    whole_rows = tmp_path / "whole_rows.csv"
    whole_rows.write_text("\n".join(text.splitlines()[:-5]) + "\n")
    with pytest.raises(SessionFileError, match="header says 30 frames, found 25"):
        SkeletonSession.load_csv(whole_rows)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(SessionFileError, match="not a skeleton session CSV"):
        SkeletonSession.load_csv(empty)


def test_csv_with_bad_values_raises(tmp_path: Path) -> None:
    path = make_session(n=10).save_csv(tmp_path / "s.csv")
    lines = path.read_text().splitlines()
    fields = lines[9].split(",")
    fields[2] = "abc"
    lines[9] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(SessionFileError, match="line 10"):
        SkeletonSession.load_csv(path)
    lines = make_session(n=10).save_csv(tmp_path / "t.csv").read_text().splitlines()
    row = lines[9].split(",")
    row[0] = lines[8].split(",")[0]  # frame 3 at the time of frame 2
    lines[9] = ",".join(row)
    (tmp_path / "t.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(SessionFileError, match="strictly increase"):
        SkeletonSession.load_csv(tmp_path / "t.csv")


def test_constructor_validates() -> None:
    good = make_session()
    with pytest.raises(InputError, match="positions_m has shape"):
        SkeletonSession(good.times_s, good.positions_m[:, :14], good.tracking)
    with pytest.raises(InputError, match="non-empty"):
        SkeletonSession(np.zeros(0), np.zeros((0, 15, 3)), np.zeros((0, 15), dtype=np.int8))
    with pytest.raises(InputError, match="integers"):
        SkeletonSession(good.times_s, good.positions_m, good.tracking.astype(float))
    with pytest.raises(InputError, match="JSON"):
        SkeletonSession(good.times_s, good.positions_m, good.tracking, metadata={"x": object()})
    assert not good.times_s.flags.writeable and not good.positions_m.flags.writeable


def test_frames_with_missing_joints_are_kept_and_flagged() -> None:
    session = make_session()
    assert len(session) == 40
    complete = session.complete_frames()
    assert not complete[5] and not complete[7]
    assert complete[3]  # inferred counts by default
    assert not session.complete_frames(min_state=TRACKED)[3]
    assert frame_problems(session.frame(5)) == ("no joint tracked (body lost)",)
    assert frame_problems(session.frame(7)) == ("NaN/inf position: right_hand",)
    assert frame_problems(session.frame(3), min_state=TRACKED) == ("not tracked: left_hand",)
    assert frame_problems(session.frame(0)) == ()


# --- closest hand ----------------------------------------------------------------------------

# Tracker frame turned 90 deg about z and moved to (1, 2, 0.5): x_b = 1 - y_t, y_b = 2 + x_t, z_b = z_t + 0.5.
T_BASE_TRACKER = np.array([[0.0, -1.0, 0.0, 1.0], [1.0, 0.0, 0.0, 2.0], [0.0, 0.0, 1.0, 0.5], [0.0, 0.0, 0.0, 1.0]])


def hands_frame(left_t: list[float], right_t: list[float], left_state: int = TRACKED, right_state: int = TRACKED
                ) -> SkeletonFrame:
    positions = np.zeros((N_JOINTS, 3))
    positions[LEFT_HAND] = left_t
    positions[RIGHT_HAND] = right_t
    tracking = np.full(N_JOINTS, TRACKED)
    tracking[LEFT_HAND] = left_state
    tracking[RIGHT_HAND] = right_state
    return SkeletonFrame(0.0, positions, tracking)


def test_closest_hand_hand_computed() -> None:
    # left (-1.5, 0.5, 0) -> base (0.5, 0.5, 0.5), |.| = 0.866; right (-2, -0.5, 0.2) -> (1.5, 0, 0.7), 1.655.
    frame = hands_frame([-1.5, 0.5, 0.0], [-2.0, -0.5, 0.2])
    np.testing.assert_allclose(closest_hand(frame, T_BASE_TRACKER), [0.5, 0.5, 0.5], atol=1e-12)
    choice = select_closest_hand(frame, T_BASE_TRACKER)
    assert choice is not None and choice.side == "left"
    assert choice.distance_m == pytest.approx(np.sqrt(0.75))
    # Seen from (2, 0, 1): left is sqrt(2.75) = 1.658 away, right sqrt(0.34) = 0.583.
    np.testing.assert_allclose(closest_hand(frame, T_BASE_TRACKER, robot_xyz=(2.0, 0.0, 1.0)), [1.5, 0.0, 0.7])


def test_closest_hand_skips_unusable_hands() -> None:
    left, right = [-1.5, 0.5, 0.0], [-2.0, -0.5, 0.2]
    np.testing.assert_allclose(closest_hand(hands_frame([np.nan, 0, 0], right), T_BASE_TRACKER), [1.5, 0.0, 0.7])
    np.testing.assert_allclose(closest_hand(hands_frame(left, right, left_state=NOT_TRACKED), T_BASE_TRACKER),
                               [1.5, 0.0, 0.7])
    inferred = hands_frame(left, right, left_state=INFERRED)
    np.testing.assert_allclose(closest_hand(inferred, T_BASE_TRACKER), [0.5, 0.5, 0.5])
    np.testing.assert_allclose(closest_hand(inferred, T_BASE_TRACKER, min_state=TRACKED), [1.5, 0.0, 0.7])
    assert closest_hand(hands_frame([np.nan] * 3, [0.0, np.inf, 0.0]), T_BASE_TRACKER) is None
    assert closest_hand(hands_frame(left, right, NOT_TRACKED, NOT_TRACKED), T_BASE_TRACKER) is None
    lost = SkeletonFrame(1.0, np.full((N_JOINTS, 3), np.nan), np.zeros(N_JOINTS))
    assert closest_hand(lost, T_BASE_TRACKER) is None


def test_transform_validation_and_camera_helper() -> None:
    with pytest.raises(InputError, match="4x4"):
        check_transform("T", np.eye(3))
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(InputError, match="rotation"):
        check_transform("T", bad)
    T = camera_looking_at([2.0, 0.0, 1.0], [0.5, 0.0, 0.0])
    check_transform("T", T)
    target_in_camera = transform_points(np.linalg.inv(T), [0.5, 0.0, 0.0])
    np.testing.assert_allclose(target_in_camera[:2], [0.0, 0.0], atol=1e-12)  # on the optical axis
    assert target_in_camera[2] == pytest.approx(np.hypot(1.5, 1.0))


# --- playback ----------------------------------------------------------------------------------


def test_playback_schedule_timing() -> None:
    session = make_session(n=10)
    offsets = session.times_s - session.times_s[0]
    schedule = PlaybackSchedule(session, start_time_s=100.0)
    assert schedule.next_due_s == 100.0
    assert schedule.due(99.99).tolist() == []
    assert schedule.due(100.0).tolist() == [0]
    assert schedule.due(100.0).tolist() == []
    assert schedule.next_due_s == pytest.approx(100.0 + offsets[1])
    assert schedule.due(100.0 + offsets[3]).tolist() == [1, 2, 3]
    frames = schedule.due_frames(1000.0)
    assert [f.time_s for f in frames] == pytest.approx((100.0 + offsets[4:]).tolist())
    np.testing.assert_array_equal(frames[0].positions_m, session.positions_m[4])
    assert schedule.finished and schedule.next_due_s is None
    # A restarted sim clock re-seeks: frames after the new `now` are due again.
    assert schedule.due(100.0 + offsets[5]).tolist() == []
    assert schedule.due(1000.0).tolist() == [6, 7, 8, 9]
    assert frames_due(session, 100.0, None, 100.0 + offsets[3]).tolist() == [0, 1, 2, 3]
    assert frames_due(session, 100.0, 100.0 + offsets[1], 100.0 + offsets[3]).tolist() == [2, 3]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.001, 0.2), min_size=1, max_size=80), st.floats(-50.0, 50.0))
def test_playback_emits_each_frame_once_never_early(ticks: list[float], start: float) -> None:
    session = make_session(n=30)
    schedule = PlaybackSchedule(session, start)
    seen: list[int] = []
    now = start - 0.05
    for dt in ticks:
        now += dt
        due = schedule.due(now)
        assert np.all(schedule.scheduled_s[due] <= now + 1e-9)
        seen.extend(due.tolist())
    seen.extend(schedule.due(now + 10.0).tolist())
    assert seen == list(range(30))


def test_playback_of_loaded_session_reproduces_content_and_timing(tmp_path: Path) -> None:
    session = make_session(n=60, seed=2)
    loaded = SkeletonSession.load(session.save(tmp_path / "s.npz"))
    start = 5.0
    schedule = PlaybackSchedule(loaded, start)
    played: list[SkeletonFrame] = []
    for k in range(200):
        played.extend(schedule.due_frames(start + k * 0.01))
    assert len(played) == len(session)
    for frame, original in zip(played, session.frames(), strict=True):
        assert frame.time_s - start == pytest.approx(original.time_s - session.times_s[0], abs=1e-9)
        assert SkeletonFrame(original.time_s, frame.positions_m, frame.tracking) == original


def test_frame_validation() -> None:
    with pytest.raises(InputError, match="expected positions"):
        SkeletonFrame(0.0, np.zeros((14, 3)), np.zeros(14))
    with pytest.raises(InputError, match="unknown tracking state"):
        SkeletonFrame(0.0, np.zeros((15, 3)), np.full(15, 3))
    with pytest.raises(InputError, match="not finite"):
        SkeletonFrame(np.nan, np.zeros((15, 3)), np.zeros(15))


def test_npz_is_a_plain_zip_of_npy(tmp_path: Path) -> None:
    path = make_session(n=5).save_npz(tmp_path / "s.npz")
    with zipfile.ZipFile(path) as zf:
        names = sorted(zf.namelist())
    assert names == sorted(f"{k}.npy" for k in _npz_fields(make_session(n=5)))


def test_every_project_error_has_one_root() -> None:
    """One hierarchy: a caller can catch HrcError for anything the project raises on purpose, and a bad
    configuration file (scene, extrinsics, camera info) is not an InputError, which nodes catch per message."""
    from hrc_calibration.extrinsics import ExtrinsicsError
    from hrc_calibration.handeye import CalibrationError
    from hrc_calibration.intrinsics import IntrinsicsError
    from hrc_calibration.tracker import TrackerCalibrationError
    from hrc_common.errors import HrcError, InputError
    from hrc_common.scene import SceneError
    from hrc_perception.errors import PerceptionInputError
    from hrc_tool.experiment.bag_io import BagError
    from hrc_tool.experiment.faults import FaultConfigError
    from hrc_tool.human.session_file import SessionFileError

    for cls in (InputError, SceneError, ExtrinsicsError, PerceptionInputError, CalibrationError, IntrinsicsError,
                TrackerCalibrationError, SessionFileError, BagError, FaultConfigError):
        assert issubclass(cls, HrcError), cls
    for cls in (SceneError, ExtrinsicsError, PerceptionInputError, BagError, FaultConfigError):
        assert not issubclass(cls, InputError), cls


def test_session_file_unknown_suffix_is_one_error_on_save_and_load(tmp_path) -> None:
    import numpy as np

    from hrc_tool.human.session_file import SessionFileError, SkeletonSession
    from hrc_tool.human.skeleton import N_JOINTS

    session = SkeletonSession(np.array([0.0]), np.zeros((1, N_JOINTS, 3)), np.full((1, N_JOINTS), 2))
    with pytest.raises(SessionFileError, match="unknown session file suffix"):
        session.save(tmp_path / "s.txt")
    with pytest.raises(SessionFileError, match="unknown session file suffix"):
        SkeletonSession.load(tmp_path / "s.txt")
