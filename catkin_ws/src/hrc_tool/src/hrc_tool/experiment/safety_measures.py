"""What the safety layer did in one lockstep session, measured against the simulator's truth.

Per control step: the arm's fastest point (finite difference of its link segment end points, m/s), the
monitor's separation and S_0 from the tracked forearms, and the separation of the arm from the
noise-free forearms. The ISO/TS 15066 promise checked here: the arm moves at most ``still_mps`` whenever
the separation is below S_0 (both from the tracked human, as the monitor saw it, and from the truth).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hrc_common.distance import min_distance
from hrc_common.geometry import FloatArray
from hrc_common.memo import LastCall
from hrc_tool.safety.ssm import SafetyOutput, SsmParams, arm_segments, forearm_segments

STILL_MPS = 0.001   # m/s: "still" (ISO/TS 15066 target of the issue: <= 1 mm/s inside S_p)


@dataclass
class SafetyStats:
    params: SsmParams
    steps: int = 0
    inside_steps: int = 0            # steps with the tracked separation below S_0
    inside_moving: int = 0           # ... and the arm faster than STILL_MPS
    max_speed_inside_mps: float = 0.0
    true_inside_steps: int = 0       # the same from the noise-free forearms
    true_inside_moving: int = 0
    max_speed_true_inside_mps: float = 0.0
    min_true_separation_m: float = math.inf
    zero_steps: int = 0              # steps the monitor output a zero twist
    scaled_steps: int = 0
    photo_aborts: int = 0
    hand_arm_sum_m: float = 0.0      # noise-free hand (point) to the arm's link centre lines
    hand_arm_n: int = 0
    min_hand_arm_m: float = math.inf
    reasons: dict[str, int] = field(default_factory=dict)
    worst_inside: tuple[float, float, float, str] | None = None   # (speed m/s, separation m, S_0 m, reason) of the fastest inside
    _prev: FloatArray | None = None
    # The noise-free forearms change at the participant's frame rate, not at every control step.
    _true_forearms: LastCall = field(default_factory=lambda: LastCall(forearm_segments), repr=False, compare=False)

    @property
    def mean_hand_arm_m(self) -> float:
        return self.hand_arm_sum_m / self.hand_arm_n if self.hand_arm_n else math.nan

    def add(self, dt_s: float, q: FloatArray, out: SafetyOutput | None, true_joints_base: FloatArray | None,
            true_hand: FloatArray | None) -> float:
        """Account one step ending with joints ``q`` (``out``: the monitor's decision, None without one);
        returns the arm's fastest point speed, m/s."""
        seg = arm_segments(q)
        speed = 0.0 if self._prev is None else float(np.max(np.linalg.norm(seg - self._prev, axis=2))) / dt_s
        self._prev = seg
        self.steps += 1
        if true_hand is not None:
            d_hand = min_distance(seg, np.array([[true_hand, true_hand]]))[0]
            self.hand_arm_sum_m += d_hand
            self.hand_arm_n += 1
            self.min_hand_arm_m = min(self.min_hand_arm_m, d_hand)
        if true_joints_base is not None:
            self._add_truth(seg, speed, true_joints_base)
        if out is None:
            return speed
        self.reasons[out.reason.value] = self.reasons.get(out.reason.value, 0) + 1
        if out.scale == 0.0:
            self.zero_steps += 1
        elif out.scale < 1.0:
            self.scaled_steps += 1
        if out.separation_m < out.protective_m:
            self.inside_steps += 1
            if speed > self.max_speed_inside_mps:
                self.worst_inside = (speed, out.separation_m, out.protective_m, out.reason.value)
            self.max_speed_inside_mps = max(self.max_speed_inside_mps, speed)
            self.inside_moving += speed > STILL_MPS
        return speed

    def _add_truth(self, seg: FloatArray, speed: float, true_joints_base: FloatArray) -> None:
        human = self._true_forearms(true_joints_base)
        if human.shape[0]:
            p = self.params
            d = max(0.0, min_distance(seg, human)[0] - p.link_radius_m - p.forearm_radius_m)
            self.min_true_separation_m = min(self.min_true_separation_m, d)
            if d < p.static_distance(0.0):
                self.true_inside_steps += 1
                self.max_speed_true_inside_mps = max(self.max_speed_true_inside_mps, speed)
                self.true_inside_moving += speed > STILL_MPS
