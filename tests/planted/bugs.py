"""Planted bugs: small, plausible slips in the cores, each with the tests that must catch it.

``scripts/planted_bugs`` applies each patch to a scratch copy of the tree and runs its tests there
(killed = some test failed); ``tests/unit/test_planted_bugs.py`` checks every patch still applies
(its ``old`` text occurs exactly once), so the list cannot rot silently. See tests/PLANTED_BUGS.md.
"""

from __future__ import annotations

from dataclasses import dataclass

SRC = "catkin_ws/src/hrc_tool/src/"


@dataclass(frozen=True)
class PlantedBug:
    name: str          # short id
    path: str          # file, relative to the repository root
    old: str           # exact text, occurs once in the file
    new: str           # the bug
    tests: tuple[str, ...]   # pytest node ids (relative to the repository root) that must fail on it
    behaviour: str     # what the bug does, in words


GOALS = SRC + "hrc_tool/tool/robot_goals.py"
STOP = SRC + "hrc_tool/tool/robot_stop.py"
GEOMETRY = SRC + "hrc_common/geometry.py"
PREDICTION = SRC + "hrc_tool/tool/prediction.py"
CORE = SRC + "hrc_tool/tool/core.py"
LOG = SRC + "hrc_tool/experiment/session_log.py"
MEASURES = SRC + "hrc_tool/experiment/measures.py"
CLOCK = SRC + "hrc_tool/sim/frame_clock.py"

T_GOALS = "tests/unit/test_robot_goals.py"
T_STOP = "tests/unit/test_robot_stop.py"
T_POLICY = "tests/unit/test_policy.py"
T_PRED = "tests/unit/test_prediction.py"
T_CORE = "tests/unit/test_tool_core.py"
T_MEASURES = "tests/unit/test_measures.py"
T_CLOCK = "tests/unit/sim/test_frame_clock.py"

