"""The simulated station's benchmark (scripts/bench_station): robot_sim's step cost, both renderers on the same
moving frames, and the real-time factor a whole live station achieves (a station.launch run through the harness,
wall and sim time read from its first and last stamped log lines). Times in ms (wall, and process CPU)."""

from __future__ import annotations

import re
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from hrc_tool.experiment.harness import WallBudget, run_launch
from hrc_tool.sim.arm import ArmParams
from hrc_tool.sim.photo_task import PhotoParams
from hrc_tool.sim.render import CameraSpec, RenderOptions
from hrc_tool.sim.robot_action import RobotAction
from hrc_tool.sim.world import CAMERA_LINK, StationWorld, camera_spec, optical_camera_spec

SCENE = Path(__file__).resolve().parents[3] / "config/scenes/table1.yaml"   # the package's Table 1 scene
LOG_LINE = re.compile(r"\[(?:INFO|WARN|ERROR)\] \[(\d+\.\d+), (\d+\.\d+)\]")


def stats_ms(samples_s: list[float], cpu_s: list[float] | None = None) -> str:
    """Wall mean | wall p95 | process CPU mean (ms): on a shared machine the CPU time is what the work costs,
    the wall time what it costs under the others' load."""
    a = np.array(samples_s) * 1e3
    cpu = "–" if cpu_s is None else f"{1e3 * np.mean(cpu_s):.2f}"
    return f"{a.mean():.2f} | {np.percentile(a, 95):.2f} | {cpu}"


def bench_step(world: StationWorld, n: int = 2000) -> list[tuple[str, str]]:
    action = RobotAction(world, ArmParams(), PhotoParams())
    twist = [0.03, 0.02, -0.01, 0.0, 0.0, 0.2]
    times, jac_times = [], []
    t = 0.0
    for k in range(n):
        if k % 400 == 0:  # keep within the workspace: back and forth
            twist = [-v for v in twist]
        t0 = time.perf_counter()
        action.set_command(t, twist)
        step = action.step(t, False, (), None)
        times.append(time.perf_counter() - t0)
        t = step.t_s
        t0 = time.perf_counter()
        world.jacobian(step.q)
        jac_times.append(time.perf_counter() - t0)
    return [("robot_sim step (DLS + limits + pybullet FK + photo check)", stats_ms(times)),
            ("  of which pybullet Jacobian", stats_ms(jac_times))]


def _pose_frame(world: StationWorld, k: int) -> None:
    """Arm and participant somewhere new: joints swing around home, the hand sweeps across the WP row."""
    q0 = world.scene.robot_home_joints_rad
    world.set_joints(q0 + 0.08 * np.sin(0.35 * k + np.arange(6)))
    hand = np.array([0.62, -0.3 + 0.6 * ((0.05 * k) % 1.0), 0.12])
    world.set_human(hand, hand + np.array([0.27, -0.05, 0.1]))


def _timed(world: StationWorld, spec: CameraSpec, options: RenderOptions, wall: list[float], cpu: list[float]) -> None:
    t0, c0 = time.perf_counter(), time.process_time()
    world.render(spec, options)
    wall.append(time.perf_counter() - t0)
    cpu.append(time.process_time() - c0)


def bench_render(world: StationWorld, n_raster: int = 60, tiny_every: int = 6) -> list[tuple[str, str]]:
    """Both renderers on the same moving frames, interleaved (TinyRenderer every ``tiny_every``-th frame), so
    that both see the same load from other jobs."""
    rows = []
    base = camera_spec(world.scene.camera)
    tiny, raster = RenderOptions("tiny"), RenderOptions("raster")
    for w, h in ((640, 480), (1280, 720)):
        spec = replace(base, width=w, height=h)
        _pose_frame(world, 0)
        world.render(spec, raster)
        world.render(spec, tiny)
        t_tiny: tuple[list[float], list[float]] = ([], [])
        t_raster: tuple[list[float], list[float]] = ([], [])
        t_still: tuple[list[float], list[float]] = ([], [])
        for k in range(n_raster):
            _pose_frame(world, k + 1)
            _timed(world, spec, raster, *t_raster)
            if k % tiny_every == 0:
                _timed(world, spec, tiny, *t_tiny)
        for _ in range(n_raster):
            _timed(world, spec, raster, *t_still)
        ratio = np.mean(t_tiny[0]) / np.mean(t_raster[0])
        rows.append((f"world camera {w}x{h}, TinyRenderer (arm and hand in view, moving)", stats_ms(*t_tiny)))
        rows.append((f"world camera {w}x{h}, raster (same frames); TinyRenderer / raster = {ratio:.1f}x wall, "
                     f"{np.mean(t_tiny[1]) / np.mean(t_raster[1]):.1f}x CPU", stats_ms(*t_raster)))
        rows.append((f"world camera {w}x{h}, raster, nothing moving (cached layer)", stats_ms(*t_still)))
    ee: dict[str, tuple[list[float], list[float]]] = {"TinyRenderer": ([], []), "raster": ([], [])}
    for k in range(2 * tiny_every):
        # Every photo is taken from a new EE pose: the raster's cached layer never applies.
        _pose_frame(world, k)
        spec = optical_camera_spec(world.link_pose(CAMERA_LINK), 320, 240, 60.0)
        _timed(world, spec, tiny, *ee["TinyRenderer"])
        _timed(world, spec, raster, *ee["raster"])
    for label, (wall, cpu) in ee.items():
        rows.append((f"EE camera photo 320x240 (arm at a new pose), {label}", stats_ms(wall, cpu)))
    world.set_joints(world.scene.robot_home_joints_rad)
    world.set_human(None)
    return rows


RTF_BUDGET = WallBudget(slowdown=5.0, startup_s=60.0)   # wall s per run: 5x its sim seconds + 60 s


def bench_rtf(sim_seconds: float, camera: tuple[int, int] | None, rtf: float = 0.0,
              extra: tuple[str, ...] = (), renderer: str = "raster") -> tuple[float, float, str]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_station_"))
    args = [f"real_time_factor:={rtf}", f"timeout:={sim_seconds}"]
    if camera is None:
        args.append("camera:=false")
    else:
        args += [f"camera_width:={camera[0]}", f"camera_height:={camera[1]}", "camera_rate:=5",
                 f"camera_renderer:={renderer}"]
    args += list(extra)
    log = run_launch("station.launch", args, tmp, RTF_BUDGET.seconds(sim_seconds), summary=False, log_dir=tmp / "log",
                     stop_wait_s=20.0).log
    pairs = [(float(w), float(s)) for w, s in LOG_LINE.findall(log.read_text()) if float(s) > 0]
    if len(pairs) < 2:
        return float("nan"), float("nan"), f"no stamped log lines, see {log}"
    (w0, s0), (w1, s1) = pairs[0], pairs[-1]
    text = log.read_text()
    status = "complete" if "session complete" in text else "timeout (session not finished)"
    rates = [float(v) for v in re.findall(r"delivered ([\d.]+) Hz of sim time", text)]
    if rates:
        status += f"; camera delivered {np.mean(rates):.2f} Hz of sim time (10 s windows: {min(rates):.2f}-{max(rates):.2f})"
    held = [float(v) for v in re.findall(r"clock gate: held \d+ times, ([\d.]+) s wall", text)]
    if held:
        status += f"; clock held {np.mean(held) / 10.0:.2f} s wall per sim s"
    return s1 - s0, w1 - w0, status
