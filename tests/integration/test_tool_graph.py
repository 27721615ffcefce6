"""The four tool nodes on a real roscore, driven by scripted Table 1 scenarios."""

from pathlib import Path

import numpy as np
import pytest
import yaml

TOOL_YAML = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config/tool.yaml"


def _between(rows, t_a, t_b):
    return [v for t, v in rows if t_a <= t < t_b]


def test_table1_hand_dwelling_on_wp1_frees_it_only_after_t_min(ros):
    ros.launch("hrc_tool", "tool.launch")
    r = ros.drive("table1_dwell", dwell_s=4.5, t_min=2.0)
    belief_t = np.array([t for t, _ in r["belief"]])
    p0 = np.array([p[0] for _, p in r["belief"]])
    confident = belief_t[(p0 > 0.9) & (belief_t > r["arrival"] - 1.0)]
    assert confident.size, "P(WP 1) never exceeded 0.9 while the hand dwelt on it"
    first_confident = confident[0]
    assert first_confident - r["arrival"] < 0.5

    possible_t = [t for t, (wps, _, _) in r["goals"] if 0 in wps]
    assert possible_t, "WP 1 never became a possible robot goal"
    # Algorithm I: free only after the timer ran T_min = 2 s, and soon after that.
    assert possible_t[0] - first_confident >= 2.0 - 0.02
    assert possible_t[0] - r["arrival"] < 2.0 + 1.0
    before = [wps for t, (wps, _, _) in r["goals"] if t < first_confident + 1.9]
    assert all(0 not in wps for wps in before)

    # goal_done for WP 2 removes it for good.
    after_done = _between([(t, g[0]) for t, g in r["goals"]], r["goal_done_1"] + 0.2, 1e12)
    assert after_done and all(1 not in wps for wps in after_done)

    # While the hand works on WP 1 the twist heads away from it (+y, towards WP 2 / WP 3) ...
    dwell_twists = _between(r["twist"], first_confident + 0.2, r["leave"])
    assert len(dwell_twists) > 100
    assert all(tw[1] > 0.05 for tw in dwell_twists)
    # ... and the robot is sent to WP 1 (the nearest, now free) once the hand has left it.
    dwell_status = _between(r["status"], first_confident + 0.2, r["leave"])
    assert all(s[0] != 0 for s in dwell_status)
    late = _between(r["twist"], r["leave"] + 1.5, 1e12)
    assert late and np.mean([tw[1] for tw in late]) < 0

    # Sustained output: the twist is published on every EE pose and belief (~200 Hz with both at 100 Hz)
    # and at least by the 100 Hz timer. The bound leaves room for a loaded 2-core CI machine, where
    # rospy timers slip; a graph that only published on the timer or only on beliefs would be far below.
    twist_t = np.array([t for t, _ in r["twist"]])
    span = twist_t[-1] - twist_t[0]
    assert len(twist_t) / span > 80


def test_bad_inputs_are_logged_and_nothing_reached_is_lost(ros):
    ros.launch("hrc_tool", "tool.launch")
    r = ros.drive("bad_input")
    m = r["marks"]
    errors = r["errors"]

    def errors_in(phase, node):
        return [msg for t, name, msg in errors if m[phase] <= t < m[phase + "_end"] + 0.3 and node in name]

    assert any("hand_pose" in e for e in errors_in("nan_hand", "human_goal_prediction"))
    assert any("unknown code" in e for e in errors_in("bad_codes", "robot_goal"))
    assert any("min_task_time" in e for e in errors_in("t_min_length", "robot_goal"))
    assert any("out of range" in e for e in errors_in("goal_done_range", "robot_goal"))
    assert any("robot_goal_poses" in e for e in errors_in("empty_goal_poses", "robot_twist"))
    assert any("norm" in e for e in errors_in("bad_quaternion_ee", "robot_twist"))
    # Rate-limited: one error per distinct fault, not one per message (~30 per phase).
    assert len(errors_in("nan_hand", "human_goal_prediction")) <= 2

    # The goal done at the start stays done through every fault.
    goals = [(t, g) for t, g in r["goals"] if t >= m["valid"] + 0.3]
    assert goals and all(1 not in wps and done[1] for t, (wps, _, done) in goals)
    assert all(codes == [1, 3, 2, 1] for t, (_, codes, _) in goals)

    # The EE pose with a bad quaternion is refused: the twist goes to zero, and comes back.
    bad_ee = _between(r["status"], m["bad_quaternion_ee"] + 0.4, m["bad_quaternion_ee_end"])
    assert bad_ee and all(s[1] and "ee_pose" in s[2] for s in bad_ee)
    recovered = _between(r["status"], m["recovered"] + 0.5, m["recovered_end"])
    assert recovered and not recovered[-1][1]
    # Nodes kept running: output continued throughout. The twist comes at ~100 Hz; a crashed and respawned
    # node leaves a gap of seconds, a busy machine (two test workers) one of ~0.1 s.
    twist_t = np.array([t for t, _ in r["twist"]])
    assert np.max(np.diff(twist_t[twist_t > m["valid"]])) < 0.5


