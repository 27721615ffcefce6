"""The hard simulated participant (HardParams, difficulty hard): tracking gaps, work motion over the WP,
tracker rate, bursts with their original stamps, determinism, the clean participant untouched, and
(with the Kinect dataset) reaches within the dataset's p5-p95."""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from hrc_calibration.extrinsics import load_extrinsics
from hrc_common.scene import load_scene
from hrc_tool.experiment.lockstep import LockstepRobot
from hrc_tool.human.participant import ParticipantStep, SimulatedParticipant, run_until_done
from hrc_tool.human.participant_params import WORKING, ParticipantPopulation, ParticipantScene
from hrc_tool.human.playback import ParticipantSource
from hrc_tool.human.population import (
    hard_population,
    make_participant,
    participant_scene,
    population_from_config,
    scale_task_times,
)
from hrc_tool.human.realism import (
    DATASET_HOWTO,
    DATASET_RATE_HZ,
    MEASURES,
    load_dataset_reaches,
    reach_measures,
    run_participants,
    within_band,
)

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "catkin_ws/src/hrc_tool"
EXT = load_extrinsics(PKG / "config/extrinsics/sim_tracker.yaml")


def station(name: str = "table1", scale: float = 0.3) -> ParticipantScene:
    scene = load_scene(PKG / f"config/scenes/{name}.yaml")
    return scale_task_times(participant_scene(scene, EXT.T_parent_child, EXT.child_frame), scale)


def no_dropouts(pop: ParticipantPopulation, **hard: object) -> ParticipantPopulation:
    """The hard population without single-frame dropouts (every missing frame is then a gap)."""
    base = dataclasses.replace(pop.base, frame_dropout_probability=0.0,
                               hard=dataclasses.replace(pop.base.hard, **hard))  # type: ignore[arg-type]
    return dataclasses.replace(pop, noise=dataclasses.replace(pop.noise, dropout_probability=0.0), base=base)


def lockstep(scene: ParticipantScene, seed: int, pop: ParticipantPopulation | None, rate_hz: float = 30.0
             ) -> tuple[SimulatedParticipant, list[ParticipantStep]]:
    p = make_participant(scene, seed, pop)
    robot = LockstepRobot(scene.wp_xyz, scene.constraints)
    return p, run_until_done(p, max_duration_s=300.0, rate_hz=rate_hz, robot=robot)


def drive(scene: ParticipantScene, seed: int, pop: ParticipantPopulation, rate_hz: float
          ) -> tuple[SimulatedParticipant, list[tuple[float, list]]]:
    """ParticipantSource driven at its own next_due_s: (call time, frames returned) per call."""
    p = make_participant(scene, seed, pop)
    source = ParticipantSource(p, 0.0, rate_hz)
    robot = LockstepRobot(scene.wp_xyz, scene.constraints)
    calls: list[tuple[float, list]] = []
    previous = None
    while not source.finished and source.next_due_s < 300.0:
        now = source.next_due_s
        done, ee = robot(now, previous)
        frames = source.step(now, done, ee)
        calls.append((now, frames))
        if frames:
            previous = ParticipantStep(now, frames[-1].frame, np.zeros(3), frames[-1].true_joints_base, "right",
                                       frames[-1].state, -1, tuple(e for f in frames for e in f.events))
    return p, calls


def missing_runs(has_hand: np.ndarray) -> list[tuple[int, int]]:
    """(first index, length) of every run of frames without a hand."""
    runs, start = [], None
    for i, ok in enumerate(has_hand):
        if not ok and start is None:
            start = i
        if ok and start is not None:
            runs.append((start, i - start))
            start = None
    return runs


# --- tracking gaps -------------------------------------------------------------------------------


