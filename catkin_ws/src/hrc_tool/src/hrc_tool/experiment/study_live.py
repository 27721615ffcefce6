"""One study trial on the live ROS graph: ``roslaunch hrc_tool station.launch`` on its own master (a free
port, its own ROS_HOME: hrc_tool.experiment.harness), the same plan entry and condition as the lockstep trial (hrc_tool.experiment.study),
session_monitor's summary JSON as the measures and a bag of the session (``record:=true``).

No rospy here: the station is a child process, and this module reads only what it writes (the launch's
output for progress, the summary file). Kept per trial in ``live/<key>/``: ``summary.json``, ``session.bag``,
``launch.log``; the trial record (``trials/<key>.json``) is written by the caller, as for lockstep.

Only the camera rate of the live path is the scene's (5 Hz of sim time, what sim_camera delivers at the
machine's speed); the lockstep path's ``camera_hz`` does not apply. Sweeps of the photo hold, task times and
robot speed are lockstep-only (a live sweep needs config files per point; not needed for the report).
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from hrc_tool.experiment.harness import LiveSession, WallBudget, read_summary
from hrc_tool.experiment.study import ARMS, Condition, Progress, StudyConfig, TrialSpec, trial_header

_ROBOT_DONE = re.compile(r"robot_sim: .* done at t = ([0-9.]+) s")
_HUMAN_DONE = re.compile(r"task_completed \S+ \(.*\) at ([0-9.]+) s")
_STARTED = re.compile(r"session of \S+ started at t = ([0-9.]+) s")


# Wall budget: the sim timeout at a third of real time (as fast as possible: as at real time), + start-up.
WALL_BUDGET = WallBudget(slowdown=3.0, startup_s=90.0)
STOP_WAIT_S = 20.0   # s wall after SIGINT: a clean roslaunch shutdown closes the bag


def live_args(spec: TrialSpec, cond: Condition, rtf: float, timeout_s: float, trial_dir: Path,
              extra: Sequence[str] = (), record: bool = True) -> list[str]:
    """station.launch args of one trial. As fast as possible (rtf <= 0) or faster than real time, prediction
    times the hand by the tracker's stamps (``hand_time_source:=stamp``): timed on arrival, the bursts a
    starved CPU makes look like fast motion and stall Algorithm I; at real time the default (the paper's
    receipt time) is kept."""
    if cond.photo_hold_s != 1.0 or cond.task_time_scale != 1.0 or cond.robot_speed_scale != 1.0:
        raise ValueError("live trials run the station's configuration: sweeps are lockstep-only")
    args = [f"algorithm:={spec.algorithm}", f"seed:={spec.participant}", f"randomise_seed:={spec.participant}",
            f"real_time_factor:={rtf:g}", f"timeout:={timeout_s:g}", f"summary_file:={trial_dir / 'summary.json'}",
            f"ssm:={str(cond.ssm).lower()}"]
    if record:
        args += ["record:=true", f"bag:={trial_dir / 'session.bag'}"]
    if spec.algorithm == 1:
        args.append(f"tool_profile:={spec.profile}")
        if rtf != 1.0:
            args.append("hand_time_source:=stamp")
    else:
        arm = ARMS[spec.arm]
        config = Path(__file__).resolve().parents[3] / "config" / f"{arm.baseline}.yaml"
        if arm.overrides:   # a variant: its file's block with the arm's rules, written beside the trial's records
            doc = yaml.safe_load(config.read_text())
            doc["baseline"].update(dict(arm.overrides))
            trial_dir.mkdir(parents=True, exist_ok=True)
            config = trial_dir / "baseline.yaml"
            config.write_text(yaml.safe_dump(doc, sort_keys=False))
        if arm.baseline != "baseline" or arm.overrides:
            args.append(f"baseline_config:={config}")
    return [*args, *extra]


def run_live_trial(spec: TrialSpec, cond: Condition, config: StudyConfig, out_dir: Path, rtf: float = 1.0,
                   max_duration_s: float = 240.0, progress: Progress | None = None,
                   extra_args: Sequence[str] = (), record: bool = True) -> dict[str, Any]:
    """One trial through the live graph; its record (as ``run_lockstep_trial``'s, ``mode`` "live"). ``record``
    False: no bag (the runner always keeps one; a test that compares measures only can save rosbag's CPU)."""
    trial_dir = out_dir / "live" / spec.key
    if trial_dir.exists():
        shutil.rmtree(trial_dir)     # an interrupted attempt: its bag and log are not this trial's
    trial_dir.mkdir(parents=True)
    args = live_args(spec, cond, rtf, max_duration_s, trial_dir, extra_args, record)
    if config.scene_name != "table1":
        args.append(f"scene_name:={config.scene_name}")
    wall_budget = WALL_BUDGET.seconds(max_duration_s, rtf)
    start_t, human_done, robot_done, sim_t = None, 0, 0, 0.0
    w0 = time.monotonic()
    session = LiveSession(trial_dir / "ros_home", master="launch", log_dir=None, stop_wait_s=STOP_WAIT_S)
    session.start_master()
    with open(trial_dir / "launch.log", "w") as log, session:
        # errors="replace": a node dying at shutdown can leave raw bytes on the shared stdout, which must not
        # end the trial's reader (and lose its summary).
        proc = session.roslaunch("hrc_tool", "station.launch", args, subprocess.PIPE, text=True, errors="replace", bufsize=1)
        assert proc.stdout is not None
        watchdog = threading.Timer(wall_budget, session.stop_one, (proc,))   # a launch that never ends is ended
        watchdog.start()
        try:
            for line in proc.stdout:
                log.write(line)
                if (m := _ROBOT_DONE.search(line)) is not None:
                    robot_done, sim_t = robot_done + 1, float(m.group(1))
                elif (m := _HUMAN_DONE.search(line)) is not None:
                    human_done, sim_t = human_done + 1, float(m.group(1))
                elif (m := _STARTED.search(line)) is not None:
                    start_t = float(m.group(1))
                else:
                    continue
                if progress is not None:
                    progress(sim_t, human_done, robot_done)
            proc.wait()
        finally:
            watchdog.cancel()
    timed_out = time.monotonic() - w0 >= wall_budget
    wall = time.monotonic() - w0
    doc = trial_header(spec, cond, "live", config)
    doc.update(live_args=args, rtf_setting=rtf, wall_s=wall, max_duration_s=max_duration_s,
               files={"summary": f"live/{spec.key}/summary.json", "bag": f"live/{spec.key}/session.bag" if record else None,
                      "log": f"live/{spec.key}/launch.log"})
    summary = read_summary(trial_dir / "summary.json")
    if summary is None:
        doc.update(completed=False, error="no summary (see launch.log)" + (" - wall budget exceeded" if timed_out else ""),
                   summary=None, sim_end_s=math.nan, start_s=start_t, rtf=math.nan)
        return doc
    start = start_t if start_t is not None else 0.0
    end = start + float(summary["total_s"])
    doc.update(completed=bool(summary["complete"]), summary=summary, start_s=start, sim_end_s=end,
               rtf=end / wall if wall > 0 else math.nan)
    shutil.rmtree(trial_dir / "ros_home", ignore_errors=True)   # rosout logs: launch.log has the output
    return doc