def test_robot_goal_restart_keeps_done_goals(ros):
    ros.launch("hrc_tool", "tool.launch")
    r = ros.drive("restart")
    kill = r["marks"]["kill"]
    before = [g for t, g in r["goals"] if kill - 1.0 < t < kill]
    assert before and all(done[1] and 1 not in wps for wps, _, done in before)
    # A gap while the node is down, then output again from the respawned node.
    times = np.array([t for t, _ in r["goals"]])
    assert np.max(np.diff(times[times > kill - 0.5])) > 0.3
    restarted = [g for t, g in r["goals"] if t > kill + 1.0]
    assert restarted, "robot_goal did not come back"
    assert all(done[1] and 1 not in wps for wps, _, done in restarted)


@pytest.mark.parametrize("node", ["/human_goal_prediction", "/robot_goal"])
def test_kill_9_mid_dwell_neither_restarts_nor_shortens_the_algorithm_i_timer(ros, node):
    """The hand rests on WP 1 (robot constraint, T_min 5 s); after 2.5 s `node` gets SIGKILL and respawns.
    A respawned prediction starts from the prior, but publishes only after its warm-up, and robot_goal
    holds its timers meanwhile; a respawned robot_goal restores its saved timers. Either way the timer goes
    on (never restarted) and WP 1 is freed after T_min of counted time, not before."""
    ros.launch("hrc_tool", "tool.launch")
    r = ros.drive("kill_9_mid_dwell", node=node, t_min=5.0, before_s=2.5, after_s=7.0)
    m = r["marks"]
    kill = m["kill"]
    before = [tm[0] for t, tm, codes in r["timers"] if kill - 0.3 < t < kill and codes[0] == 1]
    assert before and before[-1] > 1.5, "the timer of WP 1 did not run before the kill"
    after = [(t, tm[0], codes[0]) for t, tm, codes in r["timers"] if t > kill]
    running = [tm for _, tm, code in after if code == 1]
    assert running and min(running) >= before[-1] - 0.6, f"timer restarted: {before[-1]:.2f} -> {min(running):.2f} s"
    freed = [t for t, _, code in after if code != 1]
    assert freed, "WP 1 was never freed"
    # Never before T_min of the hand's presence; the time the node was down is not counted (<= 4 s later).
    assert 5.0 <= freed[0] - m["start"] < 5.0 + 4.0
    if node == "/human_goal_prediction":
        beliefs = [probs for t, probs in r["belief"] if t > kill]
        assert beliefs and beliefs[0][0] > 0.9, f"the respawned prediction's first belief: {beliefs[:1]}"


