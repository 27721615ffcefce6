"""The fault campaign's sessions: one live station session per fault (or kill plan) and seed, through the
harness (hrc_tool.experiment.harness), with the fault's node beside it (hrc_tool.ros.fault_injector or
hrc_tool.ros.crash_watcher, started as ``python -m``), and the session's result for the verdict
(hrc_tool.experiment.faults). No rospy here: the nodes are child processes; their JSON is read afterwards.

A fault session owns its master (``rosmaster --core`` and ``rosout`` on a free port) so that the injector may
kill and restart it; or, with ``existing_master``, runs on the master of ROS_MASTER_URI as it is. A kill-plan
session runs on roslaunch's own master, at real time (the respawn times are compared with the real arm's).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from hrc_tool.experiment.faults import CampaignConfig, Fault, plan_row, respawns
from hrc_tool.experiment.harness import LiveSession, WallBudget, read_summary

# A fault session's wall budget: its sim timeout at 1.5x, at most as slow as a quarter of real time, + 90 s start-up.
FAULT_BUDGET = WallBudget(slowdown=1.5, startup_s=90.0, min_rtf=0.25, fast_rtf=0.25)
# A kill-plan session's (at real time): 3x its sim timeout + 60 s.
PLAN_BUDGET = WallBudget(slowdown=3.0, startup_s=60.0)
LAUNCH_STOP_WAIT_S = 15.0   # s wall after SIGINT before SIGKILL: the launch (roslaunch stops its nodes)
NODE_STOP_WAIT_S = 10.0     # s wall: the injector or watcher (it writes its JSON on the way out)


def run_fault_session(fault: Fault, seed: int, args: Sequence[str], timeout_s: float, rtf: float, workdir: Path,
                      cfg: CampaignConfig, existing_master: bool = False, config_dir: Path | None = None) -> dict[str, Any]:
    """One fault session: station.launch (``real_time_factor``, ``args``, ``seed``, ``timeout``, ``summary_file``)
    and the injector; the result has the injector's JSON (``inject``), roslaunch's output and restart count per
    node (``launch_log``, ``respawns``), session_monitor's ``summary`` and an ``error`` when something failed."""
    start = time.monotonic()
    n = len(list(workdir.glob("launch_*.log")))
    session = LiveSession(workdir / f"ros_{{port}}_{n}", master="existing" if existing_master else "rosmaster",
                          stop_wait_s=LAUNCH_STOP_WAIT_S)
    session.start_master()
    tag = f"{session.port}_{n}"
    summary, injected = workdir / f"summary_{tag}.json", workdir / f"inject_{tag}.json"
    result: dict[str, Any] = {"fault": fault.name, "seed": seed, "port": session.port,
                              "ros_home": "" if existing_master else session.env.get("ROS_HOME", "")}
    node = [sys.executable, "-m", "hrc_tool.ros.fault_injector", json.dumps(asdict(fault)), str(injected)]
    with session:
        launch = session.roslaunch("hrc_tool", "station.launch",
                                   [f"real_time_factor:={rtf}", *args, f"seed:={seed}", f"timeout:={timeout_s}",
                                    f"summary_file:={summary}"], workdir / f"launch_{tag}.log")
        injector = session.popen([*node, *([str(config_dir)] if config_dir else [])], workdir / f"inject_{tag}.log",
                                 stop_wait_s=NODE_STOP_WAIT_S)
        if not session.wait(launch, FAULT_BUDGET.seconds(timeout_s, rtf)):
            result["error"] = "the launch did not end within its wall bound (killed)"
        session.stop_one(injector)
        doc = json.loads(injected.read_text()) if injected.exists() else {}
        if doc.get("new_master_pid"):   # the injector's restarted master: not a child of this session
            try:
                os.kill(int(doc["new_master_pid"]), signal.SIGINT)
            except ProcessLookupError:
                pass
    result["wall_s"] = time.monotonic() - start
    result["inject"] = doc
    result["launch_log"] = (workdir / f"launch_{tag}.log").read_text(errors="replace")
    result["respawns"] = respawns(result["launch_log"])
    s = read_summary(summary)
    if s is not None:
        result["summary"] = s
    else:
        result.setdefault("error", "no summary from session_monitor (the launch ended without one)")
    return result


def run_plan_session(plan: str, args: Sequence[str], timeout_s: float, workdir: Path,
                     config_dir: Path | None = None) -> dict[str, Any]:
    """One kill-plan session: station.launch (``args``, ``timeout``, ``summary_file``) on its own master and the
    watcher; the result has the watcher's JSON (``watch``), session_monitor's ``summary`` and an ``error``."""
    session = LiveSession(workdir / "ros_{port}", master="launch", stop_wait_s=LAUNCH_STOP_WAIT_S)
    session.start_master()
    port, home = session.port, session.ros_home
    summary, watched = workdir / f"summary_{port}.json", workdir / f"watch_{port}.json"
    start = time.monotonic()
    result: dict[str, Any] = {"port": port, "ros_home": str(home)}
    node = [sys.executable, "-m", "hrc_tool.ros.crash_watcher", plan, str(watched), *([str(config_dir)] if config_dir else [])]
    with session:
        launch = session.roslaunch("hrc_tool", "station.launch", [*args, f"timeout:={timeout_s}", f"summary_file:={summary}"],
                                   workdir / f"launch_{port}.log")
        watcher = session.popen(node, workdir / f"watch_{port}.log", stop_wait_s=NODE_STOP_WAIT_S)
        if not session.wait(launch, PLAN_BUDGET.seconds(timeout_s)):
            result["error"] = "launch did not end"
        session.stop_one(watcher)
    result["wall_s"] = time.monotonic() - start
    result["watch"] = json.loads(watched.read_text()) if watched.exists() else {}
    s = read_summary(summary)
    if s is not None:
        result["summary"] = s
    else:
        result.setdefault("error", f"no summary (see {workdir / f'launch_{port}.log'})")
    return result


def run_plans(plans: Sequence[str], seeds: Sequence[int], station: Sequence[str], timeout_s: float, workdir: Path,
              cfg: CampaignConfig, progress: Callable[[Any], Any] = iter) -> list[dict[str, Any]]:
    """Every (plan, seed) session, seeds outermost; each result with its ``plan``, ``seed`` and ``row``
    (hrc_tool.experiment.faults.plan_row). ``progress`` wraps the run list (e.g. tqdm)."""
    out = []
    for plan, seed in progress([(p, s) for s in seeds for p in plans]):
        r = run_plan_session(plan, [*station, f"seed:={seed}"], timeout_s, workdir)
        out.append({"plan": plan, "seed": seed, **r, "row": plan_row(r, cfg)})
    return out