PLANTED_BUGS: tuple[PlantedBug, ...] = (
    PlantedBug(
        "hold-resets-timers", GOALS,
        '        """A cycle without a usable belief (stale or invalid): timers neither advance nor reset."""\n',
        '        """A cycle without a usable belief (stale or invalid): timers neither advance nor reset."""\n'
        "        self._timers[:] = 0.0\n",
        (f"{T_GOALS}::test_hold_neither_advances_nor_resets_the_timer",),
        "hold() resets every timer"),
    PlantedBug(
        "hold-keeps-last-step", GOALS,
        '        """A cycle without a usable belief (stale or invalid): timers neither advance nor reset."""\n'
        "        self._last_step = now\n",
        '        """A cycle without a usable belief (stale or invalid): timers neither advance nor reset."""\n',
        (f"{T_GOALS}::test_hold_neither_advances_nor_resets_the_timer",),
        "hold() does not advance the last-step time: the held interval is credited as time above P^T"),
    PlantedBug(
        "time-backwards-unclamped", GOALS,
        "max(0.0, now - self._last_step)", "(now - self._last_step)",
        (f"{T_GOALS}::test_time_going_backwards_adds_nothing",),
        "the clamp for time going backwards removed (a backward step subtracts from the timer)"),
    PlantedBug(
        "t-min-of-wp0", GOALS,
        "freed = robot & (self._timers > self._t_min)", "freed = robot & (self._timers > self._t_min[0])",
        (f"{T_GOALS}::test_each_wp_is_freed_after_its_own_t_min",),
        "T_min of WP 0 used for every WP"),
    PlantedBug(
        "stop-at-threshold", STOP,
        "probs[human_wp] > threshold", "probs[human_wp] >= threshold",
        (f"{T_STOP}::test_probability_exactly_at_threshold_does_not_stop",),
        "> P^T changed to >= (P exactly P^T stops the robot)"),
    PlantedBug(
        "limiter-zeroes-linear", GEOMETRY,
        "v_scale = max_linear_mps / v_norm if", "v_scale = 0.0 * max_linear_mps / v_norm if",
        (f"{T_POLICY}::test_limiter_scales_to_the_exact_limit_in_the_same_direction",
         f"{T_POLICY}::test_far_target_twist_is_limited_to_exactly_the_linear_limit"),
        "the speed limiter sets the limited (linear) part to zero"),
    PlantedBug(
        "limiter-half-scale", GEOMETRY,
        "w_scale = max_angular_radps / w_norm if", "w_scale = 0.5 * max_angular_radps / w_norm if",
        (f"{T_POLICY}::test_limiter_scales_to_the_exact_limit_in_the_same_direction",),
        "the speed limiter uses half the scale (angular part)"),
    PlantedBug(
        "limiter-half-scale-linear", GEOMETRY,
        "v_scale = max_linear_mps / v_norm if", "v_scale = 0.5 * max_linear_mps / v_norm if",
        (f"{T_POLICY}::test_limiter_scales_to_the_exact_limit_in_the_same_direction",
         f"{T_POLICY}::test_far_target_twist_is_limited_to_exactly_the_linear_limit"),
        "the speed limiter uses half the scale (linear part)"),
    PlantedBug(
        "bad-sample-resets", PREDICTION,
        '        raw = validation.position("hand position", hand_xyz)\n',
        "        try:\n"
        '            raw = validation.position("hand position", hand_xyz)\n'
        "        except InputError:\n"
        "            self.reset()\n"
        "            raise\n",
        (f"{T_PRED}::test_a_bad_sample_changes_nothing",),
        "a bad hand sample calls reset() (the reach, its start point and the filter are lost)"),
    PlantedBug(
        "no-new-reach-after-gap", PREDICTION,
        "if self._last_time is not None and now - self._last_time > p.max_gap_s:",
        "if False and self._last_time is not None and now - self._last_time > p.max_gap_s:",
        (f"{T_PRED}::test_a_gap_longer_than_max_gap_starts_a_new_reach",),
        "the new reach after a gap longer than max_gap_s disabled"),
    PlantedBug(
        "no-human-finished-early", MEASURES,
        '        add("human", "finished_early", -1, max(task_end.values()), end, human_idle)\n',
        '        add("human", "finished_early", -1, max(task_end.values()), end)\n',
        (f"{T_MEASURES}::test_session_log_summary_figures_of_a_hand_made_timeline",),
        "the human 'finished before the robot' idle term removed (moved from session_log to measures)"),
    PlantedBug(
        "no-done-guard-on-hand", LOG,
        "if (self.done and now > self.end_s(now)) or (samples and now < samples[-1][0]):",
        "if samples and now < samples[-1][0]:",
        (f"{T_MEASURES}::test_session_log_keeps_no_hand_samples_after_the_session_ended",),
        "the done-guard on hand samples removed (a finished log keeps collecting)"),
    PlantedBug(
        "ee-age-at-timeout-dropped", MEASURES,
        "use[use] &= ht[use] - et[k[use]] <= ee_timeout_s",
        "use[use] &= ht[use] - et[k[use]] < ee_timeout_s",
        (f"{T_MEASURES}::test_hand_sample_exactly_ee_timeout_after_the_ee_sample_counts",),
        "EE age > timeout changed to >= (a sample exactly ee_timeout_s old is dropped; moved to measures)"),
    PlantedBug(
        "stop-ignores-goal-outside-belief", CORE,
        "        if any(not 0 <= j < self.belief.value.size for j in self.goals.value):\n",
        "        if False:\n",
        (f"{T_CORE}::test_stop_step_stops_on_a_goal_index_outside_the_belief",),
        "robot_stop's check of goal indices against the belief removed (IndexError or a wrong decision)"),
    PlantedBug(
        "twist-ignores-stale-stop", CORE,
        '                  or self.stop.problem("robot stop", now))',
        "                  )",
        (f"{T_CORE}::test_twist_step_zero_on_every_missing_or_stale_input",),
        "robot_twist no longer checks that /robot/stop is present and fresh"),
    PlantedBug(
        "controller-newest-not-kept", CLOCK,
        "self._controller_stamp_s = max(self._controller_stamp_s, stamp_s)",
        "self._controller_stamp_s = stamp_s",
        (f"{T_CLOCK}::test_controller_stage_holds_once_the_newest_twist_lags_by_more_than_the_lag_without_a_camera",),
        "the clock gate takes the controller's last twist, not its newest: a late message holds the clock again"),
    PlantedBug(
        "controller-timeout-ignores-progress", CLOCK,
        "        k = round(self._controller_stamp_s * 1e6)\n",
        "        k = 0\n",
        (f"{T_CLOCK}::test_controller_timeout_counts_from_its_last_progress_and_a_new_twist_re_engages",),
        "the controller's wait timer never restarts on a newer twist: a slow but live controller is given up on"),
)
