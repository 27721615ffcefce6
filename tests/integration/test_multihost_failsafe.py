"""The safety layer when the tracker's host fails: its link goes down mid-session, or its clock is off.

* **Link down** (network namespaces, hrc_tool.experiment.netns.Lab): the simulated participant (the tracker) on
  host ``tracker``; the master, robot_sim, the tool, the safety layer and the session monitor on ``robot``. A
  recorder on ``robot`` pulls the tracker's cable mid-session and plugs it back in later. Within hand_timeout_s
  plus one status period of the cable going, safety/status says ``no_human`` and robot_sim is sent a zero twist
  (the EE stays where it is) for as long as the tracker is unseen, every WP is blocked and no photo is taken;
  the robot host's nodes keep running (the same PIDs, robot_twist still publishing); once the link is back the
  skeletons arrive again, the arm moves again and the session completes without a precedence violation. With
  HRC_TEST_LONG=1 also during a robot-constraint WP's task, where the outage leaves Algorithm I's timer short and
  robot_goal's accept_task_done recovery frees the WP. Skipped where namespaces cannot be made.
* **Clock off** (one roscore, safety.launch, real time): a tracker host whose clock is off stamps its skeletons
  with that clock. Ahead by more than FUTURE_TOLERANCE_S: zero twist, ``future_stamp``; behind by more than
  hand_timeout_s: zero twist, ``no_human``; on time again: the twist passes again.

Expected times from config/safety.yaml (hand_timeout_s, status_rate_hz) and config/sim.yaml (hold_s).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from multihost_hosts import start_tracker_participant
from test_multihost import HOSTS, SCENES, _log_with, _prefix, _start_master  # this directory is on sys.path

from hrc_common.errors import HrcError
from hrc_common.yaml_io import read_yaml
from hrc_tool.experiment.harness import LiveSession
from hrc_tool.experiment.netns import Lab, unavailable

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parents[1] / "catkin_ws/src/hrc_tool/config"
SAFETY = read_yaml(CONFIG / "safety.yaml", HrcError)["safety"]
SIM = read_yaml(CONFIG / "sim.yaml", HrcError)["robot_sim"]
HOLD_S = float(SIM["hold_s"])
STOP_RAMP_S = float(SIM["max_linear_mps"]) / float(SIM["max_linear_accel_mps2"])   # s, robot_sim from full speed to rest
HAND_TIMEOUT_S = float(SAFETY["hand_timeout_s"])
STATUS_PERIOD_S = 1.0 / float(SAFETY["status_rate_hz"])
ROBOT_NODES = ["/robot_sim", "/safety", "/robot_twist", "/robot_goal", "/robot_stop", "/human_goal_prediction",
               "/session_monitor"]
HOLD_REASONS = {"no_human", "stale_joints"}   # the zero twists of an unseen human (stale joints are checked first)
NETNS = unavailable()


def _first(rows, pred, after: float):
    return next((r for r in rows if r[0] > after and pred(r)), None)


def _link_down_session(tmp_path: Path, down_on_wps: list[int], down_after_s: float, outage_s: float,
                       tool_config: Path | None = None) -> tuple[dict, dict]:
    """Table 1, participant seed 3 on ``tracker``, the rest on ``robot`` (the WPs from the simulator: the camera
    and perception are not what this is about); the recorder pulls the tracker's cable ``down_after_s`` (sim) into
    the human's first task on one of ``down_on_wps``, for ``outage_s``. ``tool_config``: the tool's YAML (its own
    tool.launch) instead of station.launch's. Returns the record and the session's summary."""
    scene = SCENES / "table1.yaml"
    session = LiveSession(tmp_path / "home", master="existing", base_env={**os.environ, "ROS_MASTER_URI": "http://127.0.0.1:1"})
    session.start_master()
    summary, record = tmp_path / "summary.json", tmp_path / "record.json"
    with Lab(HOSTS, prefix=_prefix() + "f") as lab:
        try:
            port = _start_master(lab, session, tmp_path)
            robot_env = lab.ros_env("robot", "robot", port, session.env)
            robot_env["ROS_HOME"] = str(tmp_path / "home_robot")
            own_tool = [] if tool_config is None else ["tool:=false"]
            session.popen(lab.exec_cmd("robot", ["roslaunch", "hrc_tool", "station.launch", f"scene:={scene}",
                                                 "workpieces_source:=oracle", "camera:=false", "human:=none", "ssm:=true",
                                                 "wait_for_tool:=true", "real_time_factor:=2.0", f"summary_file:={summary}",
                                                 *own_tool]),
                          tmp_path / "robot_host.log", env=robot_env)
            if tool_config is not None:
                session.popen(lab.exec_cmd("robot", ["roslaunch", "hrc_tool", "tool.launch", f"config:={tool_config}"]),
                              tmp_path / "robot_tool.log", env=robot_env)
            start_tracker_participant(lab, session, port, tmp_path, scene)
            cfg = {"down_on_wps": down_on_wps, "down_after_s": down_after_s, "outage_s": outage_s,
                   "down_cmd": lab.link_cmd("tracker", up=False), "up_cmd": lab.link_cmd("tracker", up=True),
                   "nodes": ROBOT_NODES}
            recorder = session.popen(lab.exec_cmd("robot", [sys.executable, str(HERE / "multihost_failsafe_driver.py"),
                                                            str(record), json.dumps(cfg)]),
                                     tmp_path / "recorder.log", env=robot_env)
            log = _log_with(tmp_path / "robot_host.log", "session complete", 420.0)
            session.stop_one(recorder)
        finally:
            session.stop()
    assert "session complete" in log, log[-3000:]
    return json.loads(record.read_text()), json.loads(summary.read_text())


def _wps(robot_constraint: bool) -> list[int]:
    """The scene's WPs with (or without) a robot constraint, scene order."""
    wps = read_yaml(SCENES / "table1.yaml", HrcError)["workpieces"]
    return [j for j, w in enumerate(wps) if (w["constraint"] == "robot") == robot_constraint]


