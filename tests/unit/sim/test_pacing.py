"""robot_sim's loop timing (hrc_tool.sim.pacing) on hand-computed schedules."""

from __future__ import annotations

import pytest

from hrc_tool.sim.pacing import MAX_LAG_S, Pacer, Periodic, StepSchedule


def test_real_time_sleeps_until_the_step_is_due() -> None:
    pacer = Pacer(1.0, wall0_s=100.0)
    assert pacer.due_wall_s(0.5) == 100.5
    assert pacer.sleep_s(0.01, wall_now_s=100.004) == pytest.approx(0.006)   # 100.01 - 100.004
    assert pacer.sleep_s(0.02, wall_now_s=100.02) == 0.0                     # exactly due: step at once


def test_half_and_double_real_time() -> None:
    slow = Pacer(0.5, wall0_s=10.0)      # 1 s of sim time takes 2 s of wall time
    assert slow.due_wall_s(1.0) == 12.0
    assert slow.sleep_s(1.0, wall_now_s=11.5) == pytest.approx(0.5)
    fast = Pacer(2.0, wall0_s=10.0)      # 1 s of sim time in 0.5 s
    assert fast.due_wall_s(1.0) == 10.5
    assert fast.sleep_s(1.0, wall_now_s=10.25) == pytest.approx(0.25)


def test_as_fast_as_possible_never_sleeps_and_has_no_due_time() -> None:
    for rtf in (0.0, -1.0):
        pacer = Pacer(rtf, wall0_s=0.0)
        assert not pacer.paced
        assert pacer.due_wall_s(5.0) is None
        assert pacer.sleep_s(5.0, wall_now_s=0.0) == 0.0


def test_a_little_behind_catches_up_far_behind_moves_the_origin() -> None:
    pacer = Pacer(1.0, wall0_s=0.0)
    assert pacer.sleep_s(1.0, wall_now_s=1.3) == 0.0      # 0.3 s late: origin kept, the next steps catch up
    assert pacer.wall0_s == 0.0
    assert pacer.sleep_s(2.0, wall_now_s=3.0) == 0.0      # 1.0 s late > MAX_LAG_S: sim 2.0 is now due at wall 3.0
    assert MAX_LAG_S == 0.5
    assert pacer.wall0_s == pytest.approx(1.0)
    assert pacer.due_wall_s(2.01) == pytest.approx(3.01)   # paced from there, no burst
    assert pacer.sleep_s(2.01, wall_now_s=3.0) == pytest.approx(0.01)


def test_restart_makes_sim_time_zero_due_now() -> None:
    pacer = Pacer(1.0, wall0_s=0.0)
    pacer.restart(42.0)     # robot_sim waited for the camera's first frame
    assert pacer.due_wall_s(0.01) == pytest.approx(42.01)


def test_periodic_is_due_at_the_first_step_past_its_time_then_one_period_after_that_step() -> None:
    every = Periodic(0.02)  # 50 Hz on a 100 Hz loop
    steps = [0.01 * k for k in range(1, 8)]
    assert [every.due(t) for t in steps] == [True, False, True, False, True, False, True]
    jittery = Periodic(0.03, next_s=0.0)     # the next time is counted from the step, not from the plan
    assert [jittery.due(t) for t in (0.0, 0.02, 0.035, 0.06, 0.065, 0.07)] == [True, False, True, False, True, False]
    with pytest.raises(ValueError):
        Periodic(0.0)


def test_step_schedule_tf_at_its_rate_and_the_gate_report_every_ten_seconds() -> None:
    # Binary-exact times (dt 1/8 s, tf every 1/4 s), so the hand count is exact.
    schedule = StepSchedule(tf_period_s=0.25)
    outs = [schedule.at(k * 0.125) for k in range(1, 161)]   # 20 s of sim time at 8 Hz
    tf_steps = [k for k, o in enumerate(outs, 1) if o.tf]
    assert tf_steps == list(range(1, 161, 2))               # 0.125, 0.375, ...: every other step
    report_steps = [k for k, o in enumerate(outs, 1) if o.gate_report]
    assert report_steps == [80, 160]                         # t = 10.0 s and t = 20.0 s


def test_step_schedule_counts_the_period_from_the_step_so_rounding_can_delay_one_step() -> None:
    # 100 Hz steps, 50 Hz tf: 0.07 + 0.02 = 0.09000000000000001 > 0.09, so the fifth tf waits one more step.
    schedule = StepSchedule(tf_period_s=0.02)
    tf_steps = [k for k in range(1, 12) if schedule.at(k * 0.01).tf]
    assert tf_steps == [1, 3, 5, 7, 10]
