"""The prediction's options on whole lockstep sessions (participant -> tracker -> ToolCore -> pybullet JACO2)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from hrc_tool.experiment import study
from hrc_tool.experiment.station_lockstep import run_station_lockstep

CONFIG = Path(__file__).resolve().parents[3] / "catkin_ws/src/hrc_tool/config"


def test_the_raw_hand_mid_reach_costs_participant_3_no_session_time(tmp_path: Path) -> None:
    """Table 1, participant and layout 3, no safety layer, as the study runs it. With reach_window 1 on every reach
    (before its gates) this session took 99.3 s against 74.7 s: after the last task the raw hand's tracker noise,
    on the way home and at rest there, kept making the robot's last WP the human's most likely goal, and the twist
    backed off it for 25 s. With the gates (reach_window only on reaches from a rest away from every WP, outliers
    past reach_gate_m; the default profile's) the session ends as with the evidence's median mid-reach (reach_window
    0), the robot's photos at the same times."""
    config = study.StudyConfig(CONFIG)
    cond = study.Condition()
    scene, nominal = config.scenes(3, cond)
    default = config.tool_params("default", cond)
    assert default.prediction.reach_window == 1
    median = dataclasses.replace(default, prediction=dataclasses.replace(default.prediction, reach_window=0))
    runs = [run_station_lockstep(scene, 3, config.T_base_tracker(), tool, max_duration_s=200.0, nominal_scene=nominal,
                                 cache_dir=tmp_path / name)
            for name, tool in (("median", median), ("default", default))]
    assert all(r.completed for r in runs)
    base, raw = runs
    assert [wp for wp, _ in raw.robot_done] == [wp for wp, _ in base.robot_done]
    for (_, t_raw), (_, t_base) in zip(raw.robot_done, base.robot_done, strict=True):
        assert abs(t_raw - t_base) <= 0.2, (raw.robot_done, base.robot_done)
    assert raw.measures.total_s <= base.measures.total_s + 0.05
