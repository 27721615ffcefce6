"""Robot twist: QMDP / hindsight-optimisation policy over the human-goal belief (docs/design.md).

State: EE pose x and the unknown human goal g_h with belief b. For each hypothesis g_h the
robot's value V_{g_h}(x) is the cost-to-go to the best goal pose among the possible robot goals
whose WP is not g_h. Cost-to-go to one target pose: Huber costs of the translation distance
and of the rotation angle (quadratic near the target, linear far away), weighted by the seed
authors' robot cost multipliers. The QMDP action is, to first order,

    u = -K * sum_g b(g) grad V_g(x) / sum_g b(g)

with K a diagonal gain (m/s resp. rad/s per unit cost gradient) so that the linear Huber region
commands `cruise_linear_mps` / `cruise_angular_radps` for a belief on one hypothesis; then each
of the linear and angular parts is limited to the arm's Cartesian speed limits. A hypothesis
without any allowed target contributes zero (the robot has nothing to do under it).

Two additions of ours (docs/design.md, Robot twist), both off in the paper profile:

* human-aware goal choice (``human_aware``): a possible WP whose goal pose is within ``hand_clearance_m`` of
  the tracked hand is no target (the robot would drive into the separation zone and be frozen there), and
  the open human-constraint WPs (the human waits for their robot task) rank before the others; with every
  possible WP next to the hand the robot waits (``TwistResult.wait``);
* a waiting pose (``retreat``, ``home_pose``): what the arm does with nothing to do is the twist step's
  (hrc_tool.tool.core), which descends to ``home_pose`` with ``home_twist``;
* held-goal set-aside (``held_switch_s``, ``held_avoid_s``): a goal the safety layer keeps the arm from reaching
  is set aside for a while when another is possible (the twist step's, from /safety/status).
"""

from __future__ import annotations

import enum
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hrc_common import cost_to_go, validation
from hrc_common.cost_to_go import huber, huber_slope
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, quat_angle

# segment starts and counts, stacked goal positions and quaternions (TwistPolicy._stacked)
_Stacked = tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray]

__all__ = ["HOME_POSE", "PolicyParams", "Retreat", "TwistPolicy", "TwistResult", "huber", "huber_slope"]


class Retreat(str, enum.Enum):
    """What the arm does when it has nothing to do (the paper is silent: its stop holds the arm where it is)."""

    OFF = "off"          # stays where it is (the stop holds it)
    DONE = "done"        # returns to home_pose once every robot goal is done
    WAITING = "waiting"  # ... and goes there whenever it waits (nothing possible, only the human's WP, every goal near the hand)


# The station's home EE pose (robot_base: x y z m, qx qy qz qw): the JACO2 at the scenes' home joints, the EE camera
# looking down, 0.15 m on the robot's side of the WP rows, between the WPs, 0.35 m above the table.
HOME_POSE = (0.30, 0.0, 0.35, 0.7071068, -0.7071068, 0.0, 0.0)
AT_HOME_M = 0.01               # m, within this of home_pose (and AT_HOME_RAD) the arm is there: zero twist
AT_HOME_RAD = np.pi / 48.0     # rad (the seed's at-goal tolerances, 1 cm and pi/48)
LEVEL_BAND_M = 0.03            # m, retreat_level_first: this far below the waiting pose the arm levels first


