"""scripts/eval_prediction's metrics on hand-made reaches (and on the real dataset when it is present)."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts/eval_prediction"


def load_script():
    loader = importlib.machinery.SourceFileLoader("eval_prediction", str(SCRIPT))
    spec = importlib.util.spec_from_loader("eval_prediction", loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules["eval_prediction"] = module  # dataclasses look their module up there
    loader.exec_module(module)
    return module


ev = load_script()
GOALS = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])


def test_metrics_of_the_nearest_goal_predictor_on_a_straight_reach_are_hand_computed() -> None:
    """10 samples from x = 0.05 to x = 0.95 towards goal 1 (x = 1): the nearest goal is goal 0 while
    x < 0.5 (samples 0-4) and goal 1 from sample 5 on. So final lock = 5/10; first P(true) > 0.9 = 5/10;
    acc@20 (sample 2) wrong, acc@60 (sample ceil(0.6*9) = 6) right; P(wrong) > 0.9 on 5 of 10 samples;
    resting at x = 0.95 keeps P(goal 1) = 1: rest hold 1."""
    xyz = np.column_stack([np.linspace(0.05, 0.95, 10), np.zeros(10), np.zeros(10)])
    r = ev.score(ev.nearest_predictor, GOALS, [ev.Reach(xyz, 1)])
    assert r["final lock"] == pytest.approx(0.5) and r["first >0.9"] == pytest.approx(0.5)
    assert r["acc@20"] == 0.0 and r["acc@60"] == 1.0 and r["acc@100"] == 1.0
    assert r["false conf"] == pytest.approx(0.5) and r["rest hold"] == 1.0


def test_a_reach_that_ends_on_the_wrong_goal_never_locks() -> None:
    xyz = np.column_stack([np.linspace(0.9, 0.1, 5), np.zeros(5), np.zeros(5)])
    r = ev.score(ev.nearest_predictor, GOALS, [ev.Reach(xyz, 1)])
    assert r["final lock"] == 1.0 and r["rest hold"] == 0.0 and r["acc@100"] == 0.0


@pytest.mark.skipif(not Path(os.environ.get("HRC_KINECT_DATA", "/nonexistent")).exists(),
                    reason="HRC_KINECT_DATA (Intent_Traj_Prediction data/human_kinect.pkl) not present; see scripts/eval_prediction")
def test_the_real_dataset_has_59_test_reaches_to_6_items() -> None:
    actor_a, actor_b, goals = ev.load_reaches(Path(os.environ["HRC_KINECT_DATA"]))
    assert len(actor_b) == 59 and goals.shape == (6, 3) and len(actor_a) > 250


def test_the_direction_oracle_follows_the_nearest_goal_direction_from_the_first_sample() -> None:
    """Goals at (0, 1) and (1, 0) seen from the origin (90 deg and 0 deg). The hand: still for 2 samples (< 5 mm:
    item 0), then along (1, 0.5) (26.6 deg: nearer goal 1's 0 deg) for 3, then along (0.2, 1) (78.7 deg from the
    origin: goal 0). Reach to goal 0: the argmax is 0, 0, 1, 1, 1, 0, 0 -> wrong up to sample 4: lock 5/7."""
    goals = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    xy = [(0, 0), (0.001, 0), (0.02, 0.01), (0.04, 0.02), (0.06, 0.03), (0.06, 0.3), (0.06, 0.5)]
    reach = ev.Reach(np.array([[x, y, 0.0] for x, y in xy]), 0)
    assert ev.direction_oracle_lock(goals, [reach]) == [pytest.approx(5 / 7)]


def test_the_nearest_neighbour_bound_takes_the_label_of_the_closest_prefix() -> None:
    """Two reaches along +y (goal 0: 1 and 1.1 cm per sample) and two along +x (goal 1, the same speeds), each
    from its own start. Leave-one-out, at sample 0 every displacement is zero, all tie and the first other reach
    wins: a y reach for all four, right for the y reaches, wrong for the x ones. From sample 1 on the other reach
    of the same direction is nearest (1 mm against 14 mm per sample). So the locks are 0, 0, 1/3, 1/3."""
    step = np.arange(3)[:, None] * 0.01
    zero = np.zeros((3, 1))
    ys = [ev.Reach(np.hstack([zero, k * step, zero]), 0) for k in (1.0, 1.1)]
    xs = [ev.Reach(np.hstack([k * step + 0.5, zero, zero]), 1) for k in (1.0, 1.1)]
    locks = ev.nearest_neighbour_lock([*ys, *xs])
    assert locks == [0.0, 0.0, pytest.approx(1 / 3), pytest.approx(1 / 3)]


def test_the_comparison_is_ahead_only_when_ours_beats_the_seed_on_every_measure(capsys) -> None:
    seed = {"final lock": 0.22, "first >0.9": 0.59, "false conf": 0.0, "rest hold": 0.93}
    better = {"final lock": 0.21, "first >0.9": 0.49, "false conf": 0.0, "rest hold": 1.0}
    assert ev.print_comparison({ev.OURS: better, ev.SEED: seed})
    assert "both 0 (the floor)" in capsys.readouterr().out
    assert not ev.print_comparison({ev.OURS: {**better, "rest hold": 0.90}, ev.SEED: seed})
    assert not ev.print_comparison({ev.OURS: {**better, "false conf": 0.001}, ev.SEED: seed})


@pytest.mark.skipif(not Path(os.environ.get("HRC_KINECT_DATA", "/nonexistent")).exists(),
                    reason="HRC_KINECT_DATA (Intent_Traj_Prediction data/human_kinect.pkl) not present; see scripts/eval_prediction")
def test_on_held_out_actor_b_the_default_is_ahead_of_the_seed_formula_on_every_measure() -> None:
    """The recorded figures (design.md, section 6): the default (the raw hand mid-reach, reach_window 1) ahead on all
    four, 0.218 / 0.488 / 0 % / 1.00 against 0.223 / 0.591 / 0 % / 0.93; with the evidence's median mid-reach
    (reach_window 0) ahead on first P > 0.9 and the rest hold, behind on final lock (0.278)."""
    _actor_a, actor_b, goals = ev.load_reaches(Path(os.environ["HRC_KINECT_DATA"]))
    rows = {name: ev.score(ev.PREDICTORS[name], goals, actor_b) for name in (ev.OURS, ev.SEED, ev.MEDIAN)}
    assert ev.print_comparison(rows)
    assert rows[ev.OURS]["false conf"] <= 0.005 and rows[ev.OURS]["rest hold"] >= 0.98
    assert rows[ev.OURS]["final lock"] == pytest.approx(0.218, abs=0.002)
    assert rows[ev.OURS]["first >0.9"] == pytest.approx(0.488, abs=0.002)
    assert not ev.print_comparison(rows, ev.MEDIAN)
    assert rows[ev.MEDIAN]["final lock"] == pytest.approx(0.278, abs=0.002)


def test_the_targets_are_met_only_when_each_of_the_four_is(capsys) -> None:
    """The default's actor B figures (0.218 / 0.488 / 0 % / 1.00): short of final lock 0.20 by 0.018, the rest met;
    at 0.20 / 0.50 / 0.5 % / 0.98 exactly, all four met."""
    option = {"final lock": 0.218, "first >0.9": 0.488, "false conf": 0.0, "rest hold": 1.0}
    assert not ev.print_targets({"x": option}, "x")
    out = capsys.readouterr().out
    assert "SHORT by 0.018" in out and out.count(" met") == 3
    edge = {"final lock": 0.20, "first >0.9": 0.50, "false conf": 0.005, "rest hold": 0.98}
    assert ev.print_targets({"x": edge}, "x")
    assert not ev.print_targets({"x": {**edge, "rest hold": 0.97}}, "x")
    assert not ev.print_targets({"x": {**edge, "false conf": 0.006}}, "x")
