"""The study runner (hrc_tool.experiment.study, scripts/run_experiment) and its report: the plan, the records,
resuming, and a 2-participant lockstep study end to end.

The 2-participant study runs without the world camera (``--camera-hz 0``: the scene's WP poses, as the oracle
publishes them), to keep the suite short: with the camera a trial costs ~20 s here; the camera path has its
own tests (test_station_lockstep, perception) and the study report shows the measures do not depend on its rate.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hrc_tool.experiment import study
from hrc_tool.experiment.study_report import load_study, write_report

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "catkin_ws/src/hrc_tool/config"


def test_every_participant_does_each_algorithm_once_in_an_order_drawn_from_the_seed() -> None:
    specs = study.plan(range(40), seed=5)
    for k in range(40):
        mine = [s for s in specs if s.participant == k]
        assert sorted(s.arm for s in mine) == sorted(study.PAIRS["ours"]) and [s.position for s in mine] == [1, 2]
        assert all(s.order == tuple(m.arm for m in mine) for s in mine)
    firsts = [s.arm for s in specs if s.position == 1]
    assert 10 <= firsts.count("alg1") <= 30            # a fair coin, not a fixed order
    assert study.plan(range(40), seed=5) == specs       # seeded
    assert study.plan(range(40), seed=6) != specs
    # A participant's order does not depend on how many others run.
    assert study.plan(range(3), seed=5) == [s for s in specs if s.participant < 3]


def test_each_pair_draws_its_own_order_and_the_variants_come_after() -> None:
    arms = [*study.PAIRS["ours"], "paper", "alg2_paper", "alg2_scene_immediate"]
    specs = study.plan(range(40), seed=5, arms=arms)
    ours = {s.participant: s.order[:2] for s in study.plan(range(40), seed=5)}
    paper_first = []
    for k in range(40):
        order = next(s.order for s in specs if s.participant == k)
        assert order[:2] == ours[k]                     # the ours pair as drawn alone
        assert set(order[2:4]) == {"paper", "alg2_paper"} and order[4] == "alg2_scene_immediate"
        paper_first.append(order[2] == "paper")
    assert 10 <= sum(paper_first) <= 30
    # Not the ours pair's coin again: the two pairs' orders differ for some participants.
    assert any(pf != (ours[k][0] == "alg1") for k, pf in enumerate(paper_first))


def test_arms_take_their_baseline_file_and_overrides() -> None:
    config = study.StudyConfig(CONFIG)
    cond = study.Condition()
    assert (config.baseline_params(cond, "alg2").sequence, config.baseline_params(cond, "alg2").free_wp_rule) == \
        ("planned", "after_human")
    assert (config.baseline_params(cond, "alg2_paper").sequence, config.baseline_params(cond, "alg2_paper").free_wp_rule) == \
        ("scene", "immediate")
    assert config.baseline_params(cond, "alg2_scene_after_human").sequence == "scene"
    assert config.baseline_params(cond, "alg2_planned_immediate").free_wp_rule == "immediate"
    # The paper's station: no safety layer, the 30 s robot task (the authors' mover: three 10 s pauses per WP).
    assert study.PAPER_STATION.ssm is False and study.PAPER_STATION.photo_hold_s == 30.0
    assert config.safety_params(study.PAPER_STATION) is None


def test_records_are_written_whole_and_a_rerun_skips_only_finished_trials(tmp_path: Path) -> None:
    specs = study.plan(range(2), seed=1, arms=["alg1", "alg2"])
    study.write_json(study.trial_path(tmp_path, specs[0]), {"x": 1})
    assert not list((tmp_path / "trials").glob(".*"))   # no temporary left behind
    assert study.pending(tmp_path, specs) == specs[1:]
    manifest = {"schema": 1, "seed": 1, "condition": {"camera_hz": 0.5}, "participants": [0, 1], "arms": ["alg1", "alg2"]}
    study.check_manifest(tmp_path, manifest)
    study.check_manifest(tmp_path, {**manifest, "participants": [0, 1, 2]})   # more participants: the same study
    assert json.loads((tmp_path / "study.json").read_text())["participants"] == [0, 1, 2]
    with pytest.raises(ValueError, match="other settings"):
        study.check_manifest(tmp_path, {**manifest, "condition": {"camera_hz": 1.0}})


def test_conditions_scale_task_times_and_robot_speed() -> None:
    config = study.StudyConfig(CONFIG)
    cond = study.Condition(task_time_scale=0.5, robot_speed_scale=0.5)
    scene, nominal = config.scenes(0, cond)
    base, _ = config.scenes(0, study.Condition())
    for w, w0 in zip(scene.workpieces, base.workpieces, strict=True):
        assert w.human_task_time.mean_s == pytest.approx(0.5 * w0.human_task_time.mean_s)
        assert w.human_task_time.min_s == pytest.approx(0.5 * w0.human_task_time.min_s)
        assert w.position_m.tolist() == w0.position_m.tolist()       # the layout is the participant's
    assert nominal.workpieces[0].human_task_time.mean_s == pytest.approx(0.5 * 18.0)
    assert config.tool_params("default", cond).twist.policy.max_linear_mps == pytest.approx(0.1)
    assert config.baseline_params(cond).cruise_linear_mps == pytest.approx(0.1)
    with pytest.raises(ValueError, match="robot_speed_scale must be <= 1"):
        study.Condition(robot_speed_scale=1.5)


def test_the_safety_layer_is_a_sweep_factor_off_and_on() -> None:
    # --sweep ssm=0,1: the same trials without and with the safety monitor (issue 16: a factor of the study).
    assert study.Condition().ssm is True
    assert study.Condition().with_value("ssm", 0).ssm is False
    assert study.Condition(ssm=False).with_value("ssm", 1).ssm is True
    assert study.Condition().with_value("ssm", 0) == study.Condition(ssm=False)   # nothing else changes
    config = study.StudyConfig(CONFIG)
    assert config.safety_params(study.Condition(ssm=False)) is None
    assert config.safety_params(study.Condition()) is not None
    with pytest.raises(ValueError, match="ssm is swept as 0"):
        study.Condition().with_value("ssm", 0.5)


def test_a_two_participant_lockstep_study_completes_and_its_statistics_and_report_run(tmp_path: Path) -> None:
    out = tmp_path / "study"
    cmd = [sys.executable, str(REPO / "scripts/run_experiment"), "--out", str(out), "--participants", "2",
           "--camera-hz", "0", "--max-s", "200", "--jobs", "2", "--no-extras"]
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 0, first.stdout + first.stderr
    assert "4 trials to run, 0 already done" in first.stderr
    assert "| robot idle |" in first.stdout          # the paper's table is printed
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert again.returncode == 0 and "0 trials to run, 4 already done" in again.stderr

    trials = study.load_trials(out)
    a1, a2 = study.PAIRS["ours"]
    assert [(d["participant"], d["arm"]) for d in trials] == [(0, a1), (0, a2), (1, a1), (1, a2)]
    for d in trials:
        m = study.measures_of(d)
        assert d["completed"] and m.complete, d["key"]
        assert all(w["human_end_s"] is not None and w["robot_done_s"] is not None for w in d["summary"]["workpieces"])
        assert m.precedence_violations == 0 and m.simultaneous_work == 0, d["key"]
        assert 30.0 < m.total_s < 200.0
        assert 0.0 <= m.robot_idle_pct <= 100.0 and 0.0 <= m.human_idle_pct <= 100.0
        assert m.robot_idle_s + m.robot_moving_s <= m.total_s + 1e-6
        assert m.hand_ee_true_min_m is not None and m.hand_ee_true_mean_m is not None
        assert 0.02 < m.hand_ee_true_min_m < m.hand_ee_true_mean_m < 1.0
        assert sum(d["hand_ee_histogram"]["true"]) == m.n_true_samples
        assert d["rtf"] > 0 and d["order"] in ([a1, a2], [a2, a1])
    cmp = study.compare_arms(trials, a1, a2)
    assert cmp.participants == (0, 1) and cmp.excluded == ()
    assert cmp.stats["robot_idle_pct"].anova_df_within == 2 and math.isfinite(cmp.stats["robot_idle_pct"].anova_f)

    readme = write_report(load_study(out), tmp_path / "report", "scripts/run_experiment ...")
    text = readme.read_text()
    assert "survey (Table 2) is not simulated" in text and "F(1, 2)" in text
    for png in ("idle_bars_ours.png", "hand_ee_distance_ours.png", "gantt_p00.png", "gantt_p01.png"):
        assert (tmp_path / "report" / png).stat().st_size > 10_000, png


def test_the_scripts_session_builder_passes_the_config_files_through(monkeypatch: pytest.MonkeyPatch) -> None:
    """study.run_tool_session (scripts/run_lockstep, scripts/lockstep_digest): what it hands run_station_lockstep,
    checked against the config files read here (the session itself is test_station_lockstep's)."""
    import yaml

    from hrc_tool.safety.ssm import SsmParams
    from hrc_tool.tool.core import ToolParams

    seen: dict = {}
    monkeypatch.setattr(study, "run_station_lockstep", lambda *a, **k: seen.update(args=a, kwargs=k) or "result")
    config = study.StudyConfig(CONFIG, scene_name="row6")
    assert study.run_tool_session(config, 3, profile="paper", camera_hz=0.5, ssm=True, tracker_rate_hz=20.0,
                                  max_duration_s=99.0) == "result"
    scene, seed, tracker, tool = seen["args"]
    k = seen["kwargs"]
    assert seed == 3 and scene.name == "row6" and k["nominal_scene"].name == "row6"
    assert scene.wp_positions().shape == (6, 3) and not (scene.wp_positions() == k["nominal_scene"].wp_positions()).all(), \
        "layout 3 is randomised, the nominal scene is the file"
    assert tool == ToolParams.from_config(yaml.safe_load((CONFIG / "tool_paper.yaml").read_text()))
    assert k["safety"] == SsmParams.from_config(yaml.safe_load((CONFIG / "safety.yaml").read_text())["safety"])
    assert k["camera"].rate_hz == 0.5 and k["rate_hz"] == 20.0 and k["max_duration_s"] == 99.0 and k["population"] is None
    assert (tracker == config.T_base_tracker()).all()
    study.run_tool_session(study.StudyConfig(CONFIG), 0)
    k = seen["kwargs"]
    assert seen["args"][3] == ToolParams.from_config(yaml.safe_load((CONFIG / "tool.yaml").read_text()))
    assert k["camera"] is None and k["safety"] is None and k["rate_hz"] == 30.0


def test_event_diffs_takes_the_largest_shift_per_event_kind_and_inf_for_an_event_on_one_side_only() -> None:
    def summary(*wps: tuple[float | None, float | None, float | None]) -> dict:
        return {"workpieces": [dict(zip(study.EVENT_KEYS, w, strict=True)) for w in wps]}

    live = summary((1.0, 5.0, 7.5), (6.0, 9.25, 3.0))
    lock = summary((1.25, 5.0, 8.0), (6.0, 9.0, 1.0))
    assert study.event_diffs(live, lock) == {"human_start_s": 0.25, "human_end_s": 0.25, "robot_done_s": 2.0}
    missing = summary((1.0, 5.0, None), (6.0, 9.25, 3.0))
    assert study.event_diffs(missing, lock)["robot_done_s"] == math.inf
    assert study.event_diffs(missing, missing) == {"human_start_s": 0.0, "human_end_s": 0.0, "robot_done_s": 0.0}
    with pytest.raises(ValueError, match="1 against 2 WPs"):
        study.event_diffs(summary((1.0, 2.0, 3.0)), lock)


def test_a_live_trial_of_a_baseline_arm_gets_its_config_file(tmp_path: Path) -> None:
    """station.launch reads the baseline's YAML: the paper's Algorithm 2 its file, a variant a copy of
    config/baseline.yaml with the arm's rules written into the trial's directory, alg2 the launch's default."""
    import yaml

    from hrc_tool.experiment.study_live import live_args

    def args(arm: str) -> list[str]:
        spec = study.TrialSpec(0, arm, 1, (arm,))
        return live_args(spec, study.Condition(), 1.0, 100.0, tmp_path / arm, record=False)

    assert not [a for a in args("alg2") if a.startswith("baseline_config:=")]
    assert f"baseline_config:={CONFIG / 'baseline_paper.yaml'}" in args("alg2_paper")
    assert f"baseline_config:={tmp_path / 'alg2_scene_after_human' / 'baseline.yaml'}" in args("alg2_scene_after_human")
    block = yaml.safe_load((tmp_path / "alg2_scene_after_human" / "baseline.yaml").read_text())["baseline"]
    assert (block["sequence"], block["free_wp_rule"]) == ("scene", "after_human")
    assert block["max_linear_mps"] == 0.2                   # the rest is config/baseline.yaml's
