"""WPs moved in a running station (robot_sim + sim_camera + perception on a real roscore, tool off): robot_sim's
``sim/move_workpiece`` slides one WP and lifts another; perception re-publishes the WP poses and the goal poses
together within 3 delivered camera frames (5 Hz) of rest, and nothing in between; then the arm parks over a WP
and perception says the tags it hides are occluded by the arm (which tags it hides: a render of the same
state in this process, the simulator's ground truth)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from hrc_common.geometry import pose_matrix, quat_angle
from hrc_common.scene import load_scene
from hrc_perception.detector import TagDetector
from hrc_tool.sim import layout
from hrc_tool.sim.world import StationWorld, camera_spec

SCENE = load_scene(Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml")
RATE_HZ = 5.0
STATION = ("tool:=false", "human:=none", "monitor:=false", "output:=screen", f"camera_rate:={RATE_HZ:g}",
           "real_time_factor:=0", "wait_for_perception:=true")
MOVES = [{"wp": 1, "dx_m": 0.05, "dyaw_deg": 10.0, "duration_s": 1.2},                   # wp2 slid 5 cm, 10 deg
         {"wp": 0, "dx_m": -0.04, "dyaw_deg": -8.0, "duration_s": 1.2, "lift_m": 0.05}]  # wp1 lifted, put down
PARK_OVER = 2        # the arm's photo pose over wp3 hides wp4's tag from the world camera (test_raster)
POS_TOL_M, YAW_TOL_DEG = 0.003, 2.0   # perception's accuracy on the station renders (test_station)


def close(a: list[float], b: list[float]) -> bool:
    return bool(np.linalg.norm(np.subtract(a[:3], b[:3])) <= POS_TOL_M
                and math.degrees(float(quat_angle(np.array(a[3:]), np.array(b[3:])))) <= YAW_TOL_DEG)


def hidden_tags(truth: list[list[float]], q: np.ndarray, cache: Path) -> set[int]:
    """Tags the detector cannot read in the world camera's image with the WPs at ``truth`` and the arm at ``q``."""
    with StationWorld(SCENE, cache) as world:
        for i, p in enumerate(truth):
            world.set_wp_pose(i, pose_matrix(p[:3], p[3:]))
        world.set_joints(q)
        frame = world.render(camera_spec(SCENE.camera))
    sizes = {wp.tag_id: wp.tag_size_m for wp in SCENE.workpieces}
    seen = {d.id for d in TagDetector("accurate", tag_sizes_m=sizes).detect(frame.rgb, frame.K, encoding="rgb8")}
    return {wp.tag_id for wp in SCENE.workpieces} - seen


