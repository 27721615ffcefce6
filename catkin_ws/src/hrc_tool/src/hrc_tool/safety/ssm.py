"""Speed and separation monitoring (ISO/TS 15066) and the photo guard, as one ROS-free step.

The monitor sits between the controller (the tool or the Algorithm 2 baseline) and the robot: it takes
the commanded EE twist, the arm's joints (links from the JACO2 DH model) and the tracked human
(both forearms, elbow to hand, from the skeleton) and returns the twist scaled so that the robot can
always stop before the separation S is used up:

  S_p(v_r) = v_h (T_r + T_s(v_r)) + v_r T_r + B(v_r) + C + Z_d + Z_r
  T_s(v_r) = v_r / a,  B(v_r) = v_r^2 / (2a)

v_h human speed; T_r reaction time (the sample's age at ``now`` plus the tracker latency before its stamp
plus ``reaction_time_s`` from ``now`` to the arm acting on the new twist); a the arm's deceleration;
C intrusion distance; Z_d, Z_r sensing and robot position uncertainties. S is measured between capsules
(link radius, forearm radius), so the radii are part of the separation, not of S_p. The largest robot
speed with S_p(v) <= S solves a quadratic:

  v_max = -k + sqrt(k^2 + 2a (S - S_0)),   k = a T_r + v_h,   S_0 = v_h T_r + C + Z_d + Z_r

(for v_h = 0 this is the ``ssm_safety`` formula of FACTS.md). The protective distance reported is S_0
= S_p(0): inside it v_max is zero. The robot's speed v_r is the commanded EE linear speed plus the angular
speed times ``lever_m`` (a link point off the EE axis moves that much faster); the whole twist is scaled
by min(1, v_max / v_r), so its direction is kept. Below ``stop_speed_mps`` the twist is zero.

Stale or missing inputs (no usable forearm for ``hand_timeout_s``, joints older than
``joints_timeout_s``, no twist for ``twist_timeout_s``, a stamp from the future after a clock jump) give
a zero twist; the robot resumes by itself when fresh inputs arrive. A NaN/wrong-length twist is refused
(zero) and reported in the output's reason.

The photo guard: a WP is ``blocked`` while a tracked hand is within ``photo_clearance_m`` (horizontally)
of its footprint and at most ``photo_clearance_height_m`` above its centre (``wp_half_extent_m`` along / across its yaw); with no hand fresher than
``hand_timeout_s`` every WP is blocked. The robot action module neither starts nor continues a photo on a blocked WP. With
``enabled: false`` (the paper's station) the twist passes unchanged and nothing is blocked.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from hrc_common.distance import min_distance
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray
from hrc_common.memo import LastCall
from hrc_tool.human.skeleton import JOINT_INDEX, N_JOINTS
from hrc_tool.robot import jaco2

# A stamp this far after now means the clock jumped back; less is transport skew between nodes' clocks
# (a skeleton stamped by its publisher's clock may arrive before this node's clock reaches it): age 0.
FUTURE_TOLERANCE_S = 0.5
NODE_ONLY_KEYS = frozenset({"tracker_extrinsics", "status_rate_hz"})   # safety.yaml keys of the node, not of the core


class SafetyReason(str, enum.Enum):
    """Why the safe twist is what it is."""

    FREE = "free"                      # far enough: the twist passes unchanged
    SCALED = "scaled"                  # slowed to v_max
    PROTECTIVE_STOP = "protective_stop"   # separation within S_p: zero
    NO_HUMAN = "no_human"              # no usable forearm for hand_timeout_s (or never): zero
    STALE_JOINTS = "stale_joints"      # no joint state for joints_timeout_s: zero
    NO_COMMAND = "no_command"          # no twist for twist_timeout_s: zero
    INVALID_COMMAND = "invalid_command"   # NaN / wrong length: zero
    FUTURE_STAMP = "future_stamp"      # an input stamped after now (the clock jumped back): dropped, zero
    DISABLED = "disabled"              # SSM off (the paper profile): the twist passes unchanged


@dataclass(frozen=True)
class SsmParams:
    """Every term of S_p with its unit (config/safety.yaml)."""

    enabled: bool = True
    human_speed_mps: float = 1.6          # v_h, m/s: ISO 13855 approach speed (2.0 for the arm alone)
    reaction_time_s: float = 0.05         # s, from now to the arm acting on a new twist (monitor + transport + 10 ms cycle)
    sensing_latency_s: float = 0.067      # s, tracker latency before a skeleton's stamp (Kinect v2: 50-100 ms)
    decel_mps2: float = 0.64              # a, m/s^2: the arm's Cartesian deceleration (JACO2 controller limit)
    intrusion_m: float = 0.0              # C, m: reach of the body part beyond the tracked forearm capsule
    sensing_uncertainty_m: float = 0.04   # Z_d, m: tracker joint error (~1-2 cm Gaussian plus outliers)
    robot_uncertainty_m: float = 0.01     # Z_r, m: arm position error (joint encoders, DH model)
    link_radius_m: float = 0.05           # m, arm links as capsules
    forearm_radius_m: float = 0.05        # m, hand and forearm as a capsule
    lever_m: float = 0.15                 # m, angular speed times this adds to the robot speed v_r
    stop_speed_mps: float = 0.001         # m/s, a v_max below this is zero
    hand_timeout_s: float = 0.2           # s, no usable forearm for longer -> zero twist
    joints_timeout_s: float = 0.2         # s, joint state older -> zero twist
    twist_timeout_s: float = 0.2          # s, no commanded twist for longer -> zero twist (robot_sim's own watchdog: 0.1 s)
    photo_clearance_m: float = 0.1        # m, hand this close (horizontally) to a WP's footprint blocks its photo ...
    photo_clearance_height_m: float = 0.3  # m, ... unless it is higher than this above the WP's centre
    wp_half_extent_m: tuple[float, float] = (0.15, 0.035)   # m, WP footprint half-size along / across its yaw

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ValueError(f"enabled must be true or false, got {self.enabled!r}")
        positive = ("human_speed_mps", "decel_mps2", "hand_timeout_s", "joints_timeout_s", "twist_timeout_s",
                    "stop_speed_mps")
        for name in positive + ("reaction_time_s", "sensing_latency_s", "intrusion_m", "sensing_uncertainty_m",
                                "robot_uncertainty_m", "link_radius_m", "forearm_radius_m", "lever_m",
                                "photo_clearance_m", "photo_clearance_height_m"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
            if name in positive and value <= 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        ext = tuple(self.wp_half_extent_m)
        if len(ext) != 2 or not all(isinstance(v, int | float) and math.isfinite(v) and v >= 0 for v in ext):
            raise ValueError(f"wp_half_extent_m must be two finite numbers >= 0, got {self.wp_half_extent_m!r}")
        object.__setattr__(self, "wp_half_extent_m", (float(ext[0]), float(ext[1])))

    @classmethod
    def from_config(cls, block: Mapping[str, Any]) -> SsmParams:
        """From config/safety.yaml's ``safety`` block; an unknown key is an error (a misspelt term would
        otherwise silently keep its default)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(block) - names - NODE_ONLY_KEYS
        if unknown:
            raise ValueError(f"unknown safety parameter(s) {sorted(unknown)}; known are {sorted(names)}")
        kwargs = {k: v for k, v in block.items() if k in names}
        if "wp_half_extent_m" in kwargs:
            kwargs["wp_half_extent_m"] = tuple(kwargs["wp_half_extent_m"])
        return cls(**kwargs)

    def static_distance(self, human_age_s: float) -> float:
        """S_0 = S_p(v_r = 0), m, for a human sample ``human_age_s`` old at now."""
        return (self.human_speed_mps * self.reaction_s(human_age_s) + self.intrusion_m + self.sensing_uncertainty_m
                + self.robot_uncertainty_m)

    def reaction_s(self, human_age_s: float) -> float:
        """T_r, s: the sample's age plus the tracker latency plus the monitor-to-arm reaction."""
        return max(0.0, human_age_s) + self.sensing_latency_s + self.reaction_time_s

    def protective_distance(self, robot_speed_mps: float, human_age_s: float) -> float:
        """S_p(v_r), m (ISO/TS 15066 with a linear stop at ``decel_mps2``)."""
        v, a, t_r = robot_speed_mps, self.decel_mps2, self.reaction_s(human_age_s)
        return self.static_distance(human_age_s) + self.human_speed_mps * v / a + v * t_r + v * v / (2.0 * a)

    def max_speed(self, separation_m: float, human_age_s: float) -> float:
        """v_max, m/s: the largest robot speed with S_p(v) <= separation (0 inside S_0)."""
        margin = separation_m - self.static_distance(human_age_s)
        if not margin > 0.0:
            return 0.0
        if math.isinf(margin):
            return math.inf
        a = self.decel_mps2
        k = a * self.reaction_s(human_age_s) + self.human_speed_mps
        v = -k + math.sqrt(k * k + 2.0 * a * margin)
        return v if v >= self.stop_speed_mps else 0.0