@pytest.mark.parametrize("rate_hz", [20.0, 30.0])
def test_gaps_last_0_3_to_1_0_s_measured_from_the_output_including_dwells(rate_hz: float) -> None:
    pop = no_dropouts(hard_population(), gap_rate_per_s=0.5, burst_rate_per_s=0.0)
    scene = station(scale=1.0)
    p, calls = drive(scene, 2, pop, rate_hz)
    frames = [f for _, fs in calls for f in fs]
    has_hand = np.array([f.hand is not None for f in frames])
    runs = missing_runs(has_hand)
    assert len(runs) >= 10
    lengths_s = np.array([n / rate_hz for _, n in runs])      # time without a hand pose sample
    assert np.all(lengths_s >= 0.3 - 1e-9) and np.all(lengths_s <= 1.0 + 1e-9), lengths_s
    assert lengths_s.max() - lengths_s.min() > 0.3             # spread over the range, not one length
    states = [frames[i].state for i, _ in runs]
    assert WORKING in states                                    # gaps during dwells too
    duration = frames[-1].time_s
    assert 0.5 * 0.5 * duration < len(runs) < 2.0 * 0.5 * duration  # about the requested rate


def test_gap_frames_carry_no_tracked_joint_and_are_recorded_as_such() -> None:
    p, steps = lockstep(station(), 1, no_dropouts(hard_population(), gap_rate_per_s=0.5))
    gap = np.array([s.gap for s in steps])
    assert gap.any()
    session = p.session()
    assert np.all(session.tracking[gap] == 0) and np.all(np.isnan(session.positions_m[gap]))
    assert np.all(session.tracking[~gap] > 0)


# --- work motion ------------------------------------------------------------------------------


@pytest.mark.parametrize("scene_name", ["table1", "row6"])
def test_working_hand_moves_5_to_15_cm_inside_the_wp_footprint(scene_name: str) -> None:
    scene = station(scene_name, scale=0.5)
    n_tasks = 0
    for seed in range(3):
        p, steps = lockstep(scene, seed, hard_population())
        margin = p.params.hard.work_edge_margin_m
        for wp in range(scene.n_wp):
            hand = np.array([s.true_hand_xyz for s in steps if s.state == WORKING and s.target_wp == wp])
            if len(hand) == 0:
                continue
            n_tasks += 1
            xy = hand[:, :2]
            travel = max(float(np.linalg.norm(a - b)) for a in xy[:: 5] for b in xy[:: 5])
            assert 0.05 - 1e-6 <= travel <= 0.15 + 1e-6, (scene_name, seed, wp, travel)
            centre, axis, half_length, half_width = p.wp_footprint(wp)
            along = (xy - centre) @ axis
            across = (xy - centre) @ np.array([-axis[1], axis[0]])
            assert np.all(np.abs(along) <= half_length - margin + 1e-9)
            assert np.all(np.abs(across) <= half_width - margin + 1e-9)
            assert np.allclose(hand[:, 2], scene.wp_xyz[wp][2] + p.params.hover_m)
    assert n_tasks >= 3 * scene.n_wp - 1


# --- tracker rate and bursts ------------------------------------------------------------------


@pytest.mark.parametrize("rate_hz", [20.0, 30.0])
def test_frames_come_at_the_requested_rate(rate_hz: float) -> None:
    p, calls = drive(station(), 4, hard_population(), rate_hz)
    stamps = np.array([f.time_s for _, fs in calls for f in fs])
    np.testing.assert_allclose(np.diff(stamps), 1.0 / rate_hz, atol=1e-9)
    assert len(stamps) == len(calls)  # one frame per tick; bursts only move frames between ticks


