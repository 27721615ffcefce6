"""Body-tracker skeletons: 15 landmarks per frame, recorded sessions, closest hand, playback timing.

Frames
------
A frame holds the 15 landmarks of `JOINT_NAMES` (the OpenNI/NiTE set the paper used, REP 155-like
snake_case names) in the tracker (camera) frame, metres, and one tracking state per joint:
`NOT_TRACKED` 0, `INFERRED` 1 (the tracker guessed it), `TRACKED` 2 (Kinect v2 SDK semantics).
A joint is *usable* when its state is at least the caller's `min_state` and its position is finite.
Frames with unusable joints are kept (they carry the timing) but flagged: `frame_problems` says
what is wrong, `closest_hand` returns None when neither hand is usable.

Session files, format version 1
-------------------------------
NPZ (`numpy.savez_compressed`, loaded with `allow_pickle=False`):

====================  ===============  =====================================================
key                   dtype, shape     content
====================  ===============  =====================================================
``format``            str, ()          ``"hrc_tool.skeleton_session"``
``format_version``    int64, ()        1
``frame_id``          str, ()          tracker frame the positions are expressed in
``joint_names``       str, (15,)       must equal `JOINT_NAMES`, in this order
``times_s``           float64, (n,)    delivery time of each frame, s, strictly increasing
``positions_m``       float64, (n,15,3)  joint positions in ``frame_id``, m; NaN = no position
``tracking``          int8, (n,15)     tracking state per joint: 0, 1 or 2
``metadata_json``     str, ()          JSON object (seed, source, ...); "{}" when empty
====================  ===============  =====================================================

CSV (UTF-8): comment lines, one header row, then one row per frame::

    # hrc_tool.skeleton_session
    # format_version: 1
    # frame_id: tracker
    # frames: 1234
    # metadata: {"seed": 3}
    time_s,head_x,head_y,head_z,head_state,neck_x,...,right_foot_state
    12.0,0.013,-0.41,1.52,2,...

Floats are written with Python's shortest round-trip repr ("nan" for a missing position), so a
CSV round trip is bit-exact. The ``frames`` line lets a reader detect a file cut at a row boundary.

Times are the times at which the tracker *delivered* each frame (what playback stamps and
publishes at); tracker latency is already inside them, the body pose shown is that much older.
"""

from __future__ import annotations

import csv
import io
import json
import os
import zipfile
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_tool.errors import InputError
from hrc_tool.geometry import FloatArray

JOINT_NAMES: tuple[str, ...] = (
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
)
N_JOINTS = len(JOINT_NAMES)
JOINT_INDEX: Mapping[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}
LEFT_HAND = JOINT_INDEX["left_hand"]
RIGHT_HAND = JOINT_INDEX["right_hand"]
HAND_JOINTS: Mapping[str, int] = {"left": LEFT_HAND, "right": RIGHT_HAND}

NOT_TRACKED = 0
INFERRED = 1
TRACKED = 2
TRACKING_STATES = (NOT_TRACKED, INFERRED, TRACKED)

SESSION_FORMAT = "hrc_tool.skeleton_session"
SESSION_FORMAT_VERSION = 1
DEFAULT_FRAME_ID = "tracker"
TRACKER_RATE_HZ = 30.0

_CSV_COLUMNS: tuple[str, ...] = (
    "time_s",
    *(f"{name}_{suffix}" for name in JOINT_NAMES for suffix in ("x", "y", "z", "state")),
)
_NPZ_KEYS = (
    "format", "format_version", "frame_id", "joint_names", "times_s", "positions_m", "tracking", "metadata_json"
)