def _check_hold(r: dict) -> str:
    """The arm held from hand_timeout_s (+ one status period) after the cable went until the tracker is seen
    again, no photo meanwhile, the nodes still running, moving again after; returns what was measured."""
    m = r["marks"]
    assert not r["cmd_errors"], r["cmd_errors"]
    t_down, t_up = m["down"], m["up"]
    status, safe, skel, done, ee = r["status"], r["safe"], r["skeleton"], r["done"], r["ee"]
    # Before the cable goes the tracker is seen: skeletons arrive and the arm is not held for the human.
    assert any(t_down - 2.0 < t <= t_down for t, _ in skel)
    # No skeleton made after the pull arrives while the cable is out (the tracker's clock is this host's /clock, so
    # its stamps are never ahead of it); the newest that made it across is the last one seen.
    assert not [stamp for t, stamp in skel if t < t_up and stamp > m["down_done"]]
    last_skel = max(stamp for t, stamp in skel if t < t_up)

    # The hold: from the first status that blocks every WP (the hand unseen for hand_timeout_s) with a zero reason
    # after the last one that did not, within hand_timeout_s (+ one status period) of the last skeleton's capture
    # stamp and of the cable going. The node ages the human by that stamp, so skeletons still in flight when the
    # cable went may end an earlier hold while they are fresh: on a loaded machine they arrive late, after a gap
    # the node already held for; that is the right answer to their stamps. (The hold may come sooner than the
    # bound: a last skeleton without a usable forearm leaves the node's human older than that skeleton's stamp.)
    n_wp = max(len(s[2]) for s in status)
    every = list(range(n_wp))
    seen = [s[0] for s in status if t_down <= s[0] < t_up and s[2] != every]
    hold = _first(status, lambda s: s[2] == every, max([t_down, *seen]))
    assert hold is not None and hold[0] < t_up, "no hold while the tracker was unseen"
    t_hold = hold[0]
    assert hold[1] in HOLD_REASONS, hold
    assert t_hold - last_skel <= HAND_TIMEOUT_S + STATUS_PERIOD_S, (t_hold, last_skel)
    assert t_hold - m["down_done"] <= HAND_TIMEOUT_S + STATUS_PERIOD_S, (t_hold, m["down_done"])
    # ... held until the tracker is seen again: every status a zero reason (no_human, or stale_joints where
    # robot_sim's joint state was late on a loaded machine: checked first) with every WP blocked ...
    back = _first(status, lambda s: s[1] not in HOLD_REASONS or s[2] != every, t_up)
    assert back is not None, "the tracker was never seen again after the link came back"
    t_back = back[0]
    unseen = [s for s in status if t_hold <= s[0] < t_back]
    assert len(unseen) >= (t_back - t_hold) / STATUS_PERIOD_S - 1   # the node kept its status rate
    assert all(s[1] in HOLD_REASONS and s[2] == every for s in unseen), {(s[1], tuple(s[2])) for s in unseen}
    assert sum(s[1] == "no_human" for s in unseen) > len(unseen) / 2
    # ... and robot_sim was sent only zero twists (by arrival; the twist of the step before may arrive just after
    # the hold's status), so the EE stood still once robot_sim's deceleration ramp was over.
    held = [v for t, v in safe if t_hold + 0.02 < t < t_back]
    assert held and not any(any(v) for v in held)
    still = np.array([p[1:] for p in ee if t_hold + STOP_RAMP_S + 0.05 < p[0] < t_back])
    assert len(still) > 10 and np.ptp(still, axis=0).max() < 1e-4, np.ptp(still, axis=0)
    # No photo started while the tracker was unseen: none finished from then until hold_s after it came back.
    assert not [d for d in done if t_hold + 0.05 < d[0] < t_back + HOLD_S - 0.05], done

    # The robot host's nodes kept running: the same processes, the tool publishing through the outage.
    assert r["pids_after"] == r["pids_before"] and -1 not in r["pids_before"].values(), (r["pids_before"], r["pids_after"])
    assert len([t for (t,) in r["twist_status"] if t_hold < t < t_back]) > 0
    # Back: skeletons again, the arm moving again.
    assert any(t > t_up for t, _ in skel)
    assert any(any(v) for t, v in safe if t > t_back)
    before = np.array([p for p in ee if t_down - 0.5 < p[0] <= t_down])
    speed = np.linalg.norm(before[-1, 1:] - before[0, 1:]) / max(before[-1, 0] - before[0, 0], 1e-9) if len(before) > 1 else 0.0
    commanded = [nonzero for t, nonzero in r["command"] if t_hold < t < t_back]
    return (f"EE speed over the 0.5 s before the pull {speed:.3f} m/s; the controller's twist non-zero in "
            f"{sum(commanded)} of {len(commanded)} commands while held; link down {t_down - m['ready']:.2f} s after ready "
            f"(WP {m['task_wp']}'s task); last skeleton {t_down - last_skel:.3f} s before; hold {t_hold - t_down:.3f} s "
            f"after the link went ({t_hold - last_skel:.3f} s after the last skeleton); link up {t_up - t_down:.2f} s later; "
            f"seen again {t_back - t_up:.3f} s after that; {sum(s[1] == 'stale_joints' for s in unseen)} of {len(unseen)} "
            f"held statuses stale_joints; {len(done)} photos")