def forearm_segments(joints_base: ArrayLike) -> FloatArray:
    """Elbow-to-hand segments (n, 2, 3) of a (15, 3) robot_base skeleton, NaN where not tracked: both
    sides; a hand without its elbow is a point (a degenerate segment); n = 0 with no usable hand."""
    joints = np.asarray(joints_base, dtype=float)
    if joints.shape != (N_JOINTS, 3):
        raise InputError(f"skeleton must have shape ({N_JOINTS}, 3), got {joints.shape}")
    out = []
    for side in ("left", "right"):
        hand, elbow = joints[JOINT_INDEX[f"{side}_hand"]], joints[JOINT_INDEX[f"{side}_elbow"]]
        if not np.all(np.isfinite(hand)):
            continue
        out.append((elbow if np.all(np.isfinite(elbow)) else hand, hand))
    return np.array(out, dtype=float).reshape(-1, 2, 3)


def arm_segments(q: ArrayLike) -> FloatArray:
    """The JACO2's links as segments (6, 2, 3) between consecutive DH frame origins, base to ee_link.
    Remembers the last joints (``hrc_common.memo``): the monitor's step and the session's safety figures
    ask for the same joints in turn, so the forward kinematics run once per arm pose."""
    return _arm_segments_memo(q)


def _arm_segments(q: FloatArray) -> FloatArray:
    frames = jaco2.fk_all(q)
    origins = frames[:, :3, 3]
    return np.stack([origins[:-1], origins[1:]], axis=1)


