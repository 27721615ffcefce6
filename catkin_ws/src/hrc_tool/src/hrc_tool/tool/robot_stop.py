"""Robot stop: hold still when there is nothing the robot may do.

stop = True when there is no possible robot goal, or when the only possible goal is the WP the
human is most likely working on (P > P^T). Missing or stale inputs also stop the robot: the
decision is unsafe to make without them.

``rule`` is how "the WP the human is most likely working on" is read when it is the only possible goal:
``threshold`` (the paper's rule, the default and the paper profile): argmax and P > P^T; ``argmax`` (the
authors' ``pomdp_stop.cpp``): the argmax WP whatever its P. Between P = 0.5 and P^T the first lets the
robot move on towards that WP (the safety layer's photo guard and speed and separation monitoring keep it
off the human there), the second holds it (docs/safety.md, "The stop rule between P = 0.5 and P^T").
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from hrc_common.geometry import FloatArray
from hrc_common.validation import DEFAULT_PROBABILITY_THRESHOLD


class StopRule(str, enum.Enum):
    THRESHOLD = "threshold"   # the paper: the only possible goal is the argmax WP with P > P^T
    ARGMAX = "argmax"         # the authors' pomdp_stop.cpp: ... is the argmax WP


@dataclass(frozen=True)
class StopDecision:
    stop: bool
    reason: str


def decide_stop(possible: tuple[int, ...] | list[int], probabilities: FloatArray,
                threshold: float = DEFAULT_PROBABILITY_THRESHOLD, rule: StopRule = StopRule.THRESHOLD) -> StopDecision:
    if len(possible) == 0:
        return StopDecision(True, "no possible robot goal")
    if len(possible) == 1:
        probs = np.asarray(probabilities, dtype=float)
        human_wp = int(np.argmax(probs))
        if possible[0] == human_wp and (rule is StopRule.ARGMAX or probs[human_wp] > threshold):
            return StopDecision(True, f"only possible goal WP {human_wp} is where the human works (P={probs[human_wp]:.2f})")
    return StopDecision(False, "")
