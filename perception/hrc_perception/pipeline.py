"""One camera frame -> the WP poses to publish (ROS-free): the estimator, the nominal fallback and the
publish gate in the order the perception node applies them, so that the node and a lockstep station
run the same rules.

- ``WorkpieceEstimator`` smooths the detections into per-WP poses (``workpieces``);
- a WP whose tag was never detected ``nominal_after_s`` after the first frame gets the scene file's
  pose (``WorkpieceEstimator.assume_nominal``), so that the tool can start; its first detection
  replaces it (0 or less: never, nothing is published until every tag was seen);
- ``PublishGate`` decides when the (latched) poses are published: once every WP has a pose, then when
  one moves or turns more than the gate's limits.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from hrc_common.geometry import FloatArray
from hrc_perception.detector import Detection
from hrc_perception.workpieces import PublishGate, WorkpieceEstimator, WorkpieceState


@dataclass(frozen=True)
class FrameResult:
    states: list[WorkpieceState]
    publish: bool                          # the poses of ``states`` are to be published now
    nominal: list[str] = field(default_factory=list)   # WPs given their nominal pose at this frame


class WorkpiecePipeline:
    """``frame(now, detections, ...)`` per processed image; ``nominal_xyz`` (N, 3) / ``nominal_quat``
    (N, 4) the scene file's WP poses in robot_base (scene order)."""

    def __init__(self, estimator: WorkpieceEstimator, gate: PublishGate, nominal_xyz: FloatArray,
                 nominal_quat: FloatArray, nominal_after_s: float):
        n = len(estimator.models)
        self.nominal_xyz = np.asarray(nominal_xyz, dtype=float).reshape(n, 3)
        self.nominal_quat = np.asarray(nominal_quat, dtype=float).reshape(n, 4)
        if not math.isfinite(nominal_after_s):
            raise ValueError(f"nominal_after_s must be finite (<= 0 = never), got {nominal_after_s!r}")
        self.estimator = estimator
        self.gate = gate
        self.nominal_after_s = float(nominal_after_s)
        self.first_frame_s: float | None = None

    def frame(self, now: float, detections: Iterable[Detection], K: FloatArray, dist: FloatArray | None,
              T_base_camera: FloatArray) -> FrameResult:
        states = self.estimator.update(now, detections, K, dist, T_base_camera)
        if self.first_frame_s is None:
            self.first_frame_s = now
        nominal = []
        if self.nominal_after_s > 0.0 and now - self.first_frame_s >= self.nominal_after_s:
            for i, s in enumerate(states):
                if not s.seen:
                    self.estimator.assume_nominal(i, self.nominal_xyz[i], self.nominal_quat[i], now)
                    nominal.append(s.name)
            if nominal:
                states = self.estimator.states(now)
        return FrameResult(states, self.gate.should_publish(states), nominal)
