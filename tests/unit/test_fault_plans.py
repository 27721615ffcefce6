"""The fault campaign's configuration (config/faults.yaml, the consumers' timeouts) and its kill plans
(hrc_tool.experiment.faults: parse_plan, plan_row, plan_ok, plan_table)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from hrc_tool.experiment.faults import (
    CONFIG_DIR,
    DEFAULT_PLANS,
    CampaignConfig,
    FaultConfigError,
    consumer_timeouts,
    parse_plan,
    plan_ok,
    plan_row,
    plan_table,
)


def test_the_package_config_loads_with_the_consumers_own_timeouts() -> None:
    cfg = CampaignConfig.load()
    # safety.yaml: hand, joints, twist 0.2 s; tool.yaml robot_twist: EE pose 0.2 s, belief, goals, stop 0.5 s
    assert cfg.stale_timeouts_s == {"/human/skeleton": 0.2, "/joint_states": 0.2, "/robot/twist_stamped": 0.2,
                                    "/robot/ee_pose_stamped": 0.2, "/human/goal_belief": 0.5,
                                    "/robot/possible_goals": 0.5, "/robot/stop": 0.5}
    assert cfg.respawn_wait_s == 60.0 and cfg.still_mps == 0.001 and cfg.crash_loop_restarts == 3
    assert isinstance(cfg.crash_loop_restarts, int)


def _copy_config(tmp_path: Path) -> Path:
    for name in ("faults.yaml", "safety.yaml", "tool.yaml"):
        shutil.copy(CONFIG_DIR / name, tmp_path / name)
    return tmp_path


def test_a_changed_consumer_timeout_is_what_the_campaign_measures_against(tmp_path: Path) -> None:
    d = _copy_config(tmp_path)
    (d / "safety.yaml").write_text((d / "safety.yaml").read_text().replace("joints_timeout_s: 0.2", "joints_timeout_s: 0.35"))
    assert consumer_timeouts(d)["/joint_states"] == 0.35


@pytest.mark.parametrize(("line", "why"), [
    ("  respawn_wait: 60.0\n", "unknown key faults.respawn_wait"),
    ("  poll_s: -0.005\n", "faults.poll_s = -0.005"),
    ("  still_mps: .nan\n", "faults.still_mps"),
    ("  crash_loop_restarts: 2.5\n", "whole number"),
    ("  write_period_s: fast\n", "faults.write_period_s = 'fast'"),
])
def test_a_bad_faults_yaml_names_the_key(tmp_path: Path, line: str, why: str) -> None:
    d = _copy_config(tmp_path)
    (d / "faults.yaml").write_text((d / "faults.yaml").read_text() + line)
    with pytest.raises(FaultConfigError, match=why):
        CampaignConfig.load(d)


def test_a_missing_consumer_timeout_names_its_file(tmp_path: Path) -> None:
    d = _copy_config(tmp_path)
    (d / "tool.yaml").write_text((d / "tool.yaml").read_text().replace("  stop_timeout_s: 0.5", "  stop_timeout: 0.5"))
    with pytest.raises(FaultConfigError, match=r"tool.yaml: robot_twist.stop_timeout_s = None"):
        consumer_timeouts(d)


def test_parse_plan_sorts_by_time_and_refuses_bad_items() -> None:
    assert parse_plan("robot_twist@20, perception@10") == [("perception", 10.0), ("robot_twist", 20.0)]
    for plan in DEFAULT_PLANS:
        assert parse_plan(plan)
    for bad in ("safety@10", "robot_goal", "robot_goal@", "robot_goal@soon", "robot_goal@-1", "robot_goal@nan"):
        with pytest.raises(ValueError, match="bad kill"):
            parse_plan(bad)


def _watch(**kw) -> dict:
    doc = {"kills": [], "violations": 0, "stalled": [], "goals": [], "constraints": [1, 2], "t_min": [10.0, 10.0], "t0": 2.0}
    doc.update(kw)
    return doc


def test_plan_row_timer_restarted_and_kept_and_stalls() -> None:
    # WP 0 robot-constraint timer 6.0 s at t = 19.9, killed at 20.0, back 1.0 s later: window (20, 22).
    kill = {"node": "robot_goal", "planned": 18.0, "t": 20.0, "respawn_s": 1.0, "error": ""}
    restarted = _watch(kills=[kill], goals=[[19.9, [6.0, 0.0], [1, 2], [0]], [20.5, [4.4, 0.0], [1, 2], [0]],
                                            [21.5, [5.0, 0.0], [1, 2], [0]]],
                       stalled=[{"wp": 1, "t": 42.5}])
    row = plan_row({"summary": {"complete": True, "total_s": 80.0, "workpieces": []}, "watch": restarted})
    # 4.4 < 6.0 - 1.5: restarted; the stall at 42.5 s is 40.5 s after the first /clock (2.0)
    assert row["notes"] == ["robot_goal@18: WP 0 timer restarted (6.0 -> 4.4 s)", "WP 1 stalled at 40.5 s"]
    assert row["completed"] and row["total_s"] == 80.0 and row["respawn"] == [("robot_goal", 1.0)]
    kept = _watch(kills=[kill], goals=[[19.9, [6.0, 0.0], [1, 2], [0]], [20.5, [4.6, 0.0], [1, 2], [0]]])
    assert plan_row({"summary": {"complete": True}, "watch": kept})["notes"] == ["robot_goal@18: WP 0 timer kept (6.0 -> 4.6 s)"]
    # after the window (t >= 22.0) a low timer is not the kill's
    late = _watch(kills=[kill], goals=[[19.9, [6.0, 0.0], [1, 2], [0]], [22.0, [0.1, 0.0], [1, 2], [0]]])
    assert plan_row({"summary": {"complete": True}, "watch": late})["notes"] == ["robot_goal@18: WP 0 timer kept (6.0 -> 6.0 s)"]


def test_plan_ok_needs_complete_no_violation_and_every_node_back() -> None:
    good = plan_row({"summary": {"complete": True, "total_s": 70.0},
                     "watch": _watch(kills=[{"node": "perception", "planned": 10, "t": 12.0, "respawn_s": 2.1, "error": ""}])})
    assert plan_ok(good)
    assert not plan_ok({**good, "respawn": [("perception", None)]})
    assert not plan_ok({**good, "violations": 1})
    assert not plan_ok({**good, "completed": False})
    assert not plan_ok({**good, "early": ["WP 0 robot goal at 3.0 s"]})
    text = plan_table([("perception@10", 0, good)])
    assert "| `perception@10` | 0 | yes | 70.0 | 0 | perception 2.1 | - |" in text.splitlines()