def test_bursts_deliver_held_frames_in_a_clump_with_their_original_stamps() -> None:
    rate = 30.0
    p, calls = drive(station(), 5, no_dropouts(hard_population(), gap_rate_per_s=0.0, burst_rate_per_s=0.5), rate)
    clumps = [(now, fs) for now, fs in calls if len(fs) > 1]
    assert len(clumps) >= 5 and len(p.bursts) >= len(clumps)
    assert sum(len(fs) - 1 for _, fs in clumps) == len([c for c in calls if not c[1]])  # ticks that sent nothing
    for now, frames in clumps:
        stamps = np.array([f.time_s for f in frames])
        assert stamps[-1] == pytest.approx(now)                      # released with the frame due now
        np.testing.assert_allclose(np.diff(stamps), 1.0 / rate, atol=1e-9)  # each with its own capture stamp
        assert now - stamps[0] >= 0.1 - 1e-9 and now - stamps[0] <= 0.4 + 1.0 / rate
        assert any(abs(start - stamps[0]) < 1e-9 for start, _ in p.bursts)
    stamps = np.array([f.time_s for _, fs in calls for f in fs])
    np.testing.assert_allclose(np.diff(stamps), 1.0 / rate, atol=1e-9)  # nothing lost, nothing twice, in order


# --- determinism and the clean participant -----------------------------------------------------


def session_digest(p: SimulatedParticipant, steps: list[ParticipantStep]) -> str:
    h = hashlib.sha256()
    s = p.session()
    for a in (s.times_s, s.positions_m, s.tracking, np.array([x.true_hand_xyz for x in steps])):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr([(e.kind, int(e.wp), e.time_s) for x in steps for e in x.events]).encode())
    h.update(repr([(x.held, x.gap) for x in steps]).encode())
    return h.hexdigest()


def test_same_seed_same_output_other_seed_differs() -> None:
    scene = station()
    a, b, c = (session_digest(*lockstep(scene, seed, hard_population(), 20.0)) for seed in (3, 3, 4))
    assert a == b and a != c


def test_clean_participant_is_unchanged() -> None:
    # The clean participant seed 0 on Table 1 (task times x 0.3) at 30 Hz, recorded when its choices and its
    # tracker's per-frame draws were given separate streams (2026-12-16): events by frame index and the count
    # of tracked joints exactly, the mean positions to a tolerance (floats may differ in the last bits on
    # another CPU).
    p, steps = lockstep(station(), 0, None)
    events = [(str(e.kind), int(e.wp), int(round(e.time_s * 30))) for x in steps for e in x.events]
    assert events == CLEAN_SEED0_EVENTS
    s = p.session()
    assert (len(s.times_s), int((s.tracking > 0).sum())) == (749, 10995)
    assert float(np.nanmean(s.positions_m)) == pytest.approx(0.6231561734364056, abs=1e-9)
    assert float(np.mean([x.true_hand_xyz for x in steps])) == pytest.approx(0.18587302319951782, abs=1e-9)


def test_disabled_hard_knobs_change_nothing_and_hard_keeps_the_clean_choices() -> None:
    scene = station()
    pop = ParticipantPopulation()
    off = dataclasses.replace(pop, base=dataclasses.replace(pop.base, hard=dataclasses.replace(
        hard_population().base.hard, enabled=False)))
    assert session_digest(*lockstep(scene, 6, off)) == session_digest(*lockstep(scene, 6, pop))
    clean, hard = lockstep(scene, 6, pop)[0], lockstep(scene, 6, hard_population())[0]
    assert [t.wp for t in clean.completed_tasks] == [t.wp for t in hard.completed_tasks]


def test_yaml_hard_block_is_the_built_in_preset_and_clean_is_the_default() -> None:
    config = yaml.safe_load((PKG / "config/human.yaml").read_text())
    assert config["difficulty"] == "clean"
    assert population_from_config(config["population"], "hard", config["hard"]) == hard_population()
    assert population_from_config(config["population"]) == ParticipantPopulation()
    assert population_from_config(config["population"], "clean", config["hard"]) == ParticipantPopulation()