def test_moved_wps_are_republished_with_their_goal_poses_within_three_frames_of_rest(ros, tmp_path: Path) -> None:
    q_park = layout.reachable_photo_pose(SCENE.workpieces[PARK_OVER], SCENE)
    assert q_park is not None
    wall0 = time.monotonic()
    ros.launch("hrc_tool", "station.launch", *STATION)
    r = ros.drive("move_wp", 120.0, script="wp_move_driver.py", moves=MOVES, settle_s=1.0,
                  park_joints=q_park.tolist(), park_wp=PARK_OVER + 1)
    print(f"station session {time.monotonic() - wall0:.1f} s wall, of which the driver {r['wall_s']:.1f} s")

    # Bad moves: a clear error each, nothing moved (the ground truth before the first good move is the scene's).
    rejected = [e for e in r["errors"] if "rejecting sim/move_workpiece" in e and "nothing moved" in e]
    assert any("unknown WP 'wp9'" in e for e in rejected) and any("NaN" in e for e in rejected)
    assert any("off the table" in e for e in rejected), r["errors"]
    before = [m for m in r["truth"] if m["stamp"] < r["moves"][0]["t_cmd"]]
    for m in before:
        np.testing.assert_allclose(np.array(m["poses"])[:, :3], SCENE.wp_positions(), atol=1e-9)

    images = np.array(sorted(r["images"]))
    np.testing.assert_allclose(np.diff(images), 1.0 / RATE_HZ, atol=1e-6)   # every frame delivered, none skipped
    for mv in r["moves"]:
        i = mv["wp"]
        moving = [m for m in r["truth"] if m["stamp"] >= mv["t_cmd"]]
        final = moving[-1]["poses"][i]
        np.testing.assert_allclose(final[:3], mv["target"], atol=1e-9)
        t_rest = next(m["stamp"] for m in moving if np.allclose(m["poses"][i], final, atol=1e-12))
        old = next(m for m in reversed(r["truth"]) if m["stamp"] < mv["t_cmd"])["poses"][i]
        # The move lasts its duration from its first moved tick, and starts soon after the command: as fast as
        # possible the command's own trip to robot_sim costs a few ticks of sim time (up to ~30 ms beyond the 25 ms
        # the duration is allowed on a loaded machine), so it is bounded apart.
        t_start = next(m["stamp"] for m in moving if not np.allclose(m["poses"][i], old, atol=1e-12))
        print(f"wp{i + 1}: moving from {t_start:.3f} s (command {mv['t_cmd']:.3f} s), at rest at {t_rest:.3f} s")
        # (first moved tick to first tick at rest: the duration less a tick or two; two runs gave 1.18 s each)
        assert t_rest - t_start == pytest.approx(mv["duration_s"], abs=0.05)
        assert 0.0 <= t_start - mv["t_cmd"] <= 0.2, (t_start, mv["t_cmd"])
        # The first /workpieces/poses after the command that has the WP at its new place, and its frame.
        after = [p for p in r["poses"] if p["stamp"] > mv["t_cmd"]]
        new = next(p for p in after if close(p["poses"][i], final))
        frames_at_rest = int(np.sum((images >= t_rest - 1e-6) & (images <= new["stamp"] + 1e-6)))
        print(f"wp{i + 1}: at rest at {t_rest:.2f} s, re-published from the image of {new['stamp']:.2f} s "
              f"(frame {frames_at_rest} at rest; {1000 * np.linalg.norm(np.subtract(new['poses'][i][:3], final[:3])):.2f} mm)")
        assert new["stamp"] in images and frames_at_rest <= 3
        # Nothing published on the way (or after) that is neither where the WP was nor where it came to rest, and
        # the other WPs, at rest, where they truly are at each image's time.
        for p in after:
            assert close(p["poses"][i], old) or close(p["poses"][i], final), p
            truth_then = next(m for m in reversed(r["truth"]) if m["stamp"] <= p["stamp"] + 1e-9)["poses"]
            assert all(close(p["poses"][j], truth_then[j]) for j in range(SCENE.n_wp) if j != i), p
        # The goal poses of the same image, published with them: over the WP at its new place.
        goals = [g for g in r["goals"] if g["stamps"] == [new["stamp"]] * SCENE.n_wp]
        assert len(goals) == 1, [g["stamps"] for g in r["goals"]]
        top = np.add(final[:3], [0.0, 0.0, SCENE.workpieces[i].size_m[2] / 2.0])
        xyz = np.array(goals[0]["xyz"][i])
        assert len(xyz) > 0
        np.testing.assert_allclose(xyz[:, :2], np.broadcast_to(top[:2], xyz[:, :2].shape), atol=POS_TOL_M)
        np.testing.assert_allclose(xyz[:, 2], top[2] + SCENE.photo_standoff_m, atol=POS_TOL_M)

    # The arm parked over wp3: the tags the render shows hidden are reported "occluded by the arm", the others fresh.
    truth = r["truth"][-1]["poses"]
    hidden = hidden_tags(truth, q_park, tmp_path / "cache")
    assert hidden, "the photo pose over wp3 hides a tag (test_raster)"
    last = next(s for s in reversed(r["status"]) if s["t"] > r["t_park"])
    print(f"parked over wp{PARK_OVER + 1}: hidden tags {sorted(hidden)}, causes {last['causes']}")
    for wp in SCENE.workpieces:
        assert last["causes"][wp.name] == ("occluded by the arm" if wp.tag_id in hidden else ""), last