def test_stamped_hand_time_source_uses_the_tracker_stamps_of_bursty_samples(ros):
    config = yaml.safe_load(TOOL_YAML.read_text())
    config["human_goal_prediction"]["hand_time_source"] = "stamp"
    path = ros.tmp / "tool.yaml"
    path.write_text(yaml.safe_dump(config))
    ros.launch("hrc_tool", "tool.launch", f"config:={path}")
    r = ros.drive("stamped_bursts", dwell_s=4.5, t_min=2.0)
    # Every sample was folded in at its own stamp (the belief carries it), none at its arrival time.
    belief_stamps = [t for t, _ in r["belief_stamps"]]
    assert np.allclose(belief_stamps, r["sent"], atol=1e-6)
    # The predictor saw the real 30 Hz spacing: the dwell on WP 1 is recognised and frees it after T_min.
    confident = [t for t, p in r["belief_stamps"] if p[0] > 0.9 and t > r["arrival"] - 1.0]
    assert confident and confident[0] - r["arrival"] < 0.5
    assert any(0 in wps for _, (wps, _, _) in r["goals"])
    # A stamp that goes back in time is refused with an error, and nothing is published for it.
    errors = [m for t, _, m in r["errors"] if t >= r["marks"]["stale"]]
    assert any("not after the previous" in m for m in errors), errors
    assert len(belief_stamps) == len(r["sent"])


def _gap(rows, after):
    """(last time before the longest gap after ``after``, first time after it) of a message stream."""
    t = np.array([r[0] for r in rows if r[0] >= after - 1.0])
    k = int(np.argmax(np.diff(t)))
    return t[k], t[k + 1]


def test_every_missing_or_stale_input_stops_the_robot_and_zeroes_the_twist(ros):
    """One launch, one phase per safety path; in each, after the 0.5 s timeouts (0.2 s for the EE pose), every
    twist is zero and its status names the input, robot_stop says stop where its own inputs are concerned,
    and between the phases the robot moves again."""
    ros.launch("hrc_tool", "tool.launch", "respawn_delay:=1.5")   # the killed nodes stay down past the timeouts
    r = ros.drive("safety_paths", timeout_s=150.0)
    m = r["marks"]

    def moving(phase):
        rows = _between(r["status"], m[phase] + 0.8, m[phase + "_end"])
        assert rows and not rows[-1][1], (phase, rows[-1:])
        assert np.linalg.norm(_between(r["twist"], m[phase] + 0.8, m[phase + "_end"])[-1][:3]) > 0.01, phase

    def zero_with(t_a, t_b, reason, stop_reason=None):
        status = _between(r["status"], t_a, t_b)
        twists = _between(r["twist"], t_a, t_b)
        assert status and twists, reason
        assert all(s[1] and reason in s[2] for s in status), (reason, [s for s in status if not (s[1] and reason in s[2])][:3])
        assert not np.any(twists), reason
        if stop_reason is not None:
            stops = _between(r["stop"], t_a, t_b)
            assert stops and all(st[0] and stop_reason in st[1] for st in stops), \
                (stop_reason, [st for st in stops if not (st[0] and stop_reason in st[1])][:3])

    moving("valid")
    zero_with(m["no_ee"] + 0.5, m["no_ee_end"], "robot/ee_pose stale")
    moving("valid_after_ee")
    zero_with(m["no_hand"] + 0.8, m["no_hand_end"], "stale", stop_reason="human goal belief stale")
    moving("valid_after_hand")
    # A belief over 2 WPs for a 4-WP task: the possible goals [1, 2] do not fit it -> stop.
    zero_with(m["two_wp_belief"] + 0.5, m["two_wp_belief_end"], "", stop_reason="do not fit a belief over 2 WPs")
    moving("valid_after_belief")
    # robot_goal down: the possible goals go stale (robot_stop stops); robot_stop down: its stop goes stale.
    # (The window ends 0.1 s before the recorder hears the respawned node: the tool nodes may hear it first.)
    # A respawn faster than the 0.5 s timeout leaves no stale window to look at (on a quiet machine robot_goal
    # came back 0.77 s after its last message): such a phase is not checked, but at least one of the two must be.
    checked = 0
    last, back = _gap(r["goals"], m["kill_robot_goal"])
    if back - 0.1 > last + 0.6:
        zero_with(last + 0.6, back - 0.1, "", stop_reason="possible robot goals stale")
        checked += 1
    moving("after_kill_robot_goal")
    last, back = _gap(r["stop"], m["kill_robot_stop"])
    if back - 0.1 > last + 0.6:
        zero_with(last + 0.6, back - 0.1, "robot stop stale")
        checked += 1
    assert checked >= 1, "both respawns came back before the inputs went stale: nothing was checked"
    moving("after_kill_robot_stop")