_arm_segments_memo = LastCall(_arm_segments)


def footprint_distance(xy: FloatArray, centre_xy: FloatArray, yaw_rad: float, half_extent: tuple[float, float]) -> float:
    """Horizontal distance, m, from ``xy`` to a WP's rectangle footprint (0 inside)."""
    return _footprint_distance(float(xy[0] - centre_xy[0]), float(xy[1] - centre_xy[1]), math.cos(yaw_rad),
                               math.sin(yaw_rad), half_extent)


def _footprint_distance(dx: float, dy: float, c: float, s: float, half_extent: tuple[float, float]) -> float:
    """``footprint_distance`` from the offset (dx, dy) to the centre and the yaw's cosine and sine."""
    u, w = c * dx + s * dy, -s * dx + c * dy
    return math.hypot(max(abs(u) - half_extent[0], 0.0), max(abs(w) - half_extent[1], 0.0))


@dataclass(frozen=True)
class SafetyOutput:
    twist: FloatArray               # (6,) the safe twist (vx vy vz wx wy wz), robot_base, m/s and rad/s
    scale: float                    # safe / commanded, in [0, 1]
    reason: SafetyReason
    separation_m: float             # capsule to capsule, arm to the nearest forearm (inf with no human)
    protective_m: float             # S_0 = S_p(0) at now (inf with no fresh human)
    max_speed_mps: float            # v_max at now
    blocked_wps: tuple[int, ...]    # WPs whose photo must not start or continue
    detail: str = ""                # what was refused, for the log


