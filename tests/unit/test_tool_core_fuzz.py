"""Hypothesis properties of ToolCore.step under adversarial message contents (NaN, inf, huge values, wrong
lengths, unknown codes, bad quaternions, out-of-range indices, irregular time steps): it never raises,
the twist is always finite and within the Cartesian limits, and a WP under a robot constraint is never a
possible goal before its T_min has passed since the task definition arrived. scripts/fuzz_tool runs the
same properties for minutes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrc_common.geometry import quat_from_rpy
from hrc_tool.tool.core import ToolCore, ToolInputs, ToolParams

DOWN = quat_from_rpy(np.pi, 0.0, 0.0)
WP_XYZ = np.array([[0.45, -0.3, 0.035], [0.45, -0.1, 0.035], [0.45, 0.1, 0.035], [0.45, 0.3, 0.035]])
GOALS = [(np.array([p + [0.0, 0.0, 0.15]]), np.array([DOWN])) for p in WP_XYZ]
CONSTRAINTS = [1, 3, 2, 1]
T_MIN = [1.5, 1.0, 1.0, 2.0]

weird = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                  st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, math.nan, math.inf]))
sane = st.floats(-1.0, 1.5)
xyz = st.one_of(st.tuples(sane, sane, sane), st.tuples(weird, weird, weird),
                st.lists(sane, min_size=0, max_size=5).map(tuple))
quat = st.one_of(st.just(tuple(DOWN)), st.tuples(weird, weird, weird, weird), st.tuples(sane, sane, sane, sane))
event = st.fixed_dictionaries({
    "dt": st.one_of(st.floats(0.0, 0.3), st.just(0.01)),
    "hands": st.lists(st.tuples(xyz, st.one_of(st.none(), weird, st.floats(-1.0, 1.0))), max_size=3),
    "ee": st.one_of(st.none(), st.tuples(xyz, quat)),
    "goal_done": st.lists(st.integers(-3, 6), max_size=2),
    "constraints": st.one_of(st.none(), st.lists(st.integers(-1, 5), max_size=6)),
    "t_min": st.one_of(st.none(), st.lists(weird, max_size=5)),
    "wp": st.one_of(st.none(), st.lists(st.tuples(weird, weird, weird), max_size=5)),
})


def run(events: list[dict[str, Any]], params: ToolParams | None = None) -> None:
    """Steps a ToolCore through ``events`` after the valid task definition, checking the properties."""
    params = params or ToolParams()
    core = ToolCore(params)
    t = 0.0
    core.step(t, ToolInputs(workpieces_xyz=WP_XYZ, goal_poses=GOALS, constraints=CONSTRAINTS, min_task_time_s=T_MIN,
                            ee_pose=(np.array([0.3, 0.0, 0.4]), DOWN)))
    limits = params.twist.policy
    for ev in events:
        t += ev["dt"]
        inputs = ToolInputs(goal_done=list(ev["goal_done"]))
        for hand, stamp in ev["hands"]:
            inputs.hands.append((np.array(hand, dtype=float), None if stamp is None else t + stamp))
        if ev["ee"] is not None:
            inputs.ee_pose = (np.array(ev["ee"][0], dtype=float), np.array(ev["ee"][1], dtype=float))
        if ev["constraints"] is not None:
            inputs.constraints = ev["constraints"]
        if ev["t_min"] is not None:
            inputs.min_task_time_s = ev["t_min"]
        if ev["wp"] is not None:
            inputs.workpieces_xyz = np.array(ev["wp"], dtype=float).reshape(-1, 3)
        out = core.step(t, inputs)
        v = out.twist.twist
        assert v.shape == (6,) and np.all(np.isfinite(v))
        assert np.linalg.norm(v[:3]) <= limits.max_linear_mps + 1e-9
        assert np.linalg.norm(v[3:]) <= limits.max_angular_radps + 1e-9
        if out.goals is not None:
            for j in out.goals.possible:
                if 0 <= j < len(CONSTRAINTS) and CONSTRAINTS[j] == 1 and out.goals.constraints.tolist() == CONSTRAINTS:
                    assert t >= T_MIN[j] - 1e-9, f"WP {j} possible at {t:.3f} s < T_min {T_MIN[j]} s"


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(event, min_size=1, max_size=25))
def test_tool_core_survives_adversarial_inputs(events):
    run(events)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-0.03, 0.03), st.integers(90, 130))
def test_a_hand_resting_on_a_constrained_wp_frees_it_no_sooner_than_t_min(jitter_m, n):
    """The hand sits on WP 0 (robot constraint, T_min 1.5 s), off its centre by ``jitter_m``, for n cycles of
    1/64 s (past T_min): however sure the prediction, WP 0 is never possible before 1.5 s."""
    events = [{"dt": 1.0 / 64.0, "hands": [((0.45 + jitter_m, -0.3, 0.06), None)], "ee": ((0.3, 0.0, 0.4), tuple(DOWN)),
               "goal_done": [], "constraints": None, "t_min": None, "wp": None} for _ in range(n)]
    run(events)