def test_hard_reaches_are_slower_and_curved_in_the_noise_free_path() -> None:
    scene = station()
    clean = run_participants(lambda s: make_participant(scene, s), range(4), 30.0,
                             lambda _p: LockstepRobot(scene.wp_xyz, scene.constraints))
    hard = run_participants(lambda s: make_participant(scene, s, hard_population()), range(4), 30.0,
                            lambda _p: LockstepRobot(scene.wp_xyz, scene.constraints))
    i = {k: n for n, k in enumerate(MEASURES)}
    assert np.median(clean.true_measures[:, i["chord_path"]]) > 0.999
    assert 0.85 < np.median(hard.true_measures[:, i["chord_path"]]) < 0.99
    assert np.median(hard.true_measures[:, i["duration_s"]]) > 1.5 * np.median(clean.true_measures[:, i["duration_s"]])
    # smooth tracker noise: the tracker-view peak speed stays near the true one (clean: several times higher)
    assert np.median(hard.measures[:, i["peak_speed_mps"]]) < 1.3 * np.median(hard.true_measures[:, i["peak_speed_mps"]])
    assert np.median(clean.measures[:, i["peak_speed_mps"]]) > 2.0 * np.median(clean.true_measures[:, i["peak_speed_mps"]])


def test_bad_hard_settings_are_rejected() -> None:
    from hrc_common.errors import InputError

    for key, value in (("gap_duration_s", [1.0, 0.3]), ("work_points", 0), ("reach_peak_fraction", [0.0, 0.5]),
                       ("smooth_noise_tau_s", 0.0), ("gap_rate_per_s", -1.0)):
        with pytest.raises(InputError, match=key):
            population_from_config({}, "hard", {"base": {"hard": {key: value}}})
    with pytest.raises(InputError, match="difficulty"):
        population_from_config({}, "harder")
    bare = dataclasses.replace(station(), wp_size_m=None)
    with pytest.raises(InputError, match="WP sizes"):
        lockstep(bare, 0, hard_population())


# --- the Kinect dataset -----------------------------------------------------------------------


DATA = os.environ.get("HRC_KINECT_DATA", "")


@pytest.mark.skipif(not (DATA and Path(DATA).is_file()),
                    reason=f"Kinect dataset not available (HRC_KINECT_DATA); {DATASET_HOWTO}")
def test_hard_participant_reaches_fall_within_the_dataset_p5_p95() -> None:
    dataset = np.array([reach_measures(r, DATASET_RATE_HZ) for r in load_dataset_reaches(DATA)])
    assert len(dataset) == 356
    scene = station()
    hard = run_participants(lambda s: make_participant(scene, s, hard_population()), range(20), DATASET_RATE_HZ,
                            lambda _p: LockstepRobot(scene.wp_xyz, scene.constraints))
    lo, hi = np.percentile(dataset[:, 1], [5, 95])
    band = hard.measures[(hard.measures[:, 1] >= lo) & (hard.measures[:, 1] <= hi)]
    assert len(band) >= 20
    verdict = within_band(band, dataset)
    assert all(ok for *_, ok in verdict.values()), verdict
    everything = within_band(hard.measures, dataset)  # all reaches: all but the distance (Table 1's layout)
    assert all(ok for name, (*_, ok) in everything.items() if name != "distance_m"), everything
    clean = run_participants(lambda s: make_participant(scene, s), range(10), 30.0,
                             lambda _p: LockstepRobot(scene.wp_xyz, scene.constraints))
    assert not within_band(clean.measures, dataset)["chord_path"][3]  # the clean participant is not like it


CLEAN_SEED0_EVENTS = [
    ("reach_started", 0, 30), ("task_started", 0, 56), ("task_completed", 0, 272), ("reach_started", 1, 272),
    ("task_started", 1, 287), ("task_completed", 1, 409), ("reach_started", 2, 409), ("task_started", 2, 425),
    ("task_completed", 2, 559), ("reach_started", 3, 559), ("task_started", 3, 574), ("task_completed", 3, 725),
    ("reach_started", -1, 725), ("finished", -1, 748),
]