class SessionFileError(InputError):
    """A skeleton session file that cannot be used: unreadable, truncated, or inconsistent.

    The message starts with the file path and names the fault.
    """


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _check_arrays(times_s: np.ndarray, positions_m: np.ndarray, tracking: np.ndarray) -> None:
    if times_s.ndim != 1 or times_s.size == 0:
        raise InputError(f"skeleton session: times_s must be a non-empty 1-D array, got shape {times_s.shape}")
    n = times_s.size
    if positions_m.shape != (n, N_JOINTS, 3):
        raise InputError(f"skeleton session: positions_m has shape {positions_m.shape}, expected {(n, N_JOINTS, 3)}")
    if tracking.shape != (n, N_JOINTS):
        raise InputError(f"skeleton session: tracking has shape {tracking.shape}, expected {(n, N_JOINTS)}")
    if not np.all(np.isfinite(times_s)):
        first = int(np.argmin(np.isfinite(times_s)))
        raise InputError(f"skeleton session: times_s contains NaN/inf (first at frame {first})")
    steps = np.diff(times_s)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise InputError(
            f"skeleton session: times must strictly increase; frame {i + 1} at {times_s[i + 1]!r} s "
            f"follows frame {i} at {times_s[i]!r} s"
        )
    if not np.all(np.isin(tracking, TRACKING_STATES)):
        bad = sorted({int(v) for v in np.unique(tracking) if v not in TRACKING_STATES})
        raise InputError(f"skeleton session: unknown tracking state(s) {bad}; valid are 0, 1, 2")


def _check_metadata(metadata: Mapping[str, Any]) -> dict[str, Any]:
    try:
        return dict(json.loads(json.dumps(dict(metadata), allow_nan=False)))
    except (TypeError, ValueError) as exc:
        raise InputError(f"skeleton session: metadata must be JSON-serialisable: {exc}") from exc


@dataclass(frozen=True, eq=False)
class SkeletonFrame:
    """One tracker frame: positions (15, 3) in the tracker frame, m; tracking (15,) states; time, s."""

    time_s: float
    positions_m: FloatArray
    tracking: NDArray[np.int8]

    def __post_init__(self) -> None:
        pos = _readonly(np.array(self.positions_m, dtype=np.float64))
        state = _readonly(np.array(self.tracking, dtype=np.int8))
        if pos.shape != (N_JOINTS, 3) or state.shape != (N_JOINTS,):
            raise InputError(f"skeleton frame: expected positions {(N_JOINTS, 3)} and tracking {(N_JOINTS,)}, "
                             f"got {pos.shape} and {state.shape}")
        if not np.isfinite(self.time_s):
            raise InputError("skeleton frame: time is not finite")
        if not np.all(np.isin(state, TRACKING_STATES)):
            raise InputError(f"skeleton frame: unknown tracking state in {state.tolist()}")
        object.__setattr__(self, "time_s", float(self.time_s))
        object.__setattr__(self, "positions_m", pos)
        object.__setattr__(self, "tracking", state)

    def usable(self, min_state: int = INFERRED) -> NDArray[np.bool_]:
        """(15,) joints whose state is >= min_state and whose position is finite."""
        return (self.tracking >= min_state) & np.all(np.isfinite(self.positions_m), axis=1)

    def is_complete(self, min_state: int = INFERRED) -> bool:
        return bool(np.all(self.usable(min_state)))

    def joint(self, name: str) -> FloatArray:
        return self.positions_m[JOINT_INDEX[name]]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SkeletonFrame):
            return NotImplemented
        return (
            self.time_s == other.time_s
            and np.array_equal(self.positions_m, other.positions_m, equal_nan=True)
            and np.array_equal(self.tracking, other.tracking)
        )

    __hash__ = None  # type: ignore[assignment]


def frame_problems(frame: SkeletonFrame, min_state: int = INFERRED) -> tuple[str, ...]:
    """Human-readable reasons why a frame is not complete (empty tuple = every joint usable)."""
    problems = []
    finite = np.all(np.isfinite(frame.positions_m), axis=1)
    low = frame.tracking < min_state
    if np.all(low):
        return ("no joint tracked (body lost)",)
    if np.any(low):
        problems.append("not tracked: " + ", ".join(JOINT_NAMES[i] for i in np.flatnonzero(low)))
    bad_pos = ~finite & ~low
    if np.any(bad_pos):
        problems.append("NaN/inf position: " + ", ".join(JOINT_NAMES[i] for i in np.flatnonzero(bad_pos)))
    return tuple(problems)