@pytest.mark.skipif(NETNS is not None, reason=f"no network namespaces here: {NETNS}")
@pytest.mark.xdist_group("station_sessions")   # a whole station session: one at a time with the others
@pytest.mark.timeout(600)
def test_the_tracker_host_dropping_out_holds_the_arm_blocks_photos_and_the_session_resumes_when_it_is_back(tmp_path: Path) -> None:
    # The cable goes 2 s (sim) into the human's first task on a WP without a robot constraint, for 4 s. (During a
    # robot-constraint WP's task the outage also cuts Algorithm I's continuous timer short: the next test.)
    r, doc = _link_down_session(tmp_path, _wps(robot_constraint=False), 2.0, 4.0)
    measured = _check_hold(r)
    assert doc["complete"] is True
    assert doc["precedence_violations"] == 0 and doc["simultaneous_work"] == 0
    print(f"{measured}; session {doc['total_s']:.1f} s")


@pytest.mark.skipif(NETNS is not None, reason=f"no network namespaces here: {NETNS}")
@pytest.mark.skipif(not os.environ.get("HRC_TEST_LONG"), reason="a second whole link-down session: set HRC_TEST_LONG=1 to run it")
@pytest.mark.xdist_group("station_sessions")
@pytest.mark.timeout(600)
def test_an_outage_during_a_robot_constraint_task_is_recovered_by_the_humans_task_done(tmp_path: Path) -> None:
    """8 s (sim) without the tracker, 2 s into the human's task on a robot-constraint WP (T_min 12 s): Algorithm I
    cannot see the human there for T_min, so only robot_goal's configured recovery (accept_task_done: the
    participant's human/task_done) frees the WP; with it the session completes without a violation."""
    text = (CONFIG / "tool.yaml").read_text()
    assert "accept_task_done: false" in text
    tool_config = tmp_path / "tool_accept_task_done.yaml"
    tool_config.write_text(text.replace("accept_task_done: false", "accept_task_done: true"))
    r, doc = _link_down_session(tmp_path, _wps(robot_constraint=True), 2.0, 8.0, tool_config)
    measured = _check_hold(r)
    tool_log = (tmp_path / "robot_tool.log").read_text()
    freed = [line for line in tool_log.splitlines() if f"/robot_goal: human/task_done {r['marks']['task_wp']}: robot constraint freed" in line]
    assert freed, tool_log[-3000:]
    assert doc["complete"] is True
    assert doc["precedence_violations"] == 0 and doc["simultaneous_work"] == 0
    print(f"{measured}; {freed[0]}; session {doc['total_s']:.1f} s")