@dataclass(frozen=True)
class PolicyParams:
    translation_switch_m: float = 0.075          # Huber quadratic -> linear (seed)
    rotation_switch_rad: float = np.pi / 72.0    # (seed)
    translation_cost: float = 15.0               # robot translation cost multiplier (seed)
    rotation_cost: float = 0.15                  # robot rotation cost multiplier (seed)
    cruise_linear_mps: float = 0.2               # commanded speed in the linear Huber region
    cruise_angular_radps: float = 0.6
    max_linear_mps: float = 0.2                  # JACO2 Cartesian limits (settable 0.04-0.2 m/s)
    max_angular_radps: float = 1.07              # (settable 0.16-1.07 rad/s)
    # Arrival commitment (beyond the paper; 0 = the paper's pure belief-weighted mixture): within this
    # distance of the best target, and while the human is not the more likely one to be on its WP
    # (P < commit_max_probability), the robot descends to that target alone. The pure mixture has an
    # equilibrium short of the target whenever some weight pulls elsewhere: with weight w away, it
    # stops at translation_switch_m * w / (1 - w) (1.5 cm for w = 1/6, measured), outside the 1 cm photo
    # tolerance, and the session never ends.
    commit_radius_m: float = 0.075
    commit_max_probability: float = 0.5
    # When the most likely hypothesis leaves the robot no target (its WP is the only possible one) and is
    # believed (P >= commit_max_probability), hold still (default: never creep towards the WP the human
    # most likely works on) or, as the paper's formula does, move under the other hypotheses' weight
    # (False). The status says which.
    hold_without_target: bool = True
    # Human-aware goal choice (ours; False = the paper's cheapest goal): a possible WP whose goal pose is within
    # hand_clearance_m of the tracked hand is no target, and open human-constraint WPs rank first.
    # Off in both profiles: measured worse than the cheapest goal (docs/design.md, Robot twist). The code default of
    # retreat is the paper's too (a core built without a profile is the bare formula); config/tool.yaml turns it on.
    human_aware: bool = False
    hand_clearance_m: float = 0.35
    # What the arm does with nothing to do (Retreat) and where it goes: x y z (m), qx qy qz qw in robot_base;
    # () = the first EE pose the twist step receives (where the arm started).
    retreat: Retreat = Retreat.OFF
    home_pose: tuple[float, ...] = HOME_POSE
    # Held-goal set-aside (ours; 0 = off, the paper's): when the safety layer has held the arm (zero twist from
    # the body rules) for held_switch_s on its way to a goal, that goal is no target for held_avoid_s while
    # another one is possible, so the robot works elsewhere instead of waiting in front of the person.
    held_switch_s: float = 0.0
    held_avoid_s: float = 5.0
    # The way to the waiting pose (ours; False = straight there): from below it, first level to above-or-below it at
    # the current height, then up or down, so that the arm leaves the person's side of the table before it rises
    # towards a head leaning over the WPs.
    retreat_level_first: bool = False

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "retreat", Retreat(self.retreat))
        except ValueError as exc:
            raise ValueError(f"retreat must be one of {[r.value for r in Retreat]}, got {self.retreat!r}") from exc
        pose = tuple(float(v) for v in self.home_pose)
        if pose and (len(pose) != 7 or not np.all(np.isfinite(pose))
                     or abs(float(np.linalg.norm(pose[3:])) - 1.0) > 1e-3):
            raise ValueError(f"home_pose must be [] or 7 finite numbers (x y z m, a unit quaternion qx qy qz qw), "
                             f"got {list(self.home_pose)}")
        object.__setattr__(self, "home_pose", pose)
        for name, value in self.__dict__.items():
            if name in ("retreat", "home_pose"):
                continue
            if name in ("hold_without_target", "human_aware", "retreat_level_first"):
                ok = isinstance(value, bool)
            elif name in ("commit_radius_m", "held_switch_s"):
                ok = np.isfinite(value) and value >= 0
            elif name == "commit_max_probability":
                ok = np.isfinite(value) and 0 < value <= 1
            else:
                ok = np.isfinite(value) and value > 0
            if not ok:
                raise ValueError(f"{name} must be a positive number (commit_radius_m >= 0, commit_max_probability in (0, 1]), "
                                 f"got {value}")


@dataclass(frozen=True)
class TwistResult:
    twist: FloatArray        # (6,) vx vy vz wx wy wz, robot_base
    target_wp: int           # WP of the target under the most likely hypothesis (-1 none)
    values: FloatArray       # (N,) V_{g_h}(x) per hypothesis (inf where no target)
    heading_wp: int = -1     # WP the twist descends to with the most weight (-1 none)
    wait: str = ""           # human-aware: why the robot waits although a goal is possible ('' = it does not)