@dataclass(frozen=True, eq=False)
class SkeletonSession:
    """A recorded sequence of frames: times (n,) s, positions (n, 15, 3) m in `frame_id`, tracking (n, 15).

    Arrays are copied and made read-only. Construction validates shapes, strictly increasing
    times and tracking codes (InputError); the loaders turn any fault into SessionFileError.
    """

    times_s: FloatArray
    positions_m: FloatArray
    tracking: NDArray[np.int8]
    frame_id: str = DEFAULT_FRAME_ID
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        times = np.array(self.times_s, dtype=np.float64)
        pos = np.array(self.positions_m, dtype=np.float64)
        raw_state = np.asarray(self.tracking)
        if raw_state.dtype.kind not in "iu":
            raise InputError(f"skeleton session: tracking must be integers, got dtype {raw_state.dtype}")
        state = np.array(raw_state, dtype=np.int8)
        if not np.array_equal(state, raw_state):
            raise InputError("skeleton session: tracking state out of int8 range")
        _check_arrays(times, pos, state)
        if not isinstance(self.frame_id, str) or not self.frame_id:
            raise InputError("skeleton session: frame_id must be a non-empty string")
        object.__setattr__(self, "times_s", _readonly(times))
        object.__setattr__(self, "positions_m", _readonly(pos))
        object.__setattr__(self, "tracking", _readonly(state))
        object.__setattr__(self, "metadata", _check_metadata(self.metadata))

    @classmethod
    def from_frames(
        cls,
        frames: Iterable[SkeletonFrame],
        frame_id: str = DEFAULT_FRAME_ID,
        metadata: Mapping[str, Any] | None = None,
    ) -> SkeletonSession:
        frames = list(frames)
        if not frames:
            raise InputError("skeleton session: no frames")
        return cls(
            times_s=np.array([f.time_s for f in frames]),
            positions_m=np.stack([f.positions_m for f in frames]),
            tracking=np.stack([f.tracking for f in frames]),
            frame_id=frame_id,
            metadata=metadata or {},
        )

    def __len__(self) -> int:
        return int(self.times_s.size)

    def frame(self, i: int) -> SkeletonFrame:
        return SkeletonFrame(float(self.times_s[i]), self.positions_m[i], self.tracking[i])

    def frames(self) -> Iterator[SkeletonFrame]:
        return (self.frame(i) for i in range(len(self)))

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] - self.times_s[0])

    def usable(self, min_state: int = INFERRED) -> NDArray[np.bool_]:
        """(n, 15) joints with state >= min_state and a finite position."""
        return (self.tracking >= min_state) & np.all(np.isfinite(self.positions_m), axis=2)

    def complete_frames(self, min_state: int = INFERRED) -> NDArray[np.bool_]:
        """(n,) frames in which every joint is usable; the others are flagged, not dropped."""
        return np.all(self.usable(min_state), axis=1)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SkeletonSession):
            return NotImplemented
        return (
            self.frame_id == other.frame_id
            and self.metadata == other.metadata
            and np.array_equal(self.times_s, other.times_s)
            and np.array_equal(self.positions_m, other.positions_m, equal_nan=True)
            and np.array_equal(self.tracking, other.tracking)
        )

    __hash__ = None  # type: ignore[assignment]

    # --- files -------------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write as NPZ or CSV by the file suffix (.npz / .csv); returns the path written."""
        suffix = Path(path).suffix.lower()
        if suffix == ".npz":
            return self.save_npz(path)
        if suffix == ".csv":
            return self.save_csv(path)
        raise InputError(f"{path}: unknown session file suffix {suffix!r} (use .npz or .csv)")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SkeletonSession:
        suffix = Path(path).suffix.lower()
        if suffix == ".npz":
            return cls.load_npz(path)
        if suffix == ".csv":
            return cls.load_csv(path)
        raise SessionFileError(f"{path}: unknown session file suffix {suffix!r} (use .npz or .csv)")

    def save_npz(self, path: str | os.PathLike[str]) -> Path:
        buffer = io.BytesIO()
        np.savez_compressed(
            buffer,
            format=np.array(SESSION_FORMAT),
            format_version=np.array(SESSION_FORMAT_VERSION, dtype=np.int64),
            frame_id=np.array(self.frame_id),
            joint_names=np.array(JOINT_NAMES),
            times_s=self.times_s,
            positions_m=self.positions_m,
            tracking=self.tracking,
            metadata_json=np.array(json.dumps(self.metadata, sort_keys=True)),
        )
        return _write_atomic(Path(path), buffer.getvalue())

    @classmethod
    def load_npz(cls, path: str | os.PathLike[str]) -> SkeletonSession:
        try:
            with np.load(path, allow_pickle=False) as npz:
                missing = [k for k in _NPZ_KEYS if k not in npz.files]
                if missing:
                    raise SessionFileError(f"{path}: not a skeleton session file, missing key(s) {missing}")
                data = {k: npz[k] for k in _NPZ_KEYS}
        except SessionFileError:
            raise
        except (OSError, EOFError, ValueError, zipfile.BadZipFile, KeyError) as exc:
            raise SessionFileError(f"{path}: cannot read NPZ session (corrupt or truncated?): {exc}") from exc
        if str(data["format"]) != SESSION_FORMAT:
            raise SessionFileError(f"{path}: format is {str(data['format'])!r}, expected {SESSION_FORMAT!r}")
        _check_version(path, data["format_version"])
        if tuple(str(n) for n in np.atleast_1d(data["joint_names"])) != JOINT_NAMES:
            raise SessionFileError(f"{path}: joint_names differ from the 15 landmarks {JOINT_NAMES}")
        try:
            metadata = json.loads(str(data["metadata_json"]))
            if not isinstance(metadata, dict):
                raise ValueError("not a JSON object")
        except ValueError as exc:
            raise SessionFileError(f"{path}: metadata_json is not a JSON object: {exc}") from exc
        if data["times_s"].dtype.kind != "f" or data["positions_m"].dtype.kind != "f":
            raise SessionFileError(f"{path}: times_s and positions_m must be floating point")
        try:
            return cls(data["times_s"], data["positions_m"], data["tracking"], str(data["frame_id"]), metadata)
        except InputError as exc:
            raise SessionFileError(f"{path}: {exc}") from exc

    def save_csv(self, path: str | os.PathLike[str]) -> Path:
        text = io.StringIO()
        text.write(f"# {SESSION_FORMAT}\n")
        text.write(f"# format_version: {SESSION_FORMAT_VERSION}\n")
        text.write(f"# frame_id: {self.frame_id}\n")
        text.write(f"# frames: {len(self)}\n")
        text.write(f"# metadata: {json.dumps(self.metadata, sort_keys=True)}\n")
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(_CSV_COLUMNS)
        for i in range(len(self)):
            row = [repr(float(self.times_s[i]))]
            for j in range(N_JOINTS):
                row.extend(repr(float(v)) for v in self.positions_m[i, j])
                row.append(str(int(self.tracking[i, j])))
            writer.writerow(row)
        return _write_atomic(Path(path), text.getvalue().encode("utf-8"))

    @classmethod
    def load_csv(cls, path: str | os.PathLike[str]) -> SkeletonSession:
        try:
            lines = Path(path).read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise SessionFileError(f"{path}: cannot read CSV session: {exc}") from exc
        header: dict[str, str] = {}
        n_comment = 0
        for line in lines:
            if not line.startswith("#"):
                break
            n_comment += 1
            key, sep, value = line[1:].strip().partition(":")
            header[key.strip() if sep else "format"] = value.strip() if sep else key.strip()
        if header.get("format") != SESSION_FORMAT:
            raise SessionFileError(f"{path}: not a skeleton session CSV (first line must be '# {SESSION_FORMAT}')")
        for key in ("format_version", "frame_id", "frames", "metadata"):
            if key not in header:
                raise SessionFileError(f"{path}: header line '# {key}: ...' missing")
        _check_version(path, header["format_version"])
        try:
            expected_rows = int(header["frames"])
            metadata = json.loads(header["metadata"])
            if not isinstance(metadata, dict):
                raise ValueError("metadata is not a JSON object")
        except ValueError as exc:
            raise SessionFileError(f"{path}: bad header: {exc}") from exc
        rows = list(csv.reader(lines[n_comment:]))
        if not rows or tuple(rows[0]) != _CSV_COLUMNS:
            raise SessionFileError(f"{path}: column header row missing or not the expected {len(_CSV_COLUMNS)} columns")
        body = [r for r in rows[1:] if r]
        if len(body) != expected_rows:
            raise SessionFileError(f"{path}: header says {expected_rows} frames, found {len(body)} (file truncated?)")
        times = np.empty(len(body))
        positions = np.empty((len(body), N_JOINTS, 3))
        tracking = np.empty((len(body), N_JOINTS), dtype=np.int64)
        for i, row in enumerate(body):
            line_no = n_comment + 2 + i
            if len(row) != len(_CSV_COLUMNS):
                raise SessionFileError(
                    f"{path}: line {line_no}: expected {len(_CSV_COLUMNS)} fields, got {len(row)} (file truncated?)"
                )
            try:
                times[i] = float(row[0])
                values = row[1:]
                for j in range(N_JOINTS):
                    positions[i, j] = [float(v) for v in values[4 * j:4 * j + 3]]
                    tracking[i, j] = int(values[4 * j + 3])
            except ValueError as exc:
                raise SessionFileError(f"{path}: line {line_no}: {exc}") from exc
        try:
            return cls(times, positions, tracking, header["frame_id"], metadata)
        except InputError as exc:
            raise SessionFileError(f"{path}: {exc}") from exc


