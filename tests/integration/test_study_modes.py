"""The study's two modes give the same measures: the same trial (participant seed = layout seed,
algorithm, Table 1 scene) through the live ROS graph (station.launch on its own master: sim_camera ->
perception -> the four tool nodes or the baseline node -> robot_sim, session_monitor's summary, a bag) and
through the lockstep station (one process, the study's 0.5 Hz lockstep camera), on 3 seeds: Algorithm 1 on
seeds 0 and 2, Algorithm 2 on seed 3, so both controllers cross both paths.

Live runs as fast as possible (real_time_factor 0; the clock gate keeps every 5 Hz camera frame causal) with
prediction timing the hand by its stamps (the runner's rule off real time). Until the participant's choices and
its tracker's per-frame draws came from separate random streams, a single tracker frame of difference between the
paths redrew every later task time; as fast as possible, live runs then drifted from lockstep (17 mm of hand-EE
mean in one CI run, 29 points of human idle in another) and this test ran at 1.5x real time. Since the fix, five
runs as fast as possible on a machine at a load average of 10-20 agreed within the tolerances below (largest:
total 0.21 s, robot idle 1.4 points, human idle 0.28 points, hand-EE mean 5.6 mm, tracked minimum 19.7 mm, event
times 0.60 s), so the test runs there (~35 s wall per trial instead of ~55).

Tolerances, per measure, chosen by measurement. Largest |live - lockstep| over four runs of live trials (seed 0
at real time once; this test's setting twice: seeds 0, 1, 2), and the tolerance set at about 2x it:

| measure | seen | tolerance | study's SD between participants |
|---|---|---|---|
| total time | 0.36 s | 1.0 s | ~6 s |
| robot idle | 1.7 points | 3.5 points | ~2 points |
| human idle | 0.85 points | 2.0 points | ~3 points |
| hand-EE mean (true / tracked) | 7.0 / 6.5 mm | 15 mm | ~40 mm |
| hand-EE minimum (true / tracked) | 10.3 / 3.4 mm | 20 mm | ~5 mm |
| event times per WP: human start / end, robot photo done (added later; one run at load ~15: 0.04 / 0.04 / 1.05 s, row6 0.01 / 0.01 / 0.53 s) | | 1.0 s each (the total time's) | |

The human events agree to a tracker frame; the robot's moves shift by up to ~0.5 s (the live arm moves on the
first twist it gets, the lockstep one on the step the controller became ready, and lockstep has no transport
delays). The participant reacts to the robot (it waits for the human-constraint WP's photo and gives way to an
arm over its WP), so such a shift changes when the hand and the arm come closest: the **minimum** distance,
one sample at one close pass, is the most timing-sensitive measure (0 mm on one run of seed 1, 10 mm on
another), looser than its spread between participants - compare minima across paths with that in mind; the
mean of ~2200 samples is steady. Robot idle moves by up to 1.7 points, near its between-participant SD, for
the same reason. Violations and same-WP work must be 0 on both.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from hrc_tool.experiment import study
from hrc_tool.experiment.study_live import run_live_trial

CONFIG = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config"
# Whole live station sessions as fast as possible: two of them side by side (two test workers on two cores) load
# the machine to ~14 and shift the live arm by up to 1.5 s against lockstep; one worker runs them all, in turn.
pytestmark = pytest.mark.xdist_group("station_sessions")
# As fast as possible, the minimum hand-EE distances (one close pass each) are looser than at 1.5x real time:
# 19.7 mm of the tracked hand's seen in five runs (at 1.5x: 10.3 mm); 40 mm, about 2x.
AFAP_MINIMUM_M = 0.04
TOLERANCES = {                          # measure: largest |live - lockstep|
    "total_s": 1.0,                     # s
    "robot_idle_pct": 3.5,              # percentage points
    "human_idle_pct": 2.0,              # percentage points
    "hand_ee_true_mean_m": 0.015,       # m
    "hand_ee_true_min_m": 0.02,         # m (one sample at the closest pass: the most timing-sensitive)
    "hand_ee_tracked_mean_m": 0.015,    # m
    "hand_ee_tracked_min_m": 0.02,      # m
}
# Algorithm 2 on seed 3, not 1: seed 1's participant finishes wp1 at ~21.9 s while the arm passes near wp2 on its way
# to wp1's photo, and takes wp2 next only if the arm is not over it at that instant (the participant gives way to the
# arm). The live arm runs ~0.1-0.6 s from the lockstep one (robot_done_s above), so on a loaded machine the choice
# can flip (wp3 first: every later event 14 s from lockstep, total still 0.5 s): a tipping point of that trial, not a
# drift of the live graph. Seed 3 (and 4-6), four side by side: events within
# 0.11 s, robot photos within 0.78 s (scripts/live_vs_lockstep --side-by-side --trials 3:alg2 4:alg2 5:alg2 6:alg2).
# The suite's live station sessions run one after the other (~50-80 s each): the default run checks each controller
# on one trial per scene; HRC_TEST_LONG=1 adds a second Algorithm 1 trial on Table 1 and two row6 seeds, which are
# reported as skipped otherwise.
LONG = pytest.mark.skipif(not os.environ.get("HRC_TEST_LONG"), reason="a further seed of the same check: set HRC_TEST_LONG=1 to run it")
TRIALS = ((0, "alg1"), (3, "alg2"), pytest.param(2, "alg1", marks=LONG))
# Event times per WP (s, from the session start), live against lockstep: the human's start and end of its task,
# and the robot's photo done. The human's are the participant's own (a tracker frame apart when it never waited
# for the robot); the robot's follow its arm (the live arm moves on the first twist it gets, the lockstep one on
# the step the controller became ready).
# Seen (as fast as possible unless said): human 0.08 s (row6 seed 4), robot 0.60 s (Table 1), 0.93 s (row6 seed 4),
# 1.05 s (Table 1 at 1.5x real time, load ~15); about 2x, the human's bounded by one 2 Hz camera period.
EVENT_TOLERANCES_S = {"human_start_s": 0.5, "human_end_s": 0.5, "robot_done_s": 2.0}


def check_the_baseline(live: dict, lock: dict, launch_log: str) -> None:
    """station.launch algorithm:=2 (the Algorithm 2 trial): the baseline node in place of the four tool nodes drives
    robot_sim and publishes tool/ready for the participant; on both paths it takes the photos in its fixed order, the
    human-constraint WP (2) first, and every other photo only after the participant announced that WP's task done.
    (This was test_station's own 50 s baseline session, on Table 1 as in the file with oracle WPs; here on a
    randomised layout with perception, and the oracle WP source is the fault campaign's.)"""
    assert "process[baseline-" in launch_log
    assert "process[robot_twist-" not in launch_log and "process[human_goal_prediction-" not in launch_log
    for s in (live, lock):
        order = sorted((w["robot_done_s"], w["wp"]) for w in s["workpieces"])
        assert [wp for _, wp in order] == [2, 0, 1, 3], order
        for w in s["workpieces"]:
            if w["wp"] != 2:
                assert w["robot_done_s"] > w["human_end_s"], w
        assert 0.0 < s["robot_idle_pct"] < 100.0 and s["n_true_samples"] > 100 and s["n_tracked_samples"] > 100


@pytest.mark.timeout(600)
@pytest.mark.parametrize(("seed", "arm"), TRIALS)
def test_live_and_lockstep_give_the_same_measures(tmp_path: Path, seed: int, arm: str) -> None:
    if shutil.which("roslaunch") is None:
        pytest.skip("ROS 1 is not installed: run scripts/setup.sh")
    config = study.StudyConfig(CONFIG)
    # The safety layer off on both sides: it scales the arm's speed by the separation from the *tracked* hand, so
    # the live graph's latencies move the session; its own live behaviour is tests/integration/test_safety_node.py's.
    # (2026-12-16, p00_alg1 with it off: live 73.1 s, lockstep 73.9 s of total time on a machine running one niced job;
    # 5.2 s apart in one run beside a full study.)
    cond = study.Condition(ssm=False)
    report = []
    n = 0 if (seed, arm) == TRIALS[0] else 1   # the runner's bag is checked on the first trial only
    spec = study.TrialSpec(seed, arm, 1, (arm,))
    lock = study.run_lockstep_trial(spec, cond, config, max_duration_s=200.0)
    # The runner keeps a bag of every live trial; checked on the first, the others skip rosbag's CPU (~9 s each).
    live = run_live_trial(spec, study.Condition(camera_hz=0.0, ssm=False), config, tmp_path, rtf=0.0, max_duration_s=200.0,
                          record=n == 0)
    assert live["summary"] is not None, (spec.key, live.get("error"), (tmp_path / "live" / spec.key / "launch.log").read_text()[-3000:])
    bag = tmp_path / "live" / spec.key / "session.bag"
    assert (bag.stat().st_size > 100_000) if n == 0 else not bag.exists()
    assert lock["completed"] and live["completed"], spec.key
    a, b = live["summary"], lock["summary"]
    for s in (a, b):
        assert s["precedence_violations"] == 0 and len(s["simultaneous_work_wps"]) == 0, spec.key
    if arm == "alg2":
        check_the_baseline(a, b, (tmp_path / "live" / spec.key / "launch.log").read_text())
    diffs = {k: abs(a[k] - b[k]) for k in TOLERANCES}
    events = study.event_diffs(a, b)
    report.append((spec.key, diffs, events))
    print(f"{spec.key}: " + ", ".join(f"{k} {d:.4f}" for k, d in {**diffs, **events}.items()), flush=True)
    tolerances = {**TOLERANCES, "hand_ee_true_min_m": AFAP_MINIMUM_M, "hand_ee_tracked_min_m": AFAP_MINIMUM_M}
    bad = {k: (a[k], b[k]) for k, d in diffs.items() if d > tolerances[k]}
    bad.update({k: d for k, d in events.items() if d > EVENT_TOLERANCES_S[k]})
    assert not bad, (spec.key, bad, report)


@pytest.mark.timeout(400)
@pytest.mark.parametrize("seed", [3, pytest.param(4, marks=LONG), pytest.param(5, marks=LONG)])
def test_live_as_fast_as_possible_and_lockstep_agree_on_row6(tmp_path: Path, seed: int) -> None:
    """Issue 12's station check on the other scene, on 3 seeds: row6 (six WPs), participant = layout seed, Algorithm 1,
    live as fast as possible with the camera at its 5 Hz (the clock gate keeps every frame causal, so speed does not
    change what the tool sees) against lockstep, with the tolerances above except the minimum hand-EE distance:
    one run of seed 3 (on a machine loaded with another live run and a test suite) gave 24 mm on the true hand's
    minimum, seed 5 28 mm (row6's six WPs give more close passes whose timing decides it); 50 mm here, about 2x.
    Seeds 4 and 5 in one run at load 10-20: total 0.08 / 0.28 s, robot idle 0.07 / 0.70 points, events 0.93 / 0.37 s."""
    if shutil.which("roslaunch") is None:
        pytest.skip("ROS 1 is not installed: run scripts/setup.sh")
    config = study.StudyConfig(CONFIG, scene_name="row6")
    spec = study.TrialSpec(seed, "alg1", 1, ("alg1",))
    lock = study.run_lockstep_trial(spec, study.Condition(ssm=False), config, max_duration_s=250.0)   # SSM off: above
    live = run_live_trial(spec, study.Condition(camera_hz=0.0, ssm=False), config, tmp_path, rtf=0.0, max_duration_s=250.0,
                          record=False)
    assert live["summary"] is not None, (live.get("error"), (tmp_path / "live" / spec.key / "launch.log").read_text()[-3000:])
    assert lock["completed"] and live["completed"]
    a, b = live["summary"], lock["summary"]
    for s in (a, b):
        assert s["precedence_violations"] == 0 and len(s["simultaneous_work_wps"]) == 0
    diffs = {k: abs(a[k] - b[k]) for k in TOLERANCES}
    events = study.event_diffs(a, b)
    print(f"row6 {spec.key}: " + ", ".join(f"{k} {d:.4f}" for k, d in {**diffs, **events}.items()), flush=True)
    tolerances = {**TOLERANCES, "hand_ee_true_min_m": 0.05, "hand_ee_tracked_min_m": 0.05}
    bad = {k: (a[k], b[k]) for k, d in diffs.items() if d > tolerances[k]}
    bad.update({k: d for k, d in events.items() if d > EVENT_TOLERANCES_S[k]})
    assert not bad, (bad, diffs, events)
