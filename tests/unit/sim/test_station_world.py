"""The station world: tags readable by the detector, projected corners match ground truth through the
published CameraInfo, EE camera photos, the human bodies, image conversion, scenes and layouts."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hrc_common.scene import SceneError, load_scene, parse_scene
from hrc_perception.detector import TagDetector, project_points
from hrc_perception.tags import tag_corners_tag
from hrc_tool.ros import sim_convert
from hrc_tool.sim import layout
from hrc_tool.sim.world import StationWorld, camera_spec

SCENES = Path(__file__).resolve().parents[3] / "catkin_ws/src/hrc_tool/config/scenes"


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def table1(cache: Path) -> Iterator[StationWorld]:
    with StationWorld(load_scene(SCENES / "table1.yaml"), cache) as w:
        yield w


def corner_errors_px(world: StationWorld, rgb: np.ndarray, info) -> dict[int, float]:
    """Detected tag corners vs the ground-truth tag corners projected with the CameraInfo's K."""
    K = sim_convert.camera_matrix(info)
    sizes = {wp.tag_id: wp.tag_size_m for wp in world.scene.workpieces}
    detections = TagDetector(mode="accurate", tag_sizes_m=sizes).detect(rgb, K, encoding="rgb8")
    T_camera_world = np.linalg.inv(world.world_camera_pose())
    by_tag = {wp.tag_id: wp for wp in world.scene.workpieces}
    out = {}
    for d in detections:
        wp = by_tag[d.id]
        expected = project_points(T_camera_world @ world.T_world_tag(wp), tag_corners_tag(wp.tag_size_m), K)
        out[d.id] = float(np.abs(expected - d.corners_px).max())
    return out


def test_table1_camera_sees_all_four_tags_with_sub_pixel_corners(table1: StationWorld) -> None:
    frame = table1.render_world_camera()
    cam = table1.scene.camera
    info = sim_convert.camera_info_msg(frame.K, cam.width, cam.height, "camera_color_optical_frame")
    assert (info.width, info.height) == (1280, 720)
    fy = 720 / (2 * np.tan(np.radians(45.0) / 2))
    assert info.K[0] == pytest.approx(fy) and info.K[2] == pytest.approx(639.5) and info.K[5] == pytest.approx(359.5)
    errors = corner_errors_px(table1, sim_convert.image_array(sim_convert.image_msg(frame.rgb, "x")), info)
    assert sorted(errors) == [0, 1, 2, 3]
    assert max(errors.values()) < 1.0


def test_row6_camera_sees_all_six_tags_of_a_randomised_layout(cache: Path) -> None:
    scene = layout.load_station_scene(SCENES / "row6.yaml", randomise_seed=5)
    assert scene.n_wp == 6
    with StationWorld(scene, cache) as world:
        frame = world.render_world_camera()
        info = sim_convert.camera_info_msg(frame.K, scene.camera.width, scene.camera.height, "cam")
        errors = corner_errors_px(world, frame.rgb, info)
    assert sorted(errors) == [wp.tag_id for wp in scene.workpieces]
    assert max(errors.values()) < 1.0


def test_ee_camera_at_a_photo_pose_sees_that_wps_tag_in_the_centre(table1: StationWorld) -> None:
    scene = table1.scene
    wp = scene.workpieces[2]
    q = layout.reachable_photo_pose(wp, scene)
    assert q is not None
    table1.set_joints(q)
    try:
        frame = table1.render_ee_camera(320, 240, 60.0)
    finally:
        table1.set_joints(scene.robot_home_joints_rad)
    detections = TagDetector(mode="accurate", tag_size_m=wp.tag_size_m).detect(frame.rgb, frame.K, encoding="rgb8")
    assert [d.id for d in detections] == [wp.tag_id]
    centre = detections[0].corners_px.mean(axis=0)
    assert np.linalg.norm(centre - [159.5, 119.5]) < 3.0
    # 0.15 m stand-off above the top face, tag lifted 0.5 mm.
    assert detections[0].T_camera_tag[2, 3] == pytest.approx(scene.photo_standoff_m - 0.0005, abs=0.005)


def test_human_hand_and_forearm_are_drawn_where_the_skeleton_says(table1: StationWorld) -> None:
    hand = np.array([0.7, 0.0, 0.15])
    elbow = np.array([0.95, -0.05, 0.25])
    spec = replace(camera_spec(table1.scene.camera), width=320, height=180)
    empty = table1.render(spec)
    table1.set_human(hand, elbow)
    try:
        drawn = table1.render(spec)
    finally:
        table1.set_human(None)
    T_camera_world = np.linalg.inv(drawn.T_world_camera)
    for point in (hand, (hand + elbow) / 2):
        u, v = np.round(project_points(T_camera_world, point[None, :], drawn.K)[0]).astype(int)
        assert np.abs(drawn.rgb[v, u].astype(int) - empty.rgb[v, u].astype(int)).sum() > 60
    assert np.array_equal(table1.render(spec).rgb, empty.rgb), "set_human(None) hides the human"