def _check_version(path: str | os.PathLike[str], version: Any) -> None:
    try:
        v = int(np.asarray(version).item() if isinstance(version, np.ndarray) else version)
    except (TypeError, ValueError) as exc:
        raise SessionFileError(f"{path}: format_version {version!r} is not an integer") from exc
    if v != SESSION_FORMAT_VERSION:
        raise SessionFileError(
            f"{path}: format_version {v} is not supported (this reader knows {SESSION_FORMAT_VERSION})"
        )


def _write_atomic(path: Path, data: bytes) -> Path:
    # A node killed mid-write must not leave a half file under the final name.
    tmp = path.with_name(path.name + ".part")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return path


# --- geometry -----------------------------------------------------------------------------------


def check_transform(name: str, T: ArrayLike) -> FloatArray:
    """Validate a 4x4 homogeneous rigid transform (finite, orthonormal rotation, last row 0 0 0 1)."""
    arr = np.asarray(T, dtype=float)
    if arr.shape != (4, 4):
        raise InputError(f"{name}: expected a 4x4 matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains NaN or infinite values")
    if not np.allclose(arr[3], [0.0, 0.0, 0.0, 1.0]):
        raise InputError(f"{name}: last row must be 0 0 0 1, got {arr[3].tolist()}")
    r = arr[:3, :3]
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise InputError(f"{name}: rotation part is not a proper rotation matrix")
    return arr


