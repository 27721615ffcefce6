"""The simulated station on a real roscore: robot_sim on sim time, sim_camera, the full session.

Each test launches station.launch with the parts it needs and drives it with
tests/integration/station_drivers.py (its own rospy node on sim time).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from hrc_common.geometry import quat_angle

HERE = Path(__file__).resolve().parent
SCENES = HERE.parents[1] / "catkin_ws/src/hrc_tool/config/scenes"
ROBOT_ONLY = ("tool:=false", "camera:=false", "human:=none", "monitor:=false", "workpieces_source:=none", "output:=screen")


def drive(ros, scenario: str, timeout_s: float = 60.0, **kwargs) -> dict:
    return ros.drive(scenario, timeout_s, script="station_drivers.py", **kwargs)


def _log_with(ros, text: str, timeout_s: float = 15.0) -> str:
    """roslaunch's output, once it holds ``text`` (or after ``timeout_s``): on a loaded machine the nodes' lines
    reach the file a few seconds after the driver is done."""
    deadline = time.monotonic() + timeout_s
    while True:
        log = (ros.tmp / "roslaunch_0.log").read_text(errors="replace")
        if text in log or time.monotonic() > deadline:
            return log
        time.sleep(0.5)


def window(rows: list, t0: float, t1: float) -> np.ndarray:
    arr = np.array(rows)
    return arr[(arr[:, 0] >= t0) & (arr[:, 0] <= t1)]


@pytest.mark.solo  # real time: a twist from the driver arriving late trips the 0.1 s watchdog
def test_twist_execution_in_sim_time_limits_watchdog_bad_twists_and_a_silent_stop(ros) -> None:
    ros.launch("hrc_tool", "station.launch", *ROBOT_ONLY, "real_time_factor:=1.0")
    r = drive(ros, "twist_phases")
    m, ee = r["marks"], r["ee"]

    # Constant twist: after the acceleration ramp (0.05 m/s / 0.64 m/s^2 = 0.08 s), displacement = v dt in sim time.
    seg = window(ee, m["constant"] + 0.4, m["constant_end"] - 0.05)
    dt = seg[-1, 0] - seg[0, 0]
    assert dt > 1.2
    expected = np.array(r["phases"]["constant"][:3]) * dt
    assert np.linalg.norm((seg[-1, 1:4] - seg[0, 1:4]) - expected) < 1e-3

    # Watchdog: no twist for 0.1 s -> ramp to rest; still well before the silence ends.
    rest = window(ee, m["silence"] + 0.35, m["silence_end"])
    assert np.abs(rest[:, 1:4] - rest[0, 1:4]).max() < 1e-5
    stopping = np.linalg.norm(rest[0, 1:4] - window(ee, m["silence"] - 0.02, m["silence"])[-1, 1:4])
    # |v| = 0.054 m/s: watchdog 0.1 s + the ramp + up to 0.1 s of sim time between the driver's last twist and
    # its arrival (a loaded 2-core machine delays delivery; a missing watchdog would drift for 0.5 s+).
    assert stopping <= 0.054 * 0.1 + 0.054**2 / (2 * 0.64) + 0.054 * 0.1 + 1e-3

    # Excessive twist: clipped to 0.2 m/s (EE speed measured from poses in sim time), joint speeds within limits.
    fast = window(ee, m["excessive"], m["excessive_end"])
    speeds = np.linalg.norm(np.diff(fast[:, 1:4], axis=0), axis=1) / np.diff(fast[:, 0])
    assert speeds.max() <= 0.2 * 1.03
    assert speeds.max() > 0.15
    joints = window(r["joints"], m["excessive"], m["excessive_end"])
    limits = np.radians([36, 36, 36, 48, 48, 48])
    assert np.all(np.abs(joints[:, 7:13]) <= limits + 1e-6)

    # NaN and oversized twists: rejected, the arm holds, the error is logged and names the fault.
    for phase in ("nan", "oversized"):
        held = window(ee, m[phase] + 0.45, m[phase + "_end"])
        assert np.abs(held[:, 1:4] - held[0, 1:4]).max() < 1e-5, phase
    errors = [msg for _, name, msg in r["errors"] if "robot_sim" in name]
    assert any("rejecting robot/twist" in e and "NaN" in e for e in errors)
    assert any("exceeds the rejection bound" in e for e in errors)
    # ... and the robot keeps working: a valid twist after the NaNs moves it again.
    resumed = window(ee, m["resume"] + 0.3, m["resume_end"])
    assert resumed[-1, 3] - resumed[0, 3] > 0.01

    # /robot/stop: obeyed while fresh; once its source falls silent, held only for stop_timeout_s (0.5 s), then
    # the arm holds still (not for ever on the last "go"); a fresh stop = false moves it again.
    held = window(ee, m["stop_true"] + 0.3, m["stop_true_end"])
    assert np.abs(held[:, 1:4] - held[0, 1:4]).max() < 1e-5
    going = window(ee, m["stop_false"] + 0.3, m["stop_false_end"])
    assert going[0, 3] - going[-1, 3] > 0.01
    silent = window(ee, m["stop_silent"], m["stop_silent_end"])
    still = window(ee, m["stop_silent"] + 0.5 + 0.1 + 0.2, m["stop_silent_end"])   # timeout, ramp, delivery slack
    assert silent[0, 3] - still[0, 3] > 0.01 and np.abs(still[:, 1:4] - still[0, 1:4]).max() < 1e-5
    back = window(ee, m["stop_back"] + 0.3, m["stop_back_end"])
    assert back[-1, 3] - back[0, 3] > 0.01
    assert "robot/stop stale" in _log_with(ros, "robot/stop fresh again")


def test_reaching_a_goal_pose_yields_exactly_one_goal_done_and_a_photo(ros) -> None:
    ros.launch("hrc_tool", "station.launch", *ROBOT_ONLY, "real_time_factor:=2.0")
    r = drive(ros, "photo_goal", wp=1, after_s=3.0)
    assert [wp for _, wp in r["done"]] == [1]
    ee = np.array(r["ee"])
    t_done = r["done"][0][0]
    near = ee[np.linalg.norm(ee[:, 1:4] - r["goal_xyz"][0], axis=1) < 0.01]
    assert near.size and t_done - near[0, 0] >= 1.0 - 0.02, "the photo counts only after holding 1 s"
    assert len(r["photos"]) == 1
    photo = r["photos"][0]
    assert photo["size"] == [320, 240] and photo["encoding"] == "rgb8"
    assert photo["tags"] == [1], "the EE camera photo shows the WP's own tag"


def test_world_camera_publishes_images_whose_tags_the_detector_reads(ros) -> None:
    ros.launch("hrc_tool", "station.launch", *ROBOT_ONLY, "camera:=true", "camera_rate:=5", "real_time_factor:=1.0")
    r = drive(ros, "camera_frames", n=2, hand_xyz=[0.7, 0.0, 0.15], elbow_xyz=[0.95, -0.05, 0.25])
    frames = r["frames"] + r["with_human"]
    fy = 720 / (2 * np.tan(np.radians(22.5)))
    for f in frames:
        assert f["frame_id"] == f["info_frame"] == "camera_color_optical_frame"
        assert f["size"] == [1280, 720]
        assert np.allclose(f["K"], [fy, 0, 639.5, 0, fy, 359.5, 0, 0, 1])
        assert f["tags"] == [0, 1, 2, 3]
    stamps = [f["stamp"] for f in frames]
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False)), "stamped with advancing sim time"
    assert np.allclose([g[1] for g in r["gt"]], [-0.3, -0.1, 0.1, 0.3])
    # The skeleton's hand is drawn (skin colour) where it projects; before the skeleton, the table is there.
    table = np.array([f["hand_px_rgb"] for f in r["frames"]])
    hand = np.array([f["hand_px_rgb"] for f in r["with_human"]])
    assert np.all(np.abs(hand - table).sum(axis=1) > 60)
    assert np.all(hand[:, 0] > hand[:, 2] + 30), "skin is redder than blue"


CAMERA_640 = ("camera:=true", "camera_rate:=5", "camera_width:=640", "camera_height:=360")
PERIOD_NS = 200_000_000   # 5 Hz


def test_as_fast_as_possible_every_camera_frame_shows_its_stamp_at_the_rate_asked(ros) -> None:
    # robot_sim + sim_camera as fast as possible while the arm turns back and forth: the clock gate holds sim
    # time for each due frame, so every image is stamped k / 5 Hz, none is missing, and each shows the arm at
    # its stamp: rendered again offline from the joint state recorded at that stamp, it is identical pixel for
    # pixel, while the renders one control tick (10 ms) earlier or later differ (so this can fail).
    ros.launch("hrc_tool", "station.launch", *ROBOT_ONLY, *CAMERA_640, "real_time_factor:=0")
    r = drive(ros, "causal_frames", timeout_s=240.0, sim_s=10.0)
    frames = r["frames"]   # robot_sim held sim time at 0 for the camera's first frame: none skipped from the start
    assert len(frames) >= 40, len(frames)
    stamps = np.array([f["stamp_ns"] for f in frames])
    assert np.all(stamps % PERIOD_NS == 0), "stamped k / rate exactly"
    assert np.all(np.diff(stamps) == PERIOD_NS), "no frame missing, none twice"
    seconds = stamps // 1_000_000_000
    full = range(int(seconds[0]) + 1, int(seconds[-1]))
    assert [int(np.sum(seconds == sec)) for sec in full] == [5] * len(full), "the rate asked is the rate delivered"
    early = [f for f in frames if f["before_joint_record"]]
    assert len(early) <= 3, "only images before the joint-state subscription connected lack a joint record"
    frames = [f for f in frames if not f["before_joint_record"]]
    missing = [f["stamp_ns"] * 1e-9 for f in frames if not f["joint_state_at_stamp"]]
    assert not missing, f"a joint state at every frame's stamp; none at {missing}"
    assert all(f["diff_at_stamp"] == 0.0 for f in frames), [round(f["diff_at_stamp"], 3) for f in frames]
    moving = [f for f in frames if min(f["diff_before"] or 0.0, f["diff_after"] or 0.0) > 0.0]
    assert len(moving) >= 0.8 * len(frames), "the arm must move between ticks, or the content check proves nothing"
    log = _log_with(ros, "clock gate: sim_camera at 5.0 Hz")
    assert "clock gate: sim_camera at 5.0 Hz" in log and "no frame from sim_camera within" not in log


def test_a_killed_camera_holds_the_clock_only_until_the_timeout_and_is_waited_for_again_after_respawn(ros) -> None:
    config = yaml.safe_load((SCENES.parent / "sim.yaml").read_text())
    config["robot_sim"]["camera_timeout_s"] = 2.0
    sim_config = ros.tmp / "sim.yaml"
    sim_config.write_text(yaml.safe_dump(config))
    ros.launch("hrc_tool", "station.launch", *ROBOT_ONLY, *CAMERA_640, "real_time_factor:=0", f"sim_config:={sim_config}")
    r = drive(ros, "causal_frames", timeout_s=240.0, sim_s=60.0, kill_camera_at_s=4.0, check_content=False)
    log = _log_with(ros, "clock gate: sim_camera did not finish frame")
    assert "clock gate: sim_camera did not finish frame" in log and "within 2." in log, log[-3000:]
    wall_kill, sim_kill = r["killed_at"]
    clock = np.array(r["clock"])
    after = clock[clock[:, 0] > wall_kill]
    assert after[-1, 1] > sim_kill + 20.0, "the clock runs on without the camera"
    # The hold (no /clock at all while robot_sim waits): the timeout, at the dead camera's next due frame.
    soon = clock[(clock[:, 1] >= sim_kill - 0.5) & (clock[:, 1] < sim_kill + 4.0)]
    held = np.diff(soon[:, 0]).max()
    assert 1.9 < held < 3.5, held
    # The respawned camera announces itself and is waited for again: on the grid, none missing.
    assert log.count("clock gate: sim_camera at 5.0 Hz") >= 2
    respawned = [f["stamp_ns"] for f in r["frames"] if f["stamp_ns"] * 1e-9 > sim_kill + 1.0][1:]
    assert len(respawned) >= 10
    assert np.all(np.diff(respawned) == PERIOD_NS)


def _write_scene(tmp: Path, edit) -> Path:
    data = yaml.safe_load((SCENES / "table1.yaml").read_text())
    edit(data)
    path = tmp / "scene.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(("scene_name", "seed"), [("table1", -1), ("table1", 5), ("row6", 3)])
def test_perceived_wp_poses_match_the_simulator_through_the_extrinsics_file(ros, scene_name: str, seed: int) -> None:
    # sim_camera renders -> perception (tags, the committed extrinsics YAML) -> /workpieces/poses, against
    # robot_sim's ground truth: checks the camera, extrinsics and tag conventions agree end to end.
    ros.launch("hrc_tool", "station.launch", "tool:=false", "human:=none", "monitor:=false", "output:=screen",
               f"scene_name:={scene_name}", f"randomise_seed:={seed}", "real_time_factor:=1.0")
    r = drive(ros, "wp_poses", timeout_s=90.0)
    assert set(r) == {"perceived", "truth"}, f"got only {sorted(r)}"
    perceived, truth = np.array(r["perceived"]), np.array(r["truth"])
    assert perceived.shape == truth.shape
    errors_mm = 1000.0 * np.linalg.norm(perceived[:, :3] - truth[:, :3], axis=1)
    print(f"WP position errors mm: {np.round(errors_mm, 2).tolist()}")
    assert np.all(errors_mm < 3.0), errors_mm
    yaw_err_deg = np.degrees([quat_angle(a, b) for a, b in zip(perceived[:, 3:], truth[:, 3:], strict=True)])
    # The station camera samples one point per pixel (sim.yaml supersample 1): a tag edge within ~1 deg of
    # a pixel row is a straight run of pixels, its place known only to +-0.5 px, so a ~30 px tag's yaw only
    # to about atan(1 / 30) = 1.9 deg (issue 17: table1 seed 5 gives 1.2 / 1.4 deg on two WPs whose edges
    # are 0.9 deg off the rows; the detector before issue 17 gave 0.76 deg there, by the same limit).
    assert np.all(yaw_err_deg < 2.0), yaw_err_deg


def test_gui_without_a_display_runs_headless(ros) -> None:
    ros.env.pop("DISPLAY", None)
    ros.env.pop("WAYLAND_DISPLAY", None)
    proc = ros.launch("hrc_tool", "station.launch", *ROBOT_ONLY, "gui:=true")
    drive(ros, "startup_errors", wait_s=0.5)  # sim time advances: robot_sim is up and stepping
    assert proc.poll() is None
    assert "gui:=true but no DISPLAY is set: running headless" in (ros.tmp / "roslaunch_0.log").read_text()


def test_unreachable_wp_is_reported_at_start_up(ros) -> None:
    def far(d):
        d["table"]["size_m"] = [4.0, 2.0, 0.75]
        d["workpieces"][3]["position_m"] = [1.6, 0.3, 0.02]

    scene = _write_scene(ros.tmp, far)
    ros.launch("hrc_tool", "station.launch", *ROBOT_ONLY, f"scene:={scene}")
    drive(ros, "startup_errors", wait_s=0.5)
    log = (ros.tmp / "roslaunch_0.log").read_text()
    assert "WP 3 (wp4) is unreachable" in log


def test_invalid_scene_stops_the_station_with_a_message_naming_the_field(ros) -> None:
    scene = _write_scene(ros.tmp, lambda d: d["workpieces"][1]["tag"].pop("size_m"))
    proc = ros.launch("hrc_tool", "station.launch", *ROBOT_ONLY, f"scene:={scene}")
    deadline = time.monotonic() + 40.0
    while proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert proc.poll() is not None, "robot_sim is required: a bad scene must end the launch"
    assert "workpieces[1].tag.size_m: missing" in (ros.tmp / "roslaunch_0.log").read_text()


@pytest.mark.xdist_group("station_sessions")   # with test_study_modes' sessions: one at a time
@pytest.mark.timeout(200)
@pytest.mark.parametrize(("scene", "seed", "source", "camera"), [
    # The main job's stack: WP poses from AprilTags in the rendered camera images, a simulated participant.
    # Paced (1.5x real time, camera at 2 Hz): as fast as possible, the 1280x720 renders starve the tool of
    # CPU on 2 cores, hand samples arrive in bursts and Algorithm I's timers are held for too long.
    ("table1.yaml", -1, "perception", ("real_time_factor:=1.5", "camera_rate:=2", "camera_width:=1280", "camera_height:=720")),
    # (Six WPs in randomised layouts, as fast as possible: test_study_modes runs three row6 sessions live with
    # perception on the rendered camera and checks completion and every constraint; this test's row6/oracle case,
    # 57 s of suite time, was dropped for them. The oracle WP source: the fault campaign.)
])
def test_full_station_session_completes_with_one_photo_per_wp(ros, scene: str, seed: int, source: str, camera) -> None:
    names = [w["name"] for w in yaml.safe_load((SCENES / scene).read_text())["workpieces"]]
    proc = ros.launch("hrc_tool", "station.launch", f"scene:={SCENES / scene}", f"randomise_seed:={seed}",
                      f"workpieces_source:={source}", "human:=participant", "seed:=3", *camera)
    deadline = time.monotonic() + 180.0
    while proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.5)
    log = (ros.tmp / "roslaunch_0.log").read_text()
    assert "session complete" in log, log[-3000:]
    for name in names:
        # session_monitor's console (its stdout): each event once, as it happens (the summary after it has no timeline)
        assert log.count(f"robot finished 'take WP photo' on {name}\n") == 1, name
        assert log.count(f"on {name}\n") >= 3, f"{name}: human start + finish and the robot's photo"


# station.launch algorithm:=2 (the baseline node in place of the tool, its fixed photo order, photos after the announced
# completions) is checked on test_study_modes' Algorithm 2 trial, live and in lockstep (check_the_baseline); this
# module's own baseline session, the same trial with oracle WPs, was dropped for it (50 s of suite time).