class TwistPolicy:
    def __init__(self, params: PolicyParams):
        self.params = params
        self._stack_cache: tuple[list[tuple[int, FloatArray, FloatArray]],
                                 _Stacked] | None = None

    def target_costs(self, ee_xyz: FloatArray, ee_quat: FloatArray, goal_xyz: FloatArray, goal_quat: FloatArray) -> FloatArray:
        return cost_to_go.target_costs(self.params, ee_xyz, ee_quat, goal_xyz, goal_quat)

    def descent(self, ee_xyz: FloatArray, ee_quat: FloatArray, goal_xyz: FloatArray, goal_quat: FloatArray) -> FloatArray:
        """-K grad V of one target: the twist (6,) that descends its cost-to-go."""
        return cost_to_go.descent(self.params, ee_xyz, ee_quat, goal_xyz, goal_quat)

    def limit(self, twist: FloatArray) -> FloatArray:
        return cost_to_go.limit(self.params, twist)

    def compute(
        self,
        ee_xyz: FloatArray,
        ee_quat: FloatArray,
        belief: FloatArray,
        possible: tuple[int, ...] | list[int],
        goal_poses: list[tuple[FloatArray, FloatArray]],
        hand_xyz: FloatArray | None = None,
        human_constraint: Collection[int] = (),
    ) -> TwistResult:
        """Twist for EE pose (xyz, unit quat xyzw), belief (N,), possible WP indices, and per WP
        its candidate goal poses as ((k, 3) positions, (k, 4) quaternions). With ``human_aware``: the
        tracked hand (3,) (None = unknown: the paper's choice) and the possible WPs under an open human
        constraint."""
        ee_xyz, ee_quat = validation.pose("ee pose", ee_xyz, ee_quat)
        n = len(goal_poses)
        b = validation.probabilities(belief, n)
        possible = [validation.wp_index("possible goal", j, n) for j in possible]

        # Best target per possible WP in one vectorised pass over all their poses (O(total
        # poses)); the hypotheses then only re-rank WPs.
        best_cost = np.full(n, np.inf)
        wps = [j for j in possible if len(goal_poses[j][0])]
        segment: dict[int, tuple[int, int]] = {}
        costs: FloatArray = np.zeros(0)
        if wps:
            starts, counts, all_xyz, all_quat = self._stacked(goal_poses, wps)
            costs = self.target_costs(ee_xyz, ee_quat, all_xyz, all_quat)
            best_cost[wps] = np.minimum.reduceat(costs, starts)
            segment = {j: (int(start), int(count)) for j, start, count in zip(wps, starts, counts, strict=True)}
        values = np.full(n, np.inf)
        if self.params.human_aware and hand_xyz is not None and wps:
            order = self._human_aware_order(wps, best_cost, costs, segment, goal_poses, hand_xyz, human_constraint)
            if not order:
                return TwistResult(np.zeros(6), -1, values, wait=(
                    f"every possible goal is within {self.params.hand_clearance_m:g} m of the hand"))
        else:
            # The two cheapest WPs (argsort puts the infinite costs, WPs without a pose or not possible, last).
            ranked = np.argsort(best_cost)[:2]
            order = [int(j) for j in ranked if np.isfinite(best_cost[j])]
        if not order:
            return TwistResult(np.zeros(6), -1, values)
        first = order[0]
        second = order[1] if len(order) > 1 else -1
        values[:] = best_cost[first]
        values[first] = best_cost[second] if second >= 0 else np.inf

        def best_pose(j: int) -> int:
            """The cheapest of WP j's goal poses (only the two WPs the twist uses need it)."""
            start, count = segment[j]
            return int(np.argmin(costs[start : start + count]))

        def descent_to(j: int) -> FloatArray:
            xyz, q = goal_poses[j]
            k = best_pose(j)
            return self.descent(ee_xyz, ee_quat, xyz[k], q[k])

        # Hypotheses g != first all choose `first`; hypothesis g == first chooses `second`.
        b_first = float(b[first])
        xyz_first = goal_poses[first][0][best_pose(first)]
        committed = (self.params.commit_radius_m > 0 and b_first < self.params.commit_max_probability
                     and float(np.linalg.norm(xyz_first - ee_xyz)) <= self.params.commit_radius_m)
        twist = (1.0 if committed else 1.0 - b_first) * descent_to(first)
        if second >= 0 and not committed:
            twist += b_first * descent_to(second)
        most_likely = int(np.argmax(b))
        target = (second if most_likely == first else first)
        heading = first if (committed or 1.0 - b_first >= b_first or second < 0) else second
        if not np.isfinite(twist).all():
            raise InputError("robot_twist: computed a non-finite twist")
        return TwistResult(self.limit(twist), target, values, heading)

    def _human_aware_order(self, wps: list[int], best_cost: FloatArray, costs: FloatArray,
                           segment: dict[int, tuple[int, int]], goal_poses: list[tuple[FloatArray, FloatArray]],
                           hand_xyz: FloatArray, human_constraint: Collection[int]) -> list[int]:
        """The first two targets of the human-aware choice: the possible WPs whose cheapest goal pose is farther
        than ``hand_clearance_m`` from the hand, open human-constraint WPs first, then by cost-to-go."""
        hand = validation.position("hand position", hand_xyz)
        clear = []
        for j in wps:
            start, count = segment[j]
            xyz = goal_poses[j][0][int(np.argmin(costs[start : start + count]))]
            if float(np.linalg.norm(xyz - hand)) > self.params.hand_clearance_m:
                clear.append(j)
        first_class = set(human_constraint)
        return sorted(clear, key=lambda j: (j not in first_class, float(best_cost[j]), j))[:2]

    def home_twist(self, ee_xyz: FloatArray, ee_quat: FloatArray, home_xyz: FloatArray, home_quat: FloatArray) -> FloatArray:
        """The twist (6,) that descends the cost-to-go to the waiting pose: zero once within AT_HOME_M and
        AT_HOME_RAD of it (the Huber descent alone only approaches it). With ``retreat_level_first`` an arm
        more than LEVEL_BAND_M below the pose and more than AT_HOME_M beside it first descends to the point at
        its own height above-or-below the pose."""
        if (float(np.linalg.norm(home_xyz - ee_xyz)) <= AT_HOME_M
                and float(quat_angle(home_quat, ee_quat)) <= AT_HOME_RAD):
            return np.zeros(6)
        target = home_xyz
        if (self.params.retreat_level_first and home_xyz[2] - ee_xyz[2] > LEVEL_BAND_M
                and float(np.linalg.norm(home_xyz[:2] - ee_xyz[:2])) > AT_HOME_M):
            target = np.array([home_xyz[0], home_xyz[1], ee_xyz[2]])
        return self.limit(self.descent(ee_xyz, ee_quat, target, home_quat))

    def _stacked(self, goal_poses: list[tuple[FloatArray, FloatArray]],
                 wps: list[int]) -> _Stacked:
        """Segment starts and counts, and the stacked positions and quaternions of the goal poses of
        ``wps``. Goal poses change when perception re-publishes them, the possible goals at most once
        per Algorithm I cycle, while this runs for every hand sample and EE pose: the last stacking is
        kept and reused while the same arrays (by identity; the cache holds them) are asked for."""
        key = [(j, goal_poses[j][0], goal_poses[j][1]) for j in wps]
        cached = self._stack_cache
        if cached is not None and len(cached[0]) == len(key) and all(
                a[0] == b[0] and a[1] is b[1] and a[2] is b[2] for a, b in zip(cached[0], key, strict=True)):
            return cached[1]
        counts: NDArray[np.intp] = np.array([len(goal_poses[j][0]) for j in wps], dtype=np.intp)
        starts: NDArray[np.intp] = np.concatenate([np.zeros(1, dtype=np.intp), np.cumsum(counts)[:-1]])
        all_xyz: FloatArray = np.concatenate([goal_poses[j][0] for j in wps])
        all_quat: FloatArray = np.concatenate([goal_poses[j][1] for j in wps])
        stacked: _Stacked = (starts, counts, all_xyz, all_quat)
        self._stack_cache = (key, stacked)
        return stacked