def transform_points(T_a_b: FloatArray, xyz_b: ArrayLike) -> FloatArray:
    """Points (..., 3) given in frame b, expressed in frame a (NaN stays NaN)."""
    xyz = np.asarray(xyz_b, dtype=float)
    return xyz @ T_a_b[:3, :3].T + T_a_b[:3, 3]


def invert_transform(T_a_b: FloatArray) -> FloatArray:
    T_b_a = np.eye(4)
    T_b_a[:3, :3] = T_a_b[:3, :3].T
    T_b_a[:3, 3] = -T_a_b[:3, :3].T @ T_a_b[:3, 3]
    return T_b_a


def camera_looking_at(eye_xyz: ArrayLike, target_xyz: ArrayLike, up_xyz: ArrayLike = (0.0, 0.0, 1.0)) -> FloatArray:
    """T_base_camera of an optical frame (z forward, x right, y down) at eye_xyz looking at target_xyz."""
    eye = np.asarray(eye_xyz, dtype=float)
    z = np.asarray(target_xyz, dtype=float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up_xyz, dtype=float))
    if np.linalg.norm(x) < 1e-9:
        raise InputError("camera_looking_at: view direction parallel to up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T


@dataclass(frozen=True)
class HandChoice:
    side: str            # "left" or "right"
    xyz_base: FloatArray  # (3,) hand position in robot_base, m
    distance_m: float     # distance to the robot reference point, m


def select_closest_hand(
    frame: SkeletonFrame,
    T_base_tracker: ArrayLike,
    robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
    min_state: int = INFERRED,
) -> HandChoice | None:
    """The usable hand closest to robot_xyz (robot_base frame, m), as in the paper; None if no hand is usable.

    min_state=INFERRED accepts the tracker's guessed joints; pass TRACKED to accept measured ones only.
    Ties go to the right hand.
    """
    T = check_transform("T_base_tracker", T_base_tracker)
    robot = np.asarray(robot_xyz, dtype=float)
    usable = frame.usable(min_state)
    best: HandChoice | None = None
    for side in ("right", "left"):
        j = HAND_JOINTS[side]
        if not usable[j]:
            continue
        xyz = transform_points(T, frame.positions_m[j])
        d = float(np.linalg.norm(xyz - robot))
        if best is None or d < best.distance_m:
            best = HandChoice(side, xyz, d)
    return best


def closest_hand(
    frame: SkeletonFrame,
    T_base_tracker: ArrayLike,
    robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
    min_state: int = INFERRED,
) -> FloatArray | None:
    """Position (3,) in robot_base of the usable hand closest to the robot, or None (publish nothing)."""
    choice = select_closest_hand(frame, T_base_tracker, robot_xyz, min_state)
    return None if choice is None else choice.xyz_base


# --- playback -----------------------------------------------------------------------------------


class PlaybackSchedule:
    """Which session frames are due at time `now`: frame i is due at start_time_s + (t_i - t_0).

    The caller passes its own clock (wall or sim time); nothing here reads a clock. Each frame is
    returned once. If `now` moves backwards (a restarted sim clock), the cursor re-seeks so that
    frames scheduled after `now` become due again. `next_due_s` lets a node sleep until the
    next frame instead of polling.
    """

    def __init__(self, session: SkeletonSession, start_time_s: float, tolerance_s: float = 1e-9):
        if not np.isfinite(start_time_s):
            raise InputError("playback: start time is not finite")
        self.session = session
        self.start_time_s = float(start_time_s)
        self.tolerance_s = float(tolerance_s)
        self.scheduled_s: FloatArray = _readonly(self.start_time_s + (session.times_s - session.times_s[0]))
        self._next = 0
        self._last_now: float | None = None

    def due(self, now: float) -> NDArray[np.intp]:
        """Indices (ascending) of the frames that became due since the previous call, up to `now`."""
        if not np.isfinite(now):
            raise InputError("playback: time is not finite")
        if self._last_now is not None and now < self._last_now:
            self._next = int(np.searchsorted(self.scheduled_s, now + self.tolerance_s, side="right"))
            self._last_now = now
            return np.zeros(0, dtype=np.intp)
        self._last_now = now
        end = int(np.searchsorted(self.scheduled_s, now + self.tolerance_s, side="right"))
        out = np.arange(self._next, max(end, self._next), dtype=np.intp)
        self._next = max(end, self._next)
        return out

    def due_frames(self, now: float) -> list[SkeletonFrame]:
        """The due frames, re-stamped with their scheduled playback time."""
        return [
            SkeletonFrame(float(self.scheduled_s[i]), self.session.positions_m[i], self.session.tracking[i])
            for i in self.due(now)
        ]

    @property
    def next_due_s(self) -> float | None:
        return None if self.finished else float(self.scheduled_s[self._next])

    @property
    def finished(self) -> bool:
        return self._next >= len(self.session)


def frames_due(session: SkeletonSession, start_time_s: float, after_s: float | None, now: float) -> NDArray[np.intp]:
    """Stateless form: indices of frames scheduled in (after_s, now] (all up to now if after_s is None)."""
    scheduled = start_time_s + (session.times_s - session.times_s[0])
    lo = 0 if after_s is None else int(np.searchsorted(scheduled, after_s + 1e-9, side="right"))
    hi = int(np.searchsorted(scheduled, now + 1e-9, side="right"))
    return np.arange(lo, max(lo, hi), dtype=np.intp)
