"""The "take WP photo" state machine and the completion sound."""

from __future__ import annotations

import wave
from pathlib import Path

import numpy as np
import pytest

from hrc_common.geometry import quat_from_rpy
from hrc_tool.sim import sound
from hrc_tool.sim.photo_task import PhotoParams, PhotoTask

DOWN = quat_from_rpy(np.pi, 0.0, 0.0)
GOALS = [
    (np.array([[0.45, -0.3, 0.19]]), DOWN[None, :]),
    (np.array([[0.45, -0.1, 0.19], [0.45, -0.1, 0.19]]), np.array([DOWN, quat_from_rpy(np.pi, 0.0, np.pi)])),
    (np.zeros((0, 3)), np.zeros((0, 4))),
]


def drive(task: PhotoTask, xyz, quat, possible, t0: float = 0.0, t1: float = 3.0, dt: float = 0.01) -> list[tuple[float, int]]:
    events = []
    for k in range(int(round((t1 - t0) / dt))):
        now = t0 + k * dt
        done = task.update(now, np.asarray(xyz), np.asarray(quat), possible, GOALS)
        if done >= 0:
            events.append((now, done))
    return events


def test_reaching_a_possible_goal_gives_exactly_one_done_after_the_hold() -> None:
    task = PhotoTask(PhotoParams(hold_s=1.0))
    events = drive(task, [0.452, -0.103, 0.19], quat_from_rpy(np.pi, 0.03, np.pi), possible=[0, 1])
    assert len(events) == 1
    t, wp = events[0]
    assert wp == 1
    assert t == pytest.approx(1.0, abs=0.011)  # entered at t = 0, held 1 s
    assert task.done == {1}
    assert drive(task, [0.45, -0.1, 0.19], DOWN, possible=[0, 1], t0=3.0, t1=6.0) == []


def test_no_photo_of_a_wp_that_is_not_a_possible_goal() -> None:
    task = PhotoTask(PhotoParams())
    assert drive(task, [0.45, -0.3, 0.19], DOWN, possible=[1, 2]) == []
    assert not task.holding


@pytest.mark.parametrize("xyz, quat", [
    ([0.45, -0.3 + 0.011, 0.19], DOWN),                       # 11 mm off, tolerance 10 mm
    ([0.45, -0.3, 0.19], quat_from_rpy(np.pi - 0.1, 0.0, 0.0)),  # 5.7 deg tilted, tolerance 5 deg
])
def test_no_photo_outside_the_tolerances(xyz, quat) -> None:
    assert drive(PhotoTask(PhotoParams()), xyz, quat, possible=[0]) == []


def test_a_started_photo_completes_even_if_the_wp_stops_being_possible() -> None:
    task = PhotoTask(PhotoParams(hold_s=0.5))
    assert task.update(0.0, GOALS[0][0][0], DOWN, [0], GOALS) == -1
    assert task.holding
    assert task.update(0.3, GOALS[0][0][0] + 0.05, DOWN, [], GOALS) == -1
    assert task.update(0.5, GOALS[0][0][0] + 0.05, DOWN, [], GOALS) == 0


def test_without_goal_poses_nothing_happens() -> None:
    task = PhotoTask(PhotoParams())
    assert task.update(0.0, GOALS[0][0][0], DOWN, [0], None) == -1
    assert not task.holding


def test_photo_params_reject_nonsense() -> None:
    with pytest.raises(ValueError, match="hold_s"):
        PhotoParams(hold_s=-1.0)


def test_chime_is_a_valid_short_wav(tmp_path: Path) -> None:
    path = sound.write_chime(tmp_path)
    with wave.open(str(path)) as wav:
        assert (wav.getnchannels(), wav.getsampwidth(), wav.getframerate()) == (1, 2, sound.SAMPLE_RATE_HZ)
        frames = np.frombuffer(wav.readframes(wav.getnframes()), dtype=np.int16)
    assert 0.2 < frames.size / sound.SAMPLE_RATE_HZ < 0.5
    assert np.abs(frames).max() > 10000
    assert abs(int(frames[0])) < 500 and abs(int(frames[-1])) < 500  # faded: no click
    assert sound.write_chime(tmp_path) == path


def test_playing_without_a_player_is_a_quiet_no() -> None:
    assert sound.play(Path("/nonexistent.wav"), None) is False
    assert sound.play(Path("/nonexistent.wav"), ["/nonexistent/player"]) is False
