"""The sim loop's timing, without ROS: when robot_sim steps against the wall clock, and what it publishes
at a step.

robot_sim advances sim time by one control period per step. `Pacer` paces those steps against wall time
by the real-time factor: sim time t is due at wall ``wall0 + t / rtf``; rtf <= 0 means as fast as
possible (never sleep). A loop that falls more than `MAX_LAG_S` of wall time behind (a photo render, a
clock-gate hold) moves its origin instead of catching up with a burst of steps, which would hand the
other nodes sim time faster than real time. `StepSchedule` says which publications are due at a
step: joint states and the EE pose at every step (sim_camera renders the control tick at a frame's
exposure), the arm's tf at ``tf_period_s`` of sim time, the clock gate's report every
`GATE_REPORT_PERIOD_S`.
"""

from __future__ import annotations

from dataclasses import dataclass

MAX_LAG_S = 0.5              # wall s behind schedule after which the pacer stops trying to catch up
GATE_REPORT_PERIOD_S = 10.0  # s of sim time between the clock gate's hold reports


class Pacer:
    """Wall-clock pacing of sim steps at a real-time factor (``rtf`` sim s per wall s; <= 0: as fast as possible)."""

    def __init__(self, rtf: float, wall0_s: float):
        self.rtf = float(rtf)
        self.wall0_s = float(wall0_s)

    @property
    def paced(self) -> bool:
        return self.rtf > 0.0

    def restart(self, wall_now_s: float) -> None:
        """Sim time 0 is due now (after a wait before the first step)."""
        self.wall0_s = float(wall_now_s)

    def due_wall_s(self, t_s: float) -> float | None:
        """Wall time at which sim time ``t_s`` is due; None as fast as possible."""
        return self.wall0_s + t_s / self.rtf if self.paced else None

    def sleep_s(self, t_s: float, wall_now_s: float) -> float:
        """Wall seconds to sleep after the step that reached sim time ``t_s`` (0: step again at once).

        Behind schedule by more than MAX_LAG_S, the origin moves so that ``t_s`` is due now: later steps
        are paced from here, not squeezed together to make up the lost time."""
        if not self.paced:
            return 0.0
        ahead = self.wall0_s + t_s / self.rtf - wall_now_s
        if ahead > 0.0:
            return ahead
        if ahead < -MAX_LAG_S:
            self.wall0_s -= ahead
        return 0.0


class Periodic:
    """Due at the first step at or after ``next_s``, then again ``period_s`` of sim time after that step."""

    def __init__(self, period_s: float, next_s: float = 0.0):
        if not period_s > 0.0:
            raise ValueError(f"period must be > 0 s, got {period_s}")
        self.period_s = float(period_s)
        self.next_s = float(next_s)

    def due(self, t_s: float) -> bool:
        if t_s >= self.next_s:
            self.next_s = t_s + self.period_s
            return True
        return False


@dataclass(frozen=True)
class StepOutputs:
    tf: bool            # the arm's links on /tf
    gate_report: bool   # the clock gate's hold statistics (INFO)


class StepSchedule:
    """The publications due at each sim step (joint states and the EE pose are due at every one)."""

    def __init__(self, tf_period_s: float, report_period_s: float = GATE_REPORT_PERIOD_S):
        self._tf = Periodic(tf_period_s, 0.0)
        self._report = Periodic(report_period_s, report_period_s)

    def at(self, t_s: float) -> StepOutputs:
        """What is due at the step that reached sim time ``t_s``; call once per step, in order."""
        return StepOutputs(tf=self._tf.due(t_s), gate_report=self._report.due(t_s))
