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
``hand_timeout_s`` every WP is blocked. The robot action module neither starts nor continues a photo on a blocked WP.

Modes (``safety_mode``): ``ssm`` the above against both forearms; ``pfl`` power and force limiting
(ISO/TS 15066 5.5.5, hrc_tool.safety.pfl) on the body regions of hrc_tool.safety.body where transient contact
is permitted, and SSM against the head and the neck; ``hybrid`` PFL for the hands, forearms and upper arms,
SSM against head, neck and trunk; ``off`` (the paper's station) the twist passes unchanged and nothing is
blocked. PFL caps the relative speed at each region within ``pfl_zone_m`` of the arm: the commanded speed of
the arm's closest point towards the region (from the joint velocity the arm's DLS controller makes of the
twist) plus the region's own speed towards the arm (from the last two skeleton samples; ``human_speed_mps``
when there are not two fresh ones) must stay below the region's v_rel,max (``pfl.transient_speed_limit``
with the robot's effective mass at that point and direction); the twist is scaled as a whole. The clamping
guard of pfl and hybrid: a hand or forearm under an arm link (within the link's radius plus
``clamp_margin_m``, horizontally), on the table or a WP top, with less than ``clamp_gap_m`` between the
link and that surface, may be pinned (quasi-static contact): a twist that moves that link point down is
refused (zero); one that lifts it passes. In pfl and hybrid the SSM regions' robot speed is, by default
(``ssm_speed: directed``), the directed speed of ISO/TS 15066: per arm link and SSM capsule the speed of the link's
closest point towards the capsule (plus the link's turning at its surface); a link not closing on a region is not
slowed by it, and inside S_0 a link may move only away (``retreat_min_mps``) or not at all
(``_directed_ssm_scale``). ``ssm_speed: total`` is the ``ssm`` mode's whole-twist speed. The photo guard is the
same in ssm, pfl and hybrid.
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
from hrc_tool.safety import pfl
from hrc_tool.safety.body import BodyCapsules, RegionRadii, body_capsules, closest_points, extended_joints

# A stamp this far after now means the clock jumped back; less is transport skew between nodes' clocks
# (a skeleton stamped by its publisher's clock may arrive before this node's clock reaches it): age 0.
FUTURE_TOLERANCE_S = 0.5
NODE_ONLY_KEYS = frozenset({"tracker_extrinsics", "status_rate_hz"})   # safety.yaml keys of the node, not of the core
SAFETY_MODES = ("ssm", "pfl", "hybrid", "off")
SSM_SPEEDS = ("directed", "total")   # the robot speed v_r of the collaborative modes' SSM (SsmParams.ssm_speed)
# The regions each mode keeps speed and separation monitoring for; PFL for every other tracked region.
SSM_REGIONS = {"pfl": frozenset({"head", "neck"}), "hybrid": frozenset({"head", "neck", "trunk"})}
CLAMP_REGIONS = frozenset({"hand", "forearm"})   # what may be pinned between a link and the table or a WP
DLS_DAMPING = 0.02          # the arm's resolved-rate damping (hrc_tool.sim.arm.ArmParams, the real arm's driver alike)
CLOSING_MPS = 1e-4          # m/s: a link point moving down faster than this closes a clamping gap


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
    PFL_LIMITED = "pfl_limited"        # scaled to a PFL cap (relative speed at a body region <= its v_rel,max)
    CLAMP_GUARD = "clamp_guard"        # zero: the twist would close the gap over a hand or forearm on a surface


# The verdicts that hold the arm because of the body (robot_twist's held-goal set-aside), not a stale input.
BODY_HOLDS = frozenset({SafetyReason.PROTECTIVE_STOP.value, SafetyReason.PFL_LIMITED.value, SafetyReason.CLAMP_GUARD.value})


def holds_arm(scale: float, reason: str) -> bool:
    """Whether a safety verdict (``SafetyOutput`` or a /safety/status: scale, reason with an optional ':<region>')
    let the arm no motion because of the person's body."""
    return scale <= 0.0 and reason.split(":", 1)[0] in BODY_HOLDS


@dataclass(frozen=True)
class SsmParams:
    """Every term of S_p with its unit, the mode and the PFL terms (config/safety.yaml)."""

    safety_mode: str = "ssm"              # ssm | pfl | hybrid | off (SAFETY_MODES)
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
    pfl_zone_m: float = 0.3               # m, a PFL region this close to the arm (capsule to capsule) gets its speed cap
    payload_kg: float = 0.0               # m_L, kg, beyond link 6 (its mass includes the hand; the task is a photo)
    contact_area_cm2: float = 1.0         # A, cm^2, the arm's contact area in the pressure limit p_max A
    hand_radius_m: float = 0.06           # m, hand sphere around the hand joint (PFL regions)
    upper_arm_radius_m: float = 0.06      # m, shoulder-elbow capsule
    head_radius_m: float = 0.12           # m, head sphere around the head joint
    neck_radius_m: float = 0.06           # m, neck-head capsule
    trunk_radius_m: float = 0.15          # m, neck-torso-hips capsules
    clamp_gap_m: float = 0.12             # m, link-to-surface gap over a hand/forearm below which closing it is refused
    clamp_margin_m: float = 0.05          # m, horizontal margin beyond the link and body radii for "under the link"
    table_top_z_m: float = 0.0            # m, table top height in robot_base (the scenes' table.top_z_m)
    wp_half_height_m: float = 0.02        # m, WP half-height: its top is its centre z plus this
    ssm_speed: str = "directed"           # pfl / hybrid SSM regions: directed | total (SSM_SPEEDS)
    retreat_min_mps: float = 0.005        # m/s, directed: inside S_0 a motion receding at least this fast passes

    def __post_init__(self) -> None:
        if self.ssm_speed not in SSM_SPEEDS:
            raise ValueError(f"ssm_speed must be one of {', '.join(SSM_SPEEDS)}, got {self.ssm_speed!r}")
        if self.safety_mode not in SAFETY_MODES:
            raise ValueError(f"safety_mode must be one of {', '.join(SAFETY_MODES)}, got {self.safety_mode!r}")
        positive = ("human_speed_mps", "decel_mps2", "hand_timeout_s", "joints_timeout_s", "twist_timeout_s",
                    "stop_speed_mps", "contact_area_cm2")
        for name in positive + ("reaction_time_s", "sensing_latency_s", "intrusion_m", "sensing_uncertainty_m",
                                "robot_uncertainty_m", "link_radius_m", "forearm_radius_m", "lever_m",
                                "photo_clearance_m", "photo_clearance_height_m", "pfl_zone_m", "payload_kg",
                                "hand_radius_m", "upper_arm_radius_m", "head_radius_m", "neck_radius_m",
                                "trunk_radius_m", "clamp_gap_m", "clamp_margin_m", "wp_half_height_m",
                                "retreat_min_mps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
            if name in positive and value <= 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        ext = tuple(self.wp_half_extent_m)
        if len(ext) != 2 or not all(isinstance(v, int | float) and math.isfinite(v) and v >= 0 for v in ext):
            raise ValueError(f"wp_half_extent_m must be two finite numbers >= 0, got {self.wp_half_extent_m!r}")
        object.__setattr__(self, "wp_half_extent_m", (float(ext[0]), float(ext[1])))
        z = self.table_top_z_m
        if isinstance(z, bool) or not isinstance(z, int | float) or not math.isfinite(z):
            raise ValueError(f"table_top_z_m must be a finite number, got {z!r}")

    @property
    def enabled(self) -> bool:
        """The layer is on (any mode but ``off``)."""
        return self.safety_mode != "off"

    def region_radii(self) -> RegionRadii:
        return RegionRadii(self.hand_radius_m, self.forearm_radius_m, self.upper_arm_radius_m, self.head_radius_m,
                           self.neck_radius_m, self.trunk_radius_m)

    @classmethod
    def from_config(cls, block: Mapping[str, Any]) -> SsmParams:
        """From config/safety.yaml's ``safety`` block; an unknown key is an error (a misspelt term would
        otherwise silently keep its default). ``enabled`` is a deprecated alias: ``enabled: false`` is
        ``safety_mode: off``; ``enabled: true`` keeps ``safety_mode`` (default ssm)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(block) - names - NODE_ONLY_KEYS - {"enabled"}
        if unknown:
            raise ValueError(f"unknown safety parameter(s) {sorted(unknown)}; known are {sorted(names)}")
        kwargs = {k: v for k, v in block.items() if k in names}
        if "enabled" in block:
            enabled = block["enabled"]
            if not isinstance(enabled, bool):
                raise ValueError(f"enabled must be true or false, got {enabled!r}")
            if not enabled:
                if kwargs.get("safety_mode", "off") != "off":
                    raise ValueError(f"enabled: false contradicts safety_mode: {kwargs['safety_mode']}; "
                                     "use safety_mode alone (enabled is deprecated)")
                kwargs["safety_mode"] = "off"
            elif kwargs.get("safety_mode") == "off":
                raise ValueError("enabled: true contradicts safety_mode: off; use safety_mode alone (enabled is deprecated)")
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
    frames = _fk_all_memo(q)
    origins = frames[:, :3, 3]
    return np.stack([origins[:-1], origins[1:]], axis=1)


_fk_all_memo = LastCall(jaco2.fk_all)   # the DH frames: arm_segments and the PFL point velocities share them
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
    mode: str = "ssm"               # the monitor's safety_mode
    region: str = ""                # the body region that bound the speed (pfl / hybrid), '' if none
    pfl_limit_mps: float = math.inf  # v_rel,max of the PFL region nearest the arm (inf: none tracked)
    pfl_exceeded: bool = False      # a region in the zone approaches faster than its cap by itself (the arm is held)


def link_capsule_gaps(arm: FloatArray, caps: BodyCapsules, link_radius_m: float) -> tuple[
        FloatArray, FloatArray, FloatArray, FloatArray]:
    """Every arm link (``arm_segments``) against every tracked capsule: (6, n) axis distances, the closest points'
    parameters on the link and on the capsule, and the surface gaps (axis distance less both radii; < 0 when they
    overlap), m."""
    dist, s_arm, t_body = closest_points(arm[:, None, 0], arm[:, None, 1], caps.segments[None, :, 0],
                                         caps.segments[None, :, 1])
    return dist, s_arm, t_body, dist - link_radius_m - caps.radii[None, :]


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
    # pfl / hybrid: the last two skeletons with a usable hand (extended with the hips' midpoint) and their stamps
    _joints: FloatArray | None = None
    _joints_prev: FloatArray | None = None
    _joints_prev_s: float = -math.inf
    _capsules: BodyCapsules | None = None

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
            if self.params.safety_mode in SSM_REGIONS:
                joints = np.asarray(joints_base, dtype=float)
                self._joints_prev, self._joints_prev_s = self._joints, self._human_s
                self._joints = extended_joints(joints)
                self._capsules = body_capsules(joints, self.params.region_radii())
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
        self._joints = self._joints_prev = self._capsules = None
        self._joints_prev_s = -math.inf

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
            return SafetyOutput(twist, 1.0, SafetyReason.DISABLED, math.inf, math.inf, math.inf, (), mode="off")
        blocked = self.blocked(now)
        stamps = (self._twist_s, self._q_s, self._human_s)
        if any(s - now > FUTURE_TOLERANCE_S for s in stamps):
            self.reset_clock()
            return SafetyOutput(zero, 0.0, SafetyReason.FUTURE_STAMP, math.inf, math.inf, 0.0, blocked,
                                "an input stamped after now: the clock jumped back; inputs dropped", mode=p.safety_mode)
        if self._twist_error:
            return SafetyOutput(zero, 0.0, SafetyReason.INVALID_COMMAND, math.inf, math.inf, 0.0, blocked, self._twist_error, mode=p.safety_mode)
        if cmd is None or now - self._twist_s > p.twist_timeout_s:
            return SafetyOutput(zero, 0.0, SafetyReason.NO_COMMAND, math.inf, math.inf, 0.0, blocked, mode=p.safety_mode)
        if self._q is None or now - self._q_s > p.joints_timeout_s:
            return SafetyOutput(zero, 0.0, SafetyReason.STALE_JOINTS, math.inf, math.inf, 0.0, blocked, mode=p.safety_mode)
        age = max(0.0, now - self._human_s)
        if self._human.shape[0] == 0 or age > p.hand_timeout_s:
            return SafetyOutput(zero, 0.0, SafetyReason.NO_HUMAN, math.inf, math.inf, 0.0, blocked, mode=p.safety_mode)
        if p.safety_mode in SSM_REGIONS:
            return self._step_collaborative(now, cmd, age, blocked)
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


    def _step_collaborative(self, now: float, cmd: FloatArray, age: float, blocked: tuple[int, ...]) -> SafetyOutput:
        """pfl / hybrid: SSM against the mode's SSM regions, a PFL cap per other region in the zone, the clamping
        guard; the smallest scale wins, a zero of any of them is a zero."""
        p = self.params
        caps = self._capsules
        assert self._q is not None and caps is not None
        q = self._q
        zero = np.zeros(6)
        mode = p.safety_mode
        arm = arm_segments(q)
        dist, s_arm, t_body, gap = link_capsule_gaps(arm, caps, p.link_radius_m)
        sep = np.maximum(0.0, gap)
        ssm_cols = [j for j, r in enumerate(caps.regions) if r in SSM_REGIONS[mode]]
        separation = float(sep[:, ssm_cols].min()) if ssm_cols else math.inf
        s0 = p.static_distance(age)
        v_max = p.max_speed(separation, age)
        nearest_ssm = caps.regions[ssm_cols[int(np.argmin(sep[:, ssm_cols].min(axis=0)))]] if ssm_cols else ""
        v_r = float(np.linalg.norm(cmd[:3])) + float(np.linalg.norm(cmd[3:])) * p.lever_m
        kin: _ArmKinematics | None = None
        if p.ssm_speed == "total":
            if v_max <= 0.0:
                return SafetyOutput(zero, 0.0, SafetyReason.PROTECTIVE_STOP, separation, s0, 0.0, blocked, mode=mode,
                                    region=nearest_ssm)
            scale, reason, region = 1.0, SafetyReason.FREE, ""
            if v_r > v_max:
                scale, reason, region = v_max / v_r, SafetyReason.SCALED, nearest_ssm
        else:
            kin = _ArmKinematics(q, cmd)
            scale, bound = self._directed_ssm_scale(arm, caps, ssm_cols, sep, s_arm, t_body, age, v_r, kin)
            if scale <= 0.0:
                return SafetyOutput(zero, 0.0, SafetyReason.PROTECTIVE_STOP, separation, s0, 0.0, blocked, mode=mode,
                                    region=bound)
            reason, region = (SafetyReason.FREE, "") if scale >= 1.0 else (SafetyReason.SCALED, bound)
            v_max = max(v_max, scale * v_r)   # the speed the directed rule allows this twist (>= the total rule's)
        pfl_cols = [j for j, r in enumerate(caps.regions) if r not in SSM_REGIONS[mode]]
        limit_nearest, exceeded = math.inf, False
        simple_mass = pfl.load_mass_model().moving_mass_kg / 2.0 + p.payload_kg
        if pfl_cols:
            # The nearest PFL region's v_rel,max with the standard's m_R = M/2 + m_L (the cap in the zone may be
            # lower: there the reflected mass counts where it is larger).
            j_near = pfl_cols[int(np.argmin(sep[:, pfl_cols].min(axis=0)))]
            limit_nearest = pfl.transient_speed_limit(caps.regions[j_near], simple_mass, p.contact_area_cm2)
        in_zone = [(i, j) for j in pfl_cols for i in range(arm.shape[0]) if sep[i, j] <= p.pfl_zone_m]
        if kin is None and (in_zone or any(r in CLAMP_REGIONS for r in caps.regions)):
            kin = _ArmKinematics(q, cmd)
        human_v = self._joint_velocities() if in_zone else None
        for i, j in in_zone:
            assert kin is not None
            a_pt = arm[i, 0] + s_arm[i, j] * (arm[i, 1] - arm[i, 0])
            b0, b1 = caps.segments[j]
            h_pt = b0 + t_body[i, j] * (b1 - b0)
            n = h_pt - a_pt
            norm = float(np.linalg.norm(n))
            if norm < 1e-9:   # centre lines touch: towards the capsule's middle, or straight down
                n = 0.5 * (b0 + b1) - a_pt
                norm = float(np.linalg.norm(n))
            n = n / norm if norm > 1e-9 else np.array([0.0, 0.0, -1.0])
            ja, jb = caps.joints[j]
            v_body = None if human_v is None else (1.0 - t_body[i, j]) * human_v[ja] + t_body[i, j] * human_v[jb]
            if v_body is None or not np.all(np.isfinite(v_body)):
                towards_arm = p.human_speed_mps
            else:
                towards_arm = max(0.0, -float(v_body @ n))
            arm_towards = float(kin.point_velocity(i, a_pt) @ n)
            region_j = caps.regions[j]
            # The lowest the cap can be (an infinitely heavy robot): below it nothing needs the reflected mass.
            if scale * max(arm_towards, 0.0) + towards_arm <= pfl.transient_speed_limit(region_j, math.inf,
                                                                                        p.contact_area_cm2):
                continue
            limit = pfl.transient_speed_limit(region_j, max(simple_mass, kin.reflected_mass(i, a_pt, n, p.payload_kg)),
                                              p.contact_area_cm2)
            exceeded = exceeded or towards_arm > limit
            if arm_towards <= 0.0:
                continue
            allowed = max(0.0, (limit - towards_arm) / arm_towards)
            if allowed < scale:
                scale, reason, region = allowed, SafetyReason.PFL_LIMITED, region_j
        clamp = "" if kin is None else self._clamped(arm, caps, dist, s_arm, t_body, kin)
        if clamp:
            return SafetyOutput(zero, 0.0, SafetyReason.CLAMP_GUARD, separation, s0, 0.0, blocked,
                                f"closing the gap over the {clamp} on the surface below it", mode, clamp, limit_nearest,
                                exceeded)
        allowed_speed = scale * v_r
        if reason is SafetyReason.FREE:
            return SafetyOutput(cmd.copy(), 1.0, reason, separation, s0, v_max, blocked, mode=mode,
                                pfl_limit_mps=limit_nearest, pfl_exceeded=exceeded)
        if allowed_speed < p.stop_speed_mps:
            scale = 0.0
        return SafetyOutput(cmd * scale, scale, reason, separation, s0, min(v_max, allowed_speed), blocked, mode=mode,
                            region=region, pfl_limit_mps=limit_nearest, pfl_exceeded=exceeded)

    def _directed_ssm_scale(self, arm: FloatArray, caps: BodyCapsules, ssm_cols: list[int], sep: FloatArray,
                            s_arm: FloatArray, t_body: FloatArray, age: float, v_r: float,
                            kin: _ArmKinematics) -> tuple[float, str]:
        """(scale, region): the largest twist scale in [0, 1] with S_p(v_ij) <= S_ij for every arm link i and SSM
        capsule j, v_ij the directed speed of the link's closest point towards the capsule (ISO/TS 15066's v_r: the
        robot's speed in the direction of the operator), and the region that bound it ('' if none).

        v_ij = n . v(a) + |w_i| r_link: n the unit vector from the link's closest point a to the capsule's, v(a) that
        point's velocity under the twist (the arm's DLS joint velocity), |w_i| r_link the most the link's surface
        adds by turning. The derivative of the separation is -(v_ij) at first order, so a pair with v_ij <= 0 is not
        closing and does not bound the speed. Inside S_0 (v_max = 0) a pair allows only a link that is still (no
        point faster than ``stop_speed_mps``) or one receding at ``retreat_min_mps`` or faster; anything else there
        is a protective stop (scale 0): a link sliding past the head at S < S_0 is stopped, not let pass."""
        p = self.params
        scale, region = 1.0, ""
        # The fastest any point of link i can move: a rigid segment's point velocity is affine along it, so an
        # end's, plus what turning adds at the surface. A pair whose v_max is above it cannot bind.
        bound = [max(float(np.linalg.norm(kin.point_velocity(i, arm[i, 0]))),
                     float(np.linalg.norm(kin.point_velocity(i, arm[i, 1])))) + p.link_radius_m * kin.link_rate(i)
                 for i in range(arm.shape[0])]
        for j in ssm_cols:
            b0, b1 = caps.segments[j]
            for i in range(arm.shape[0]):
                sij = float(sep[i, j])
                vmax = p.max_speed(sij, age)
                if vmax > bound[i]:
                    continue
                a_pt = arm[i, 0] + s_arm[i, j] * (arm[i, 1] - arm[i, 0])
                h_pt = b0 + t_body[i, j] * (b1 - b0)
                n = h_pt - a_pt
                norm = float(np.linalg.norm(n))
                if norm < 1e-9:   # centre lines touch: nothing is receding, hold
                    return 0.0, caps.regions[j]
                n = n / norm
                v_dir = float(kin.point_velocity(i, a_pt) @ n) + p.link_radius_m * kin.link_rate(i)
                if vmax <= 0.0:
                    if v_dir > -p.retreat_min_mps and bound[i] > p.stop_speed_mps:
                        return 0.0, caps.regions[j]
                    continue
                if v_dir <= 0.0:
                    continue
                allowed = vmax / v_dir
                if allowed < scale:
                    scale, region = allowed, caps.regions[j]
        if 0.0 < scale < 1.0 and scale * v_r < p.stop_speed_mps:
            scale = 0.0
        return scale, region

    def _joint_velocities(self) -> FloatArray | None:
        """The skeleton's joint velocities (16, 3), m/s, from the last two samples (NaN rows for a joint not
        tracked in both); None without two samples at most ``hand_timeout_s`` apart. Where a velocity is
        unknown the caller takes ``human_speed_mps`` towards the arm."""
        cur, prev = self._joints, self._joints_prev
        dt = self._human_s - self._joints_prev_s
        if cur is None or prev is None or not (0.0 < dt <= self.params.hand_timeout_s):
            return None
        return (cur - prev) / dt

    def _clamped(self, arm: FloatArray, caps: BodyCapsules, dist: FloatArray, s_arm: FloatArray, t_body: FloatArray,
                 kin: _ArmKinematics) -> str:
        """The region ('' if none) that the commanded motion would pin: a hand or forearm point under an arm
        link point (horizontally within the radii plus ``clamp_margin_m``), with the link's underside less than
        ``clamp_gap_m`` above the surface under the body point (a WP top where the point is over a WP's footprint
        plus the margin, else the table), and the link point moving down."""
        p = self.params
        reach = p.clamp_margin_m
        for j, region in enumerate(caps.regions):
            if region not in CLAMP_REGIONS:
                continue
            b0, b1 = caps.segments[j]
            for i in range(arm.shape[0]):
                if dist[i, j] > p.link_radius_m + caps.radii[j] + p.clamp_gap_m + reach:
                    continue
                a_pt = arm[i, 0] + s_arm[i, j] * (arm[i, 1] - arm[i, 0])
                h_pt = b0 + t_body[i, j] * (b1 - b0)
                if h_pt[2] >= a_pt[2] or math.hypot(*(a_pt[:2] - h_pt[:2])) > p.link_radius_m + caps.radii[j] + reach:
                    continue
                surface = p.table_top_z_m
                for k, (wx, wy, wz) in enumerate(self._wp_xyz.tolist()):
                    c, s = self._wp_cos_sin[k]
                    if _footprint_distance(h_pt[0] - wx, h_pt[1] - wy, c, s, p.wp_half_extent_m) <= reach:
                        surface = max(surface, wz + p.wp_half_height_m)
                if a_pt[2] - p.link_radius_m - surface >= p.clamp_gap_m:
                    continue
                v_down = -float(kin.point_velocity(i, a_pt)[2])
                if v_down > CLOSING_MPS:
                    return region
        return ""


_JOINT_SIGNS = np.array([row.sign for row in jaco2.JACO2.dh])


class _ArmKinematics:
    """Velocities and reflected masses of points on the arm's links at joints ``q`` under the commanded ``twist``
    (the joint velocity the arm's DLS controller makes of it), computed on first use."""

    def __init__(self, q: FloatArray, twist: FloatArray) -> None:
        self.q, self.twist = q, twist
        frames = _fk_all_memo(q)
        self.axes, self.origins = _JOINT_SIGNS[:, None] * frames[:6, :3, 2], frames[:6, :3, 3]
        self.ee = frames[6, :3, 3]
        self._qdot: FloatArray | None = None
        self._m_inv: FloatArray | None = None

    def point_jacobian(self, link: int, point: FloatArray) -> FloatArray:
        """(3, 6): linear velocity of ``point`` rigid with arm segment ``link`` (moved by joints 0..link)."""
        J = np.zeros((3, 6))
        a, r = self.axes[:link + 1], point - self.origins[:link + 1]
        J[0, :link + 1] = a[:, 1] * r[:, 2] - a[:, 2] * r[:, 1]
        J[1, :link + 1] = a[:, 2] * r[:, 0] - a[:, 0] * r[:, 2]
        J[2, :link + 1] = a[:, 0] * r[:, 1] - a[:, 1] * r[:, 0]
        return J

    def qdot(self) -> FloatArray:
        """The joint velocity, rad/s, the arm's DLS controller makes of the twist."""
        if self._qdot is None:
            jac = np.vstack([self.point_jacobian(5, self.ee), self.axes.T])   # jaco2.jacobian from these frames
            self._qdot = jaco2.dls_velocity(self.q, self.twist, DLS_DAMPING, jac=jac)
        return self._qdot

    def point_velocity(self, link: int, point: FloatArray) -> FloatArray:
        return self.point_jacobian(link, point) @ self.qdot()

    def link_rate(self, link: int) -> float:
        """|w|, rad/s: the angular speed of arm segment ``link`` (joints 0..link)."""
        return float(np.linalg.norm(self.axes[:link + 1].T @ self.qdot()[:link + 1]))


    def reflected_mass(self, link: int, point: FloatArray, direction: FloatArray, payload_kg: float) -> float:
        """(u^T J M^-1 J^T u)^-1, kg (hrc_tool.safety.pfl.reflected_mass), inf where the point cannot move along u."""
        m_inv = self._m_inv
        if m_inv is None:
            m_inv = self._m_inv = np.asarray(np.linalg.inv(pfl.load_mass_model().mass_matrix(self.q, payload_kg)), dtype=float)
        Ju = direction @ self.point_jacobian(link, point)
        inv = float(Ju @ m_inv @ Ju)
        return 1.0 / inv if inv > 1e-12 else math.inf