@dataclass
class SafetyMonitor:
    """One step per commanded twist (or per cycle): ``set_*`` the latest inputs with their stamps, then
    ``step(now)``. All times in seconds of one clock (sim time)."""

    params: SsmParams = field(default_factory=SsmParams)
    _twist: FloatArray | None = None
    _twist_s: float = -math.inf
    _twist_error: str = ""
    _q: FloatArray | None = None
    _q_s: float = -math.inf
    _human: FloatArray = field(default_factory=lambda: np.zeros((0, 2, 3)))
    _human_s: float = -math.inf
    _wp_xyz: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    _wp_yaw: FloatArray = field(default_factory=lambda: np.zeros(0))
    _wp_cos_sin: list[tuple[float, float]] = field(default_factory=list)   # of _wp_yaw, for the photo guard

    def set_twist(self, stamp_s: float, twist: ArrayLike) -> None:
        """The commanded twist; a NaN or wrong-length one raises InputError and the monitor holds zero
        until a valid one arrives."""
        v = np.asarray(twist, dtype=float).reshape(-1)
        if v.shape != (6,) or not np.all(np.isfinite(v)):
            self._twist, self._twist_s = None, stamp_s
            self._twist_error = f"twist must be 6 finite numbers, got {np.asarray(twist).tolist()!r}"
            raise InputError(self._twist_error)
        self._twist, self._twist_s, self._twist_error = v.copy(), stamp_s, ""

    def set_joints(self, stamp_s: float, q: ArrayLike) -> None:
        v = np.asarray(q, dtype=float).reshape(-1)
        if v.shape != (6,) or not np.all(np.isfinite(v)):
            raise InputError(f"joint positions must be 6 finite numbers, got {np.asarray(q).tolist()!r}")
        self._q, self._q_s = v.copy(), stamp_s

    def set_human(self, stamp_s: float, joints_base: ArrayLike) -> None:
        """A skeleton (15, 3) in robot_base captured at ``stamp_s``; one with no usable hand is ignored
        (the previous forearms age until ``hand_timeout_s``)."""
        seg = forearm_segments(joints_base)
        if seg.shape[0]:
            self._human, self._human_s = seg, stamp_s

    def set_workpieces(self, xyz: ArrayLike, yaw_rad: ArrayLike) -> None:
        xyz_a = np.asarray(xyz, dtype=float).reshape(-1, 3)
        yaw = np.asarray(yaw_rad, dtype=float).reshape(-1)
        if yaw.shape[0] != xyz_a.shape[0] or not (np.all(np.isfinite(xyz_a)) and np.all(np.isfinite(yaw))):
            raise InputError(f"workpieces: {xyz_a.shape[0]} positions and {yaw.shape[0]} yaws, all finite, expected")
        if self._wp_xyz.shape[0] and xyz_a.shape[0] != self._wp_xyz.shape[0]:
            # A shorter array would leave the other WPs unguarded: the WPs of a session do not change in number.
            raise InputError(f"workpieces: {xyz_a.shape[0]} poses, but this session has {self._wp_xyz.shape[0]} WPs: "
                             "keeping the current ones")
        self._wp_xyz, self._wp_yaw = xyz_a.copy(), yaw.copy()
        self._wp_cos_sin = [(math.cos(a), math.sin(a)) for a in yaw.tolist()]

    def reset_clock(self) -> None:
        """Forget every stamped input (the clock jumped back): zero until fresh inputs arrive."""
        self._twist, self._q, self._human = None, None, np.zeros((0, 2, 3))
        self._twist_s = self._q_s = self._human_s = -math.inf

    def blocked(self, now: float) -> tuple[int, ...]:
        """The WPs a photo must not start or continue on at ``now``."""
        n = self._wp_xyz.shape[0]
        age = now - self._human_s
        if not (-FUTURE_TOLERANCE_S <= age <= self.params.hand_timeout_s) or self._human.shape[0] == 0:
            return tuple(range(n))
        hands = self._human[:, 1, :].tolist()
        # A stated distance, not grown by v_h * age: how fast the hand may come closer is SSM's business (the
        # arm is still while a photo is taken); this guard only keeps the robot off the WP the hand is on.
        reach, height = self.params.photo_clearance_m, self.params.photo_clearance_height_m
        half = self.params.wp_half_extent_m
        out = []
        for j, (wx, wy, wz) in enumerate(self._wp_xyz.tolist()):
            c, s = self._wp_cos_sin[j]
            if any(hz - wz <= height and _footprint_distance(hx - wx, hy - wy, c, s, half) <= reach
                   for hx, hy, hz in hands):
                out.append(j)
        return tuple(out)

    def step(self, now: float) -> SafetyOutput:
        p = self.params
        cmd = self._twist
        zero = np.zeros(6)
        if not p.enabled:   # the paper's station: no monitor and no photo guard
            twist = zero if cmd is None else cmd.copy()
            return SafetyOutput(twist, 1.0, SafetyReason.DISABLED, math.inf, math.inf, math.inf, ())
        blocked = self.blocked(now)
        stamps = (self._twist_s, self._q_s, self._human_s)
        if any(s - now > FUTURE_TOLERANCE_S for s in stamps):
            self.reset_clock()
            return SafetyOutput(zero, 0.0, SafetyReason.FUTURE_STAMP, math.inf, math.inf, 0.0, blocked,
                                "an input stamped after now: the clock jumped back; inputs dropped")
        if self._twist_error:
            return SafetyOutput(zero, 0.0, SafetyReason.INVALID_COMMAND, math.inf, math.inf, 0.0, blocked, self._twist_error)
        if cmd is None or now - self._twist_s > p.twist_timeout_s:
            return SafetyOutput(zero, 0.0, SafetyReason.NO_COMMAND, math.inf, math.inf, 0.0, blocked)
        if self._q is None or now - self._q_s > p.joints_timeout_s:
            return SafetyOutput(zero, 0.0, SafetyReason.STALE_JOINTS, math.inf, math.inf, 0.0, blocked)
        age = max(0.0, now - self._human_s)
        if self._human.shape[0] == 0 or age > p.hand_timeout_s:
            return SafetyOutput(zero, 0.0, SafetyReason.NO_HUMAN, math.inf, math.inf, 0.0, blocked)
        d, _, _ = min_distance(arm_segments(self._q), self._human)
        separation = max(0.0, d - p.link_radius_m - p.forearm_radius_m)
        s0 = p.static_distance(age)
        v_max = p.max_speed(separation, age)
        v_r = float(np.linalg.norm(cmd[:3])) + float(np.linalg.norm(cmd[3:])) * p.lever_m
        if v_max <= 0.0:
            return SafetyOutput(zero, 0.0, SafetyReason.PROTECTIVE_STOP, separation, s0, 0.0, blocked)
        if v_r <= v_max:
            return SafetyOutput(cmd.copy(), 1.0, SafetyReason.FREE, separation, s0, v_max, blocked)
        scale = v_max / v_r
        return SafetyOutput(cmd * scale, scale, SafetyReason.SCALED, separation, s0, v_max, blocked)

