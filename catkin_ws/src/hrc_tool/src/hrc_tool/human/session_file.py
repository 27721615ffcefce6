"""Recorded skeleton sessions: SkeletonSession and its NPZ/CSV files (format in hrc_tool.human.skeleton)."""

from __future__ import annotations

import csv
import io
import json
import os
import zipfile
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray
from hrc_tool.human.skeleton import DEFAULT_FRAME_ID, INFERRED, JOINT_NAMES, N_JOINTS, TRACKING_STATES, SkeletonFrame, _readonly

SESSION_FORMAT = "hrc_tool.skeleton_session"
SESSION_FORMAT_VERSION = 1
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


def _check_arrays(times_s: FloatArray, positions_m: FloatArray, tracking: NDArray[np.integer[Any]]) -> None:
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
        usable: NDArray[np.bool_] = (self.tracking >= min_state) & np.all(np.isfinite(self.positions_m), axis=2)
        return usable

    def complete_frames(self, min_state: int = INFERRED) -> NDArray[np.bool_]:
        """(n,) frames in which every joint is usable; the others are flagged, not dropped."""
        complete: NDArray[np.bool_] = np.all(self.usable(min_state), axis=1)
        return complete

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
        raise SessionFileError(f"{path}: unknown session file suffix {suffix!r} (use .npz or .csv)")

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
            # int64 on purpose: __post_init__ range-checks the codes while converting them to int8.
            return cls(times, positions, cast(NDArray[np.int8], tracking), header["frame_id"], metadata)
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
