"""Playback timing and frame sources of skeleton_playback: a recorded session or a simulated participant."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, check_transform
from hrc_tool.human.participant import SimulatedParticipant
from hrc_tool.human.session_file import SkeletonSession
from hrc_tool.human.skeleton import INFERRED, TRACKER_RATE_HZ, SkeletonFrame, _readonly
from hrc_tool.human.tracking import HumanFrame, process_frame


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


class PlaybackSource:
    """Plays a recorded session: frame i is delivered at start_time_s + (t_i - t_0), re-stamped with that time."""

    def __init__(
        self,
        session: SkeletonSession,
        T_base_tracker: ArrayLike,
        start_time_s: float,
        robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
        min_state: int = INFERRED,
    ):
        self.session = session
        self.T_base_tracker = check_transform("T_base_tracker", T_base_tracker)
        self.robot_xyz = validation.position("robot position", np.asarray(robot_xyz, dtype=float))
        self.min_state = int(min_state)
        self.schedule = PlaybackSchedule(session, start_time_s)

    @property
    def next_due_s(self) -> float | None:
        return self.schedule.next_due_s

    @property
    def finished(self) -> bool:
        return self.schedule.finished

    def step(self, now: float) -> list[HumanFrame]:
        out = []
        for frame in self.schedule.due_frames(now):
            joints, hand, quat, problems = process_frame(frame, self.T_base_tracker, self.robot_xyz, self.min_state)
            out.append(HumanFrame(frame, joints, hand, quat, problems))
        return out


class ParticipantSource:
    """Steps a simulated participant at start_time_s + k / rate_hz; goal_done and the EE feed the first due frame."""

    def __init__(
        self,
        participant: SimulatedParticipant,
        start_time_s: float,
        rate_hz: float = TRACKER_RATE_HZ,
        min_state: int = INFERRED,
    ):
        if not (np.isfinite(start_time_s) and np.isfinite(rate_hz) and rate_hz > 0):
            raise InputError(f"participant source: bad start time {start_time_s!r} or rate {rate_hz!r}")
        self.participant = participant
        self.start_time_s = float(start_time_s)
        self.rate_hz = float(rate_hz)
        self.min_state = int(min_state)
        self._k = 0
        self._pending: list[int] = []  # goal_done reports not yet given to a frame
        self._held: list[HumanFrame] = []  # hard mode burst: frames held back, delivered with the next one

    @property
    def next_due_s(self) -> float:
        return self.start_time_s + self._k / self.rate_hz

    @property
    def finished(self) -> bool:
        return self.participant.finished

    def step(
        self, now: float, goal_done: Iterable[int] = (), robot_ee_xyz: ArrayLike | None = None
    ) -> list[HumanFrame]:
        """Every frame due by `now` (usually one; several after a stall). Time going backwards yields nothing.

        A frame the participant holds (hard mode burst) is kept back and returned, with its own stamp,
        together with the first frame not held: a clump of frames delivered at once.
        """
        if not np.isfinite(now):
            raise InputError("participant source: time is not finite")
        self._pending.extend(goal_done)
        scene = self.participant.scene
        out = []
        while self.next_due_s <= now + 1e-9:
            step = self.participant.step(self.next_due_s, self._pending, robot_ee_xyz)
            self._pending = []
            self._k += 1
            joints, hand, quat, problems = process_frame(step.frame, scene.T_base_tracker, scene.robot_xyz,
                                                         self.min_state)
            frame = HumanFrame(step.frame, joints, hand, quat, problems, step.true_joints_xyz, step.events,
                               step.state)
            if step.held and not step.finished:
                self._held.append(frame)
                continue
            out.extend(self._held)
            self._held = []
            out.append(frame)
        return out

    def session(self, metadata: Mapping[str, Any] | None = None) -> SkeletonSession:
        return self.participant.session(metadata)
