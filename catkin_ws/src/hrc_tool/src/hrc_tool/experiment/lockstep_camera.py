"""The world camera and perception of the station, stepped in lockstep: render the world at
the camera's due sim times, detect the tags, run perception's own per-frame rules
(``hrc_perception.pipeline``) and hand the published WP poses and photo goal poses to the tool
``latency_s`` later, as the live graph's sim_camera -> perception -> tool path does.

The WPs do not move during a trial, so the lockstep camera rate is a parameter (``rate_hz``): what it
changes is how soon the tool first gets the poses (and how often an occluded tag is re-read), not the
poses themselves; ``scripts/run_lockstep --camera-rates`` measures that.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from hrc_common.geometry import FloatArray, yaw_of_quats
from hrc_common.scene import Scene
from hrc_perception.detector import DetectorMode, TagDetector
from hrc_perception.pipeline import WorkpiecePipeline
from hrc_perception.workpieces import EstimatorParams, PublishGate, WorkpieceEstimator, models_from_scene
from hrc_tool.robot.goal_poses import GoalPoseParams, SceneGoalPoser, candidate_arrays
from hrc_tool.sim.world import StationWorld, camera_spec

NO_DIST = np.zeros(5)


@dataclass(frozen=True)
class LockstepCameraParams:
    rate_hz: float = 1.0            # world camera frames per second of sim time (live: the scene's 5 Hz)
    latency_s: float = 0.1          # render + detection time of the live path: poses reach the tool this late, s
    detector_mode: DetectorMode = "accurate"  # as station.launch's perception_mode
    nominal_after_s: float = 5.0    # perception.yaml nominal_fallback_after_s, s
    republish_m: float = 0.002      # perception.yaml republish_m, m
    republish_deg: float = 1.0      # perception.yaml republish_deg, degrees
    estimator: EstimatorParams = field(default_factory=EstimatorParams)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            raise ValueError(f"camera rate_hz must be a positive number of frames per second, got {self.rate_hz!r}")
        if not (math.isfinite(self.latency_s) and self.latency_s >= 0.0):
            raise ValueError(f"camera latency_s must be >= 0 s, got {self.latency_s!r}")


@dataclass(frozen=True)
class WorkpieceInputs:
    """What perception publishes, as the tool takes it (robot_base, scene order)."""

    time_s: float                   # when it reaches the tool (frame time + latency)
    xyz: FloatArray                 # (N, 3) WP centres, m
    yaw: FloatArray                 # (N,) WP yaws, rad
    goal_poses: list[tuple[FloatArray, FloatArray]]   # per WP: (K, 3) positions, (K, 4) quaternions xyzw
    nominal: tuple[str, ...]        # WPs published at the scene file's pose (tag never detected)


@dataclass
class CameraStats:
    frames: int = 0
    publications: int = 0
    render_s: float = 0.0           # wall time spent rendering, s
    detect_s: float = 0.0           # ... detecting and estimating, s
    first_publication_s: float | None = None   # sim time the tool first got every WP pose


class LockstepCamera:
    """Frames due at k / rate_hz (k = 0, 1, ...) of sim time; ``frame`` renders and detects one, and
    ``ready(now)`` returns the WP inputs that have reached the tool by ``now`` (or None)."""

    def __init__(self, scene: Scene, world: StationWorld, params: LockstepCameraParams | None = None,
                 T_base_camera: FloatArray | None = None, goal_params: GoalPoseParams | None = None,
                 nominal_scene: Scene | None = None):
        """``scene``: the trial's (possibly randomised) layout the world shows; ``nominal_scene``: the scene
        file perception is configured with (its WP poses are the nominal fallback; default ``scene``)."""
        self.params = params or LockstepCameraParams()
        self.scene = scene
        self.world = world
        self.spec = camera_spec(scene.camera)
        # Ground truth (what scripts/sim_extrinsics writes for the live perception) unless given.
        self.T_base_camera = world.world_camera_pose() if T_base_camera is None else np.asarray(T_base_camera, dtype=float)
        p = self.params
        self.estimator = WorkpieceEstimator(models_from_scene(scene, p.estimator.tag_lift_m), p.estimator)
        nominal = nominal_scene or scene
        self.pipeline = WorkpiecePipeline(self.estimator, PublishGate(p.republish_m, p.republish_deg),
                                          nominal.wp_positions(), nominal.wp_quaternions(), p.nominal_after_s)
        self.detector = TagDetector(p.detector_mode, tag_sizes_m=self.estimator.tag_sizes_m(), tag_size_m=0.05,
                                    ids=self.estimator.tag_ids)
        self.goal_poser = SceneGoalPoser(scene, goal_params or GoalPoseParams())
        self.next_k = 0
        self.pending: list[WorkpieceInputs] = []
        self.stats = CameraStats()

    def due(self, now: float) -> float | None:
        """Sim time of the frame due at ``now`` (the oldest not yet taken), or None."""
        t_k = self.next_k / self.params.rate_hz
        return t_k if now + 1e-9 >= t_k else None

    def frame(self, t_k: float, hand: FloatArray | None, elbow: FloatArray | None) -> None:
        """Render the world (the arm where it is, the participant's hand and forearm) for the frame at
        ``t_k``, detect, estimate; a publication is queued for ``t_k + latency_s``."""
        self.next_k += 1
        w0 = time.perf_counter()
        self.world.set_human(hand, elbow)
        img = self.world.render(self.spec)
        w1 = time.perf_counter()
        dets = self.detector.detect(img.rgb, img.K, NO_DIST, encoding="rgb8")
        result = self.pipeline.frame(t_k, dets, img.K, NO_DIST, self.T_base_camera)
        self.stats.frames += 1
        if result.publish:
            xyz = np.array([s.position_m for s in result.states])
            quat = np.array([s.quat_xyzw for s in result.states])
            goals = [candidate_arrays(c) for c in self.goal_poser.all([s.T_base_wp for s in result.states])]
            self.pending.append(WorkpieceInputs(t_k + self.params.latency_s, xyz, yaw_of_quats(quat), goals,
                                                tuple(s.name for s in result.states if s.nominal)))
            self.stats.publications += 1
        self.stats.render_s += w1 - w0
        self.stats.detect_s += time.perf_counter() - w1

    def ready(self, now: float) -> WorkpieceInputs | None:
        """The newest publication that has reached the tool by ``now`` (older ones are superseded)."""
        arrived = [p for p in self.pending if p.time_s <= now + 1e-9]
        if not arrived:
            return None
        self.pending = [p for p in self.pending if p.time_s > now + 1e-9]
        if self.stats.first_publication_s is None:
            self.stats.first_publication_s = arrived[0].time_s
        return arrived[-1]
