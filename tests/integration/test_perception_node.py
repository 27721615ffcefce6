"""The perception node on a real roscore, fed rendered Table 1 frames by a test driver node."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import cv2
import numpy as np
import pytest
import rosgraph
import yaml
from conftest import stop_process
from perception_driver import MASKED_S

from hrc_common.scene import load_scene
from hrc_perception.detector import project_points
from hrc_perception.tags import PRINTED_PER_TAG_SIZE, tag_corners_tag
from hrc_tool.sim.render import TagScene
from hrc_tool.sim.scene_render import boxes_from_scene, camera_from_scene

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SCENE = REPO / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml"
EXTRINSICS = REPO / "catkin_ws/src/hrc_tool/config/extrinsics/sim_table1_camera.yaml"


@pytest.fixture(scope="module")
def frames(tmp_path_factory) -> Path:
    """Table 1 at the scene camera's 1280x720, and the same frame with the last WP's tag painted over."""
    tmp = tmp_path_factory.mktemp("perception_frames")
    scene = load_scene(SCENE)
    boxes = boxes_from_scene(scene)
    with TagScene(boxes, tmp / "cache") as ts:
        r = ts.render(camera_from_scene(scene), supersample=2)
    last = boxes[-1]
    printed = tag_corners_tag(last.tag_size_m * PRINTED_PER_TAG_SIZE * 1.1)
    outline = project_points(r.T_camera_tag[last.tag_id], printed, r.K)
    masked = r.rgb.copy()
    cv2.fillConvexPoly(masked, np.round(outline).astype(np.int32), (140, 115, 90))
    # The first WP's tag (with its white border) a second time, 1.5 tag widths further down the image.
    first = boxes[0]
    outline = project_points(r.T_camera_tag[first.tag_id], tag_corners_tag(first.tag_size_m * PRINTED_PER_TAG_SIZE), r.K)
    (x0, y0), (x1, y1) = np.floor(outline.min(axis=0)).astype(int), np.ceil(outline.max(axis=0)).astype(int) + 1
    dy = int(1.5 * (y1 - y0))
    duplicate = r.rgb.copy()
    duplicate[y0 + dy:y1 + dy, x0:x1] = r.rgb[y0:y1, x0:x1]
    path = tmp / "frames.npz"
    np.savez(path, full=r.rgb, masked=masked, duplicate=duplicate, K=r.K)
    return path


def _between(rows, t_a, t_b):
    return [v for t, v in rows if t_a <= t < t_b]


CONFIG = REPO / "catkin_ws/src/hrc_tool/config/perception.yaml"


# The fast-mode run also checks the nominal fallback: 2 s into the 4 s "masked" phase (WP4's tag hidden)
# it publishes WP4 at the scene file's pose; the accurate run keeps the default 5 s (nothing in 4 s). The
# phase outlasts the fallback by 2 s so that a loaded machine still shows the 2 Hz status after it.
@pytest.mark.parametrize(("mode", "fallback_s"), [("accurate", None), ("fast", 2.0)])
def test_perception_node_table1_poses_and_bad_inputs(ros, frames, tmp_path, mode, fallback_s):
    config = yaml.safe_load(CONFIG.read_text())
    if fallback_s is not None:
        config["nominal_fallback_after_s"] = fallback_s
    assert config["nominal_fallback_after_s"] > MASKED_S or fallback_s is not None, "the masked phase must stay unpublished"
    (tmp_path / "perception.yaml").write_text(yaml.safe_dump(config))
    ros.launch("hrc_tool", "perception.launch", f"scene:={SCENE}", f"extrinsics:={EXTRINSICS}", f"mode:={mode}",
               f"config:={tmp_path / 'perception.yaml'}")
    out = tmp_path / "perception.json"
    done = subprocess.run([sys.executable, str(HERE / "perception_driver.py"), str(frames), str(out)], env=ros.env,
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, f"driver failed:\n{done.stdout}\n{done.stderr}"
    r = json.loads(out.read_text())
    m, errors = r["marks"], r["errors"]
    scene = load_scene(SCENE)

    def errors_in(phase):
        return [msg for t, name, msg in errors if m[phase] <= t < m[phase + "_end"] + 0.3 and "perception" in name]

    # Constraints straight from the scene, latched from the start.
    assert r["constraints"] and r["constraints"][0][1] == scene.constraints().tolist()

    # No CameraInfo for 1.5 s (within the 5 s a camera driver may take): the images are refused quietly, no
    # warning or error on rosout, and the status says why.
    def logged_in(phase):
        return [msg for t, name, msg in errors + r["warnings"]
                if m[phase] <= t < m[phase + "_end"] + 0.3 and "perception" in name]

    assert not [msg for msg in logged_in("no_info") if "camera_info" in msg]
    no_info = _between(r["status"], m["no_info"] + 0.6, m["no_info_end"])
    assert no_info and no_info[-1]["frames"] == 0 and no_info[-1]["bad_frames"] > 0
    assert "no valid camera_info" in no_info[-1]["last_error"]
    # Then a WP never seen: nothing published (said as information, not a warning), and the status says
    # which WP is missing.
    assert not [msg for msg in logged_in("masked") if "never seen" in msg]
    assert r["poses"], "no /workpieces/poses published"
    t_first, first = r["poses"][0]
    masked_status = _between(r["status"], m["masked"] + 1.0, m["masked"] + 1.8)
    assert masked_status
    assert [w["seen"] for w in masked_status[-1]["workpieces"]] == [True, True, True, False]
    assert masked_status[-1]["workpieces"][3]["position_m"] is None
    if fallback_s is None:
        assert not [t for t, _ in r["poses"] if t < m["valid"]]
        assert m["valid"] <= t_first < m["valid"] + 2.0
    else:
        # Images are processed from the masked phase on (none before: no CameraInfo): the fallback
        # publishes fallback_s later, WP4 exactly at the scene file's pose, and says so in the status.
        assert m["masked"] + fallback_s <= t_first < m["masked"] + fallback_s + 0.6
        np.testing.assert_allclose(first[3][:3], scene.wp_positions()[3], atol=1e-9)
        np.testing.assert_allclose(first[3][3:7], scene.wp_quaternions()[3], atol=1e-9)
        late_masked = _between(r["status"], t_first + 0.3, m["masked_end"])
        assert late_masked and late_masked[-1]["workpieces"][3]["method"] == "nominal"
        assert late_masked[-1]["published"]
        # Its tag seen in the valid phase: measured, no longer nominal.
        valid_status = _between(r["status"], m["valid"] + 1.5, m["valid_end"])
        assert valid_status and valid_status[-1]["workpieces"][3]["method"] in ("planar", "6dof")

    # Poses in scene order within 3 mm of the ground truth, flat, in robot_base.
    assert first[-1] == "robot_base"
    poses = np.array(first[:-1])
    gt = scene.wp_positions()
    assert poses.shape == (4, 7)
    err_mm = 1000.0 * np.linalg.norm(poses[:, :3] - gt, axis=1)
    assert np.all(err_mm <= 3.0), err_mm
    # WP frames unrotated (yaw 0 in the scene): quaternion ~ identity, up to sign.
    assert np.all(np.abs(np.abs(poses[:, 6]) - 1.0) < 1e-3), poses[:, 3:]

    # The same poses as latched TF frames robot_base -> <WP name>, at every publication.
    assert len(r["tf_static"]) == len(r["poses"])
    for (_, tfs), (_, published) in zip(r["tf_static"], r["poses"], strict=True):
        assert [(t[0], t[1]) for t in tfs] == [("robot_base", wp.name) for wp in scene.workpieces]
        np.testing.assert_allclose([t[2:] for t in tfs], [p for p in published[:-1]], atol=1e-9)

    # Each processed image's tags in the apriltag_ros layout, in the camera frame, with a covariance (from
    # 2.5 s into the valid phase: fast mode finds the newly unmasked tag at its next full search, <= 2 s).
    valid_tags = _between(r["tags"], m["valid"] + 2.5, m["valid_end"])
    assert valid_tags
    for tags in valid_tags:
        assert sorted(t["id"][0] for t in tags) == sorted(wp.tag_id for wp in scene.workpieces)
        for t in tags:
            assert t["frame"] == t["pose_frame"] == "camera_color_optical_frame" and len(t["id"]) == 1
            assert t["size"] == [next(wp.tag_size_m for wp in scene.workpieces if wp.tag_id == t["id"][0])]
            assert 0.3 < t["xyz"][2] < 3.0 and all(c > 0.0 for c in t["cov_diag"])

    # Goal poses: one non-empty array per WP, camera above its WP looking down at it.
    assert r["goals"]
    arrays = r["goals"][-1][1]
    assert len(arrays) == 4
    for wp, arr in zip(scene.workpieces, arrays, strict=True):
        assert arr, f"no goal pose for {wp.name}"
        x, y, z, qx, qy, qz, qw = arr[0]
        assert abs(x - wp.position_m[0]) < 0.01 and abs(y - wp.position_m[1]) < 0.01
        assert abs(z - (wp.top_m[2] + scene.photo_standoff_m)) < 0.01
        ee_z_base_z = 1 - 2 * (qx * qx + qy * qy)   # z component of the EE z axis
        assert ee_z_base_z < -0.99

    # Each bad input is logged with a clear message ...
    assert any("encoding" in e for e in errors_in("encoding"))
    assert any("bytes" in e for e in errors_in("garbage"))
    assert any("camera_info is 1280x720" in e for e in errors_in("size"))
    assert any("empty" in e for e in errors_in("empty"))
    assert any("focal length" in e for e in errors_in("zero_focal"))
    assert any("distortion_model 'equidistant'" in e for e in errors_in("fisheye"))   # a fisheye D is not plumb_bob's
    assert any("s old" in e and "max_image_age_s" in e for e in errors_in("old"))
    # ... rate-limited (~7 bad frames per phase), and the poses published before are kept: nothing
    # new on /workpieces/poses (it is latched), the status keeps all four seen with growing age.
    assert len(errors_in("garbage")) <= 2
    assert all(m["valid"] <= t < m["valid"] + 2.0 for t, _ in r["poses"][1:]), "poses re-published without a change"
    bad_status = _between(r["status"], m["empty"], m["empty_end"])
    assert bad_status and all(all(w["seen"] for w in s["workpieces"]) for s in bad_status)
    assert bad_status[-1]["bad_frames"] > 20
    assert all(w["age_s"] > 3.0 for w in bad_status[-1]["workpieces"])
    assert all(w["stale"] for w in bad_status[-1]["workpieces"])
    old_status = _between(r["status"], m["old"] + 0.5, m["old_end"])
    assert old_status and old_status[-1]["bad_frames"] > bad_status[-1]["bad_frames"]
    assert all(w["age_s"] > 0.8 for w in old_status[-1]["workpieces"])   # last measured in the fisheye phase (the last good camera_info)
    # One tag id twice in the frame: said in the status and on rosout; its WP gets no measurement (its
    # age keeps growing), the others do; nothing re-published.
    dup_status = _between(r["status"], m["duplicate"] + 0.6, m["duplicate_end"])
    dup_id = scene.workpieces[0].tag_id
    assert dup_status and all(s["duplicate_tag_ids"] in ([dup_id], []) for s in dup_status)
    assert all(w["age_s"] < 1.0 for w in dup_status[-1]["workpieces"][1:])
    if mode == "accurate":
        assert all(s["duplicate_tag_ids"] == [dup_id] for s in dup_status)
        assert dup_status[-1]["workpieces"][0]["age_s"] > 3.0
    else:
        # Fast mode searches only around the tracked tags between full searches (every 10th frame):
        # the copy is seen at a full search, and the tracked original measures its WP in between.
        assert any(s["duplicate_tag_ids"] == [dup_id] for s in dup_status)
    assert any(f"[{dup_id}] seen more than once" in msg for t, name, msg in r["warnings"]
               if m["duplicate"] <= t < m["duplicate_end"] + 0.3 and "perception" in name)
    # The node kept running: good frames afterwards (bgr8, then mono8) make the WPs fresh again.
    for phase in ("recovered", "mono"):
        late = _between(r["status"], m[phase] + 1.0, m[phase + "_end"] + 0.1)
        assert late and all(not w["stale"] and w["age_s"] < 1.0 for w in late[-1]["workpieces"]), phase
        np.testing.assert_allclose([w["position_m"] for w in late[-1]["workpieces"]], gt, atol=0.003)
    assert late[-1]["duplicate_tag_ids"] == []   # > stale_after_s (2 s) after the last copy


# --- crash recovery -----------------------------------------------------------------------------

ROW6 = REPO / "catkin_ws/src/hrc_tool/config/scenes/row6.yaml"
ROW6_EXTRINSICS = REPO / "catkin_ws/src/hrc_tool/config/extrinsics/sim_row6_camera.yaml"


def _perception_pid(ros, timeout_s: float = 30.0, not_pid: int | None = None) -> int:
    """pid of the running /perception node (asked through its own XML-RPC API), once it is not ``not_pid``."""
    master = rosgraph.Master("/test_perception_restart", master_uri=ros.env["ROS_MASTER_URI"])
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            code, _, pid = xmlrpc.client.ServerProxy(master.lookupNode("/perception")).getPid("/test")
            if code == 1 and pid != not_pid:
                return int(pid)
        except (rosgraph.MasterError, OSError, xmlrpc.client.Error):
            pass
        time.sleep(0.2)
    raise AssertionError(f"no /perception node (other than pid {not_pid}) within {timeout_s} s")


def _rosparam(ros, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["rosparam", *args], env=ros.env, capture_output=True, text=True, timeout=30)


def test_perception_restores_its_poses_after_kill_9_and_not_for_another_scene(ros, frames, tmp_path):
    launch = ros.launch("hrc_tool", "perception.launch", f"scene:={SCENE}", f"extrinsics:={EXTRINSICS}")
    first = _drive(ros, "publish", frames)
    assert first["poses"] and first["goals"], "the first perception never published"
    poses, goals = first["poses"][-1][1], first["goals"][-1][1]
    assert len(poses) == 4 and all(goals)
    stored = yaml.safe_load(_rosparam(ros, "get", "/perception/restart_state").stdout)
    assert stored["scene"] == "table1" and stored["names"] == ["wp1", "wp2", "wp3", "wp4"]

    # kill -9: no shutdown hook runs; roslaunch respawns the node, which must re-publish the poses
    # (latched) before it sees any image (the listener sends none).
    pid = _perception_pid(ros)
    os.kill(pid, signal.SIGKILL)
    _perception_pid(ros, not_pid=pid)
    second = _drive(ros, "listen", frames)
    assert second["images_sent"] == 0
    assert second["poses"], "the respawned perception did not re-publish /workpieces/poses"
    np.testing.assert_allclose(second["poses"][0][1], poses, atol=1e-9)
    assert len(second["goals"][0][1]) == 4
    for a, b in zip(second["goals"][0][1], goals, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
    status = [st for _, st in second["status"]]
    assert status and all(s["frames"] == 0 and s["published"] for s in status)
    last = status[-1]["workpieces"]
    assert all(w["restored"] and w["seen"] and w["method"] == "restored" for w in last)
    # No image for > stale_after_s (2 s): stale, and the status says why.
    assert all(w["stale"] and w["stale_cause"] == "no frames" for w in last), last

    # A clean shutdown (SIGINT, as roslaunch ends a session) forgets the poses.
    stop_process(launch)
    assert _rosparam(ros, "get", "/perception/restart_state").returncode != 0, "poses kept after a clean shutdown"

    # A record of another scene (left by a crashed table1 session) is not used by a row6 perception.
    record = tmp_path / "record.yaml"
    record.write_text(yaml.safe_dump({"restart_state": stored}))
    assert _rosparam(ros, "load", str(record), "/perception").returncode == 0
    ros.launch("hrc_tool", "perception.launch", f"scene:={ROW6}", f"extrinsics:={ROW6_EXTRINSICS}")
    _perception_pid(ros)
    third = _drive(ros, "listen", frames)
    assert not third["poses"] and not third["goals"]
    assert third["status"] and not any(st["published"] or any(w["seen"] for w in st["workpieces"])
                                       for _, st in third["status"])
    assert _rosparam(ros, "get", "/perception/restart_state").returncode != 0, "other scene's record not deleted"


def _drive(ros, scenario: str, frames: Path) -> dict:
    out = ros.tmp / f"restart_{scenario}_{len(list(ros.tmp.glob('restart_*.json')))}.json"
    done = subprocess.run([sys.executable, str(HERE / "perception_restart_driver.py"), scenario, str(out), str(frames)],
                          env=ros.env, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, f"driver {scenario} failed:\n{done.stdout}\n{done.stderr}"
    return json.loads(out.read_text())
