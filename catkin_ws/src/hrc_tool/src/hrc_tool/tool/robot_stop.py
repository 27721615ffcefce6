"""Robot stop (SPEC 3.3): hold still when there is nothing the robot may do.

stop = True when there is no possible robot goal, or when the only possible goal is the WP the
human is most likely working on (P > P^T). Missing or stale inputs also stop the robot: the
decision is unsafe to make without them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_common.geometry import FloatArray
from hrc_common.validation import DEFAULT_PROBABILITY_THRESHOLD


@dataclass(frozen=True)
class StopDecision:
    stop: bool
    reason: str


def decide_stop(possible: tuple[int, ...] | list[int], probabilities: FloatArray,
                threshold: float = DEFAULT_PROBABILITY_THRESHOLD) -> StopDecision:
    if len(possible) == 0:
        return StopDecision(True, "no possible robot goal")
    if len(possible) == 1:
        probs = np.asarray(probabilities, dtype=float)
        human_wp = int(np.argmax(probs))
        if possible[0] == human_wp and probs[human_wp] > threshold:
            return StopDecision(True, f"only possible goal WP {human_wp} is where the human works (P={probs[human_wp]:.2f})")
    return StopDecision(False, "")
