"""Algorithm I's per-cycle update, computed with masks over all WPs, against a one-WP-at-a-time reference.

PossibleRobotGoals.step updates every robot-constraint WP with numpy masks (a per-WP Python loop costs
~240 us a cycle at 64 WPs). The reference below is Algorithm I as the paper's lines state it,
for one WP at a time; both run the same random belief stream (confident, uncertain and exactly-P^T
samples, goal_done events, a long gap) and must agree on every output after every cycle.
"""

import numpy as np
import pytest

from hrc_tool.tool.robot_goals import PossibleRobotGoals, RobotGoalParams

ROBOT, FREE = 1, 3


class ScalarAlgorithmI:
    """Per WP j under a robot constraint: P_j > P^T advances its timer (a stopped timer starts, from 0 in
    the continuous mode); P_j < P^T stops it (and resets it in the continuous mode); a timer past T_min
    frees the constraint. Possible goals: not done and not under a robot constraint."""

    def __init__(self, codes, t_min, threshold: float, continuous: bool) -> None:
        self.tpc, self.t_min = list(codes), list(t_min)
        self.timers, self.running, self.done = [0.0] * len(codes), [False] * len(codes), [False] * len(codes)
        self.threshold, self.continuous, self.last = threshold, continuous, None

    def step(self, now: float, probs) -> tuple[int, ...]:
        dt = 0.0 if self.last is None else max(0.0, now - self.last)
        self.last = now
        for j, p in enumerate(probs):
            if self.tpc[j] != ROBOT:
                continue
            if p > self.threshold:
                if self.running[j]:
                    self.timers[j] += dt
                else:
                    self.running[j] = True
                    self.timers[j] = 0.0 if self.continuous else self.timers[j]
            elif p < self.threshold:
                self.running[j] = False
                self.timers[j] = 0.0 if self.continuous else self.timers[j]
            if self.timers[j] > self.t_min[j]:
                self.tpc[j], self.running[j] = FREE, False
        return tuple(j for j in range(len(probs)) if not self.done[j] and self.tpc[j] != ROBOT)


@pytest.mark.parametrize("mode", ["continuous", "cumulative"])
@pytest.mark.parametrize("n", [1, 5, 64])
def test_masked_step_equals_the_per_wp_algorithm(mode, n):
    rng = np.random.default_rng(n)
    codes, t_min = rng.choice([1, 2, 3], n), rng.uniform(0.05, 0.5, n)
    params = RobotGoalParams(timer_mode=mode)
    algo = PossibleRobotGoals(params, codes, t_min)
    ref = ScalarAlgorithmI(codes, t_min, params.probability_threshold, mode == "continuous")
    freed = 0
    t = 0.0
    for k in range(1500):
        t += 5.0 if k == 700 else 0.01
        if k % 97 == 13:
            j = int(rng.integers(n))
            if algo.goal_done(j):
                ref.done[j] = True
        if k % 40 == 0:
            # The WP the human dwells on for a while (timers run and free), mostly a robot-constraint one.
            robot_wps = np.flatnonzero(np.asarray(ref.tpc) == ROBOT)
            focus = int(rng.choice(robot_wps)) if robot_wps.size and rng.random() < 0.7 else int(rng.integers(n))
        probs = rng.dirichlet(np.full(n, 0.05)) if n > 1 else np.ones(1)
        if n > 1 and rng.random() < 0.97:
            probs = np.full(n, 0.04 / (n - 1))
            probs[focus] = 0.96
        if k % 40 in (20, 21) and n > 1:   # exactly P^T on the dwelt-on WP: its timer neither advances nor resets
            probs = np.full(n, (1 - params.probability_threshold) / (n - 1))
            probs[focus] = params.probability_threshold
        state = algo.step(t, probs)
        assert state.possible == ref.step(t, probs)
        assert state.constraints.tolist() == ref.tpc
        np.testing.assert_array_equal(state.timers_s, ref.timers)
        assert algo.running().tolist() == ref.running
        freed = sum(c == FREE for c in ref.tpc) - int(np.sum(codes == FREE))
    assert freed > 0 or not np.any(codes == ROBOT)   # the stream did exercise freeing
