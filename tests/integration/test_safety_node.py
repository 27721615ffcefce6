"""The safety node on a real roscore (launch/safety.launch): it scales the controller's twist by the
separation, holds zero inside S_p and without fresh inputs, resumes by itself, blocks the photo of the WP
under the hand, and keeps its log bounded under a flood of alternating malformed messages; in hybrid mode it lets
the arm move next to a still hand (power and force limiting) and stops for the head (SSM), naming the region."""

from __future__ import annotations

import math

import numpy as np
import pytest

TWIST = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0]


def _between(rows, t0, t1):
    return [v for t, v in rows if t0 <= t <= t1]


@pytest.mark.solo  # wall-clock phases against the node's 0.2 s staleness rules (a loaded CPU zeroes a phase's twists)
def test_safety_node_scales_stops_resumes_and_throttles(ros):
    ros.launch("hrc_tool", "safety.launch", "safety_mode:=ssm")   # speed and separation monitoring of both forearms
    r = ros.drive("safety", script="safety_driver.py", timeout_s=90.0)
    m, safe, status = r["marks"], r["safe"], r["status"]
    settle = 0.3   # s: a phase's first samples may still see the previous one (hand_timeout_s 0.2 s)

    for phase in ("far", "far2", "recovered"):
        twists = _between(safe, m[phase] + settle, m[phase + "_end"])
        assert twists and all(np.allclose(t, TWIST) for t in twists), phase
        assert all(s[0] == "free" and s[1] == [] for s in _between(status, m[phase] + settle, m[phase + "_end"])), phase

    near = _between(safe, m["near"] + settle, m["near_end"])
    assert near and all(not any(t) for t in near)
    assert {s[0] for s in _between(status, m["near"] + settle, m["near_end"])} == {"protective_stop"}

    on_wp = _between(status, m["on_wp"] + settle, m["on_wp_end"])
    assert on_wp and all(s[1] == [1] for s in on_wp)             # only the WP under the hand

    dropout = _between(safe, m["dropout"] + settle, m["dropout_end"])
    assert dropout and all(not any(t) for t in dropout)
    assert {s[0] for s in _between(status, m["dropout"] + settle, m["dropout_end"])} == {"no_human"}

    flood = _between(safe, m["flood"] + 0.05, m["flood_end"])
    assert flood and all(not any(t) for t in flood)
    # ~1,500 malformed messages of three kinds in 1.5 s: at most one error line per fault class and 5 s.
    errors = _between(r["errors"], m["flood"], m["recovered_end"] + 0.3)
    assert 1 <= len(errors) <= 2, errors
    assert any("rejecting robot/twist" in e for e in errors)


@pytest.mark.solo  # wall-clock phases against the node's staleness rules, as above (a loaded run saw no_human)
def test_safety_node_hybrid_mode_passes_a_still_hand_and_stops_for_the_head(ros):
    ros.launch("hrc_tool", "safety.launch", "safety_mode:=hybrid")
    r = ros.drive("pfl", script="safety_driver.py", timeout_s=60.0)
    m, safe, status = r["marks"], r["safe"], r["status"]
    settle = 0.3
    assert [v for _, v in r["mode"]] == ["hybrid"]      # latched, once
    for phase in ("hand_near", "hand_far"):
        twists = _between(safe, m[phase] + settle, m[phase + "_end"])
        reasons = {s[0] for s in _between(status, m[phase] + settle, m[phase + "_end"])}
        assert twists and all(np.allclose(t, TWIST) for t in twists), (phase, reasons)
        assert reasons == {"free"}, phase
    # The hand's cap with the JACO2's M/2 = 2.166 kg: 280 / sqrt(0.6 * 2.166 / 2.766 * 75000) = 1.4916 m/s.
    near_limits = _between(r["limit"], m["hand_near"] + settle, m["hand_near_end"])
    assert near_limits and all(abs(v - 1.4916) < 1e-3 for v in near_limits)
    head = _between(safe, m["head_near"] + settle, m["head_near_end"])
    assert head and all(not any(t) for t in head)
    assert {s[0] for s in _between(status, m["head_near"] + settle, m["head_near_end"])} == {"protective_stop:head"}
    assert all(math.isfinite(s[3]) for s in _between(status, m["head_near"] + settle, m["head_near_end"]))