def test_image_message_round_trip_and_padded_rows() -> None:
    rgb = np.random.default_rng(0).integers(0, 255, size=(5, 7, 3), dtype=np.uint8)
    msg = sim_convert.image_msg(rgb, "cam")
    assert (msg.encoding, msg.step, msg.header.frame_id) == ("rgb8", 21, "cam")
    assert np.array_equal(sim_convert.image_array(msg), rgb)
    msg.step, msg.data = 24, b"".join(bytes(row.tobytes()) + b"\0\0\0" for row in rgb)
    assert np.array_equal(sim_convert.image_array(msg), rgb)
    msg.encoding = "yuv422"
    with pytest.raises(ValueError, match="unsupported encoding"):
        sim_convert.image_array(msg)


def _table1_dict() -> dict:
    import yaml

    return yaml.safe_load((SCENES / "table1.yaml").read_text())


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["workpieces"][1].pop("size_m"), r"workpieces\[1\]\.size_m: missing"),
    (lambda d: d["workpieces"][2].__setitem__("constraint", "robt"), r"workpieces\[2\]\.constraint"),
    (lambda d: d["table"].__setitem__("center_xy_m", [0.1]), r"table\.center_xy_m"),
    (lambda d: d.__setitem__("randomise", {"xy_jitter": 0.1}), r"randomise\.xy_jitter: unknown key"),
    (lambda d: d.__setitem__("randomise", {"xy_jitter_m": -0.1}), r"randomise\.xy_jitter_m: must be >= 0"),
    (lambda d: d["camera"].__setitem__("vfov_deg", "wide"), r"camera\.vfov_deg"),
    (lambda d: d["robot"].__setitem__("photo_tilt_deg", 95.0), r"robot\.photo_tilt_deg: must be in \[0, 90\) degrees"),
    (lambda d: d["robot"].__setitem__("photo_tilt_deg", -5.0), r"robot\.photo_tilt_deg: must be in \[0, 90\) degrees"),
])
def test_invalid_scene_names_the_field(edit, field: str) -> None:
    data = _table1_dict()
    edit(data)
    with pytest.raises(SceneError, match=field):
        parse_scene(data, "table1.yaml")


def test_the_photo_tilt_is_straight_down_unless_the_scene_swings_it_and_survives_randomisation() -> None:
    assert parse_scene(_table1_dict()).photo_tilt_deg == 0.0
    data = _table1_dict()
    data["robot"]["photo_tilt_deg"] = 35
    scene = parse_scene(data)
    assert scene.photo_tilt_deg == 35.0
    assert layout.randomise_scene(scene, 1).photo_tilt_deg == 35.0


def test_randomised_layouts_are_seeded_valid_and_within_the_jitter() -> None:
    scene = parse_scene({**_table1_dict(), "randomise": {"xy_jitter_m": 0.04, "yaw_jitter_deg": 8.0}})
    a, b, c = (layout.randomise_scene(scene, s) for s in (1, 1, 2))
    assert np.array_equal(a.wp_positions(), b.wp_positions())
    assert not np.allclose(a.wp_positions(), c.wp_positions())
    for r in (a, c):
        d = r.wp_positions() - scene.wp_positions()
        assert np.all(np.abs(d[:, :2]) <= 0.04) and np.all(d[:, 2] == 0)
        assert all(abs(w.yaw_rad) <= np.radians(8.0) for w in r.workpieces)
        assert layout.layout_problems(r) == [] and layout.unreachable_workpieces(r) == []
    assert a.constraints().tolist() == scene.constraints().tolist()


def test_unreachable_and_overlapping_wps_are_reported() -> None:
    data = _table1_dict()
    data["table"]["size_m"] = [4.0, 4.0, 0.75]
    data["workpieces"][3]["position_m"] = [1.6, 0.3, 0.02]      # 1.6 m away: beyond the JACO2's reach
    data["workpieces"][1]["position_m"] = [0.45, -0.27, 0.02]   # on top of wp1
    scene = parse_scene(data)
    assert [(u.wp, u.name) for u in layout.unreachable_workpieces(scene)] == [(3, "wp4")]
    assert any("wp1 and wp2 overlap" in p for p in layout.layout_problems(scene))
    with pytest.raises(SceneError, match="no valid layout"):
        layout.randomise_scene(replace(scene, randomisation=replace(scene.randomisation, xy_jitter_m=0.0)), 0, max_tries=3)
