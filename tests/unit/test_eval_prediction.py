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