def _between(rows, t0: float, t1: float) -> list:
    return [r for r in rows if t0 <= r[0] <= t1]


def test_a_tracker_clock_ahead_is_a_clock_jump_and_one_behind_is_no_human_both_zero_twists(ros) -> None:
    """The skeleton carries the tracker host's capture stamp; every other input is stamped on arrival by the
    safety node's clock. Ahead by 2 s (> FUTURE_TOLERANCE_S): a clock jump on every skeleton (inputs dropped);
    behind by 0.5 s (> hand_timeout_s): never fresh; either way zero twists and every WP blocked. Inside the
    tolerances (0.3 s ahead, 0.1 s behind) the twist passes, and after each fault it passes again by itself."""
    from hrc_tool.safety.ssm import FUTURE_TOLERANCE_S

    ahead_s, behind_s = FUTURE_TOLERANCE_S + 1.5, HAND_TIMEOUT_S + 0.3
    assert 0.3 < FUTURE_TOLERANCE_S and 0.1 < HAND_TIMEOUT_S   # the tolerated phases are inside the limits
    phases = [["warmup", 0.0, 1.0], ["sync", 0.0, 1.0], ["ahead", ahead_s, 1.5], ["sync2", 0.0, 1.5],
              ["behind", -behind_s, 1.5], ["sync3", 0.0, 1.5], ["ahead_tolerated", 0.3, 1.5],
              ["behind_tolerated", -0.1, 1.5]]
    ros.launch("hrc_tool", "safety.launch")
    r = ros.drive("clock", script="multihost_clock_driver.py", timeout_s=90.0, phases=phases)
    m, safe, status = r["marks"], r["safe"], r["status"]
    n_wp = max(len(s[2]) for s in status)
    # A phase's first samples may still see the one before (hand_timeout_s, and one status period).
    settle = HAND_TIMEOUT_S + STATUS_PERIOD_S + 0.05
    zero_reasons = {"future_stamp", "no_human", "stale_joints", "no_command"}   # what a dropped input shows next

    for phase in ("sync", "sync2", "sync3", "ahead_tolerated", "behind_tolerated"):
        twists = [v for _, v in _between(safe, m[phase] + settle, m[phase + "_end"])]
        reasons = {s[1] for s in _between(status, m[phase] + settle, m[phase + "_end"])}
        assert twists and all(np.allclose(v, [0.1, 0, 0, 0, 0, 0]) for v in twists), (phase, reasons)
        assert reasons == {"free"}, phase

    ahead = _between(status, m["ahead"] + settle, m["ahead_end"])
    assert ahead and {s[1] for s in ahead} <= zero_reasons and all(s[2] == list(range(n_wp)) for s in ahead)
    assert sum(s[1] == "future_stamp" for s in ahead) >= len(ahead) / 10   # every skeleton is a jump again
    assert not any(any(v) for _, v in _between(safe, m["ahead"] + settle, m["ahead_end"]))

    behind = _between(status, m["behind"] + settle, m["behind_end"])
    assert behind and {s[1] for s in behind} == {"no_human"} and all(s[2] == list(range(n_wp)) for s in behind)
    assert not any(any(v) for _, v in _between(safe, m["behind"] + settle, m["behind_end"]))

    # The times to the hold, from the first skewed skeleton sent (each skeleton replaces the last one, so an old
    # stamp holds at once; a new one does not wait for the previous skeleton to age).
    t_future = next(s[0] for s in status if s[0] >= m["ahead_first_skeleton"] and s[1] == "future_stamp")
    t_stale = next(s[0] for s in status if s[0] >= m["behind_first_skeleton"] and s[1] == "no_human")
    print(f"clock ahead {ahead_s:.1f} s: future_stamp {t_future - m['ahead_first_skeleton']:.3f} s after the first "
          f"skewed skeleton; behind {behind_s:.1f} s: no_human {t_stale - m['behind_first_skeleton']:.3f} s after it")
