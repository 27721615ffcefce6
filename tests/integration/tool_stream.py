"""A recorded input stream of the tool and its lockstep replay through ToolCore.

The stream: a simulated participant's tracked hand (30 Hz, Kinect-like noise, stamped), the scene's
statics (WP poses, the goal-pose generator's robot goal poses, constraints, T_min), a fixed EE pose at
100 Hz, and goal_done events chosen by a simple rule (a WP possible for 1 s is reported done), all on
one sim-time axis. The same stream drives the four live nodes (core_stream_driver.py) and ToolCore.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hrc_calibration.extrinsics import load_extrinsics
from hrc_common.geometry import quat_from_rpy, yaw_of_quats
from hrc_tool.experiment.lockstep import record_lockstep
from hrc_tool.human.population import participant_scene, scale_task_times
from hrc_tool.human.tracking import process_frame
from hrc_tool.robot.goal_poses import candidate_arrays, scene_goal_poses
from hrc_tool.sim.layout import load_station_scene
from hrc_tool.tool.core import ToolCore, ToolInputs, ToolParams

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "catkin_ws/src/hrc_tool/config"
TRACKER = load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child
EE_XYZ = [0.3, 0.0, 0.35]
EE_QUAT = quat_from_rpy(np.pi, 0.0, 0.0).tolist()
CYCLE_S = 0.01
DONE_AFTER_S = 1.0
OFFSET_S = 2.0   # the live replay's sim time of stream time 0 (warm-up before it)
TAIL_S = 1.0     # the stream ends this long after its last goal_done once every WP is done


def tracker_stamp(t: float) -> float:
    """The hand sample's stamp as the live tool sees it: OFFSET_S + t through a ROS Time (nanoseconds,
    truncated), so that lockstep and live predictors compute from bit-identical times."""
    secs = int(OFFSET_S + t)
    nsecs = int((OFFSET_S + t - secs) * 1e9)
    return float(secs) + float(nsecs) / 1e9


def tool_config() -> dict[str, Any]:
    """The default profile with tracker-stamped hand timing (so both paths compute identical beliefs)."""
    config = yaml.safe_load((CONFIG / "tool.yaml").read_text())
    config["human_goal_prediction"]["hand_time_source"] = "stamp"
    return config


def make_stream(scene_name: str, layout_seed: int, seed: int, task_time_scale: float = 0.1) -> dict[str, Any]:
    scene = load_station_scene(CONFIG / f"scenes/{scene_name}.yaml", layout_seed)
    pscene = scale_task_times(participant_scene(scene, TRACKER), task_time_scale)
    _, _, steps = record_lockstep(pscene, seed, max_duration_s=120.0)
    hands = []
    for step in steps:
        _, hand, _, _ = process_frame(step.frame, TRACKER)
        if hand is not None:
            # +0.1 s: a tracker stamp of 0 is refused as "missing" (hand_time_source stamp)
            hands.append([round(float(step.time_s) + 0.1, 6), [float(v) for v in hand.xyz_base]])
    goals = [candidate_arrays(c) for c in scene_goal_poses(scene)]
    stream: dict[str, Any] = {
        "scene": f"{scene_name}/{layout_seed}/{seed}",
        "wp_xyz": scene.wp_positions().tolist(),
        "wp_quat": scene.wp_quaternions().tolist(),
        "goal_poses": [[xyz.tolist(), q.tolist()] for xyz, q in goals],
        "constraints": scene.constraints().tolist(),
        "t_min": [float(t.min_s) for t in pscene.task_times],
        "hands": hands,
        "end_s": hands[-1][0] + 2.0,
        "goal_done": [],
    }
    # goal_done by rule, from a first lockstep pass: a WP possible for DONE_AFTER_S is reported done.
    stream["goal_done"] = _done_schedule(stream)
    # Once every WP is done the tool's outputs stop changing (no possible goal, zero twist) while the participant
    # finishes its own tasks: row6 seed 3's last goal_done is at 7.0 s of 18.2. The live replay runs at half real
    # time, so that tail cost ~20 s of wall time there and tested only zeros: the stream ends TAIL_S after it.
    if len({j for _, j in stream["goal_done"]}) == len(stream["wp_xyz"]):
        stream["end_s"] = min(stream["end_s"], round(stream["goal_done"][-1][0] + TAIL_S, 6))
        stream["hands"] = [h for h in hands if h[0] <= stream["end_s"]]
    return stream


def _done_schedule(stream: dict[str, Any]) -> list[list[float]]:
    core = ToolCore(ToolParams.from_config(tool_config()))
    possible_since: dict[int, float] = {}
    done: list[list[float]] = []
    pending: list[int] = []
    for now, out in _replay(core, stream, extra_done=lambda t: list(pending)):
        pending.clear()
        if out.goals is None:
            continue
        for j in out.goals.possible:
            possible_since.setdefault(j, now)
            # At most one event per 0.1 s: two in one cycle may be taken in one or in two cycles live.
            spaced = not done or now - done[-1][0] >= 0.1 - 1e-9
            if spaced and now - possible_since[j] >= DONE_AFTER_S and all(d[1] != j for d in done):
                done.append([round(now, 6), j])
                pending.append(j)
    return done


def _replay(core: ToolCore, stream: dict[str, Any], extra_done=None):
    hands = stream["hands"]
    done = sorted(stream["goal_done"])
    k_hand, k_done = 0, 0
    n = int(round(stream["end_s"] / CYCLE_S))
    statics = ToolInputs(workpieces_xyz=np.array(stream["wp_xyz"]), workpieces_yaw=yaw_of_quats(np.array(stream["wp_quat"])),
                         goal_poses=[(np.array(x), np.array(q)) for x, q in stream["goal_poses"]],
                         constraints=stream["constraints"], min_task_time_s=stream["t_min"])
    core.step(0.0, statics)
    for i in range(1, n + 1):
        now = round(i * CYCLE_S, 6)
        inputs = ToolInputs(ee_pose=(np.array(EE_XYZ), np.array(EE_QUAT)))
        while k_hand < len(hands) and hands[k_hand][0] <= now + 1e-9:
            inputs.hands.append((np.array(hands[k_hand][1]), tracker_stamp(hands[k_hand][0])))
            k_hand += 1
        while k_done < len(done) and done[k_done][0] <= now + 1e-9:
            inputs.goal_done.append(int(done[k_done][1]))
            k_done += 1
        if extra_done is not None:
            inputs.goal_done += extra_done(now)
        yield now, core.step(now, inputs)


def lockstep_timeline(stream: dict[str, Any]) -> dict[str, list]:
    """ToolCore on the stream: possible-goal states (time, possible, constraints, done) and twists (time, twist)."""
    core = ToolCore(ToolParams.from_config(tool_config()))
    goals, twists = [], []
    for now, out in _replay(core, stream):
        if out.goals is not None:
            goals.append([now, list(out.goals.possible), out.goals.constraints.tolist(), out.goals.done.tolist()])
        twists.append([now, out.twist.twist.tolist()])
    return {"goals": goals, "twist": twists}


def changes(goals: list[list]) -> list[list]:
    """The possible-goal timeline reduced to its changes: [time, possible, constraints, done] when any changes."""
    out: list[list] = []
    for row in goals:
        if not out or row[1:] != out[-1][1:]:
            out.append(row)
    return out


def save(stream: dict[str, Any], path: Path) -> Path:
    path.write_text(json.dumps(stream))
    return path
