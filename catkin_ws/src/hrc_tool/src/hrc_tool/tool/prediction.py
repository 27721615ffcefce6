"""Human goal prediction: maximum-entropy inverse optimal control (the seed paper's Eq. 1).

    log P(g | xi) = log P(g) - C_g(xi_{S->Q}) - C*(Q->g) + C*(S->g) - log Z

C*(A->g) = beta * |A - g| (straight-line cost-to-go). The observed cost is
C_g(xi) = beta * (L + kappa * t_away_g): L is the path length since the start point S (the same
for every goal, so it cancels in the linear form) and t_away_g the time since S that the hand
has *not* spent slow inside goal g's region. With kappa = 0 this is exactly the seed paper's Eq. 1.

Why kappa: with C = beta * path length alone the posterior only sees progress
|S - g| - |Q - g|. By the triangle inequality a WP further along the same line gains at least
as much progress as the WP the hand stopped on, so a hand resting on a middle WP of a row can
never make that WP exceed P = 0.5, whatever beta; Algorithm I would never free a robot
constraint there. A time cost that a goal-directed human stops paying once it is working on its
goal is the MaxEnt way to let a dwell count as evidence (tests/unit/test_prediction.py shows
both the failure at kappa = 0 and the fix).

The start point S is re-anchored when a new reach begins: the hand has rested (filtered speed
below rest_speed for rest_time) and then leaves the rest point by more than leave_radius.
The seed authors' squared variant (humpred.py: beta = 10, costs squared) is cost="squared", the paper
profile's: log P(g) = log P(g) - (beta (L + |Q-g|))^2 + (beta |S-g|)^2. Its cross term 2 beta^2 L |Q-g| weighs
the current distance by the path walked, so once L is metres (tracker noise alone adds about 1 m/s on the raw
hand) one sample nearer another WP moves the whole belief to it: the paper profile takes the 5-sample median.
Evaluated in logarithms, it never restarts; humpred.py's float exp underflows once beta (L + min |Q-g|) > 27.3,
divides 0 by 0 and restarts from a uniform belief (every ~2 s on the raw simulated hand), which no T_min survives.

With ``carry_belief`` (the default profile) the same linear evidence is folded in recursively, sample
by sample: log P(g) += beta * (d_g(Q_prev) - d_g(Q)) (which telescopes to Eq. 1's beta(|S-g| - |Q-g|)),
plus kappa * beta * dt for the WP the hand is working on, with three additions measured on real Kinect
reaches (scripts/eval_prediction, tuned on actor A of the public dataset only):
  * goals are WP *regions* (the WP footprint, ``goal_half_extent_m`` along and across its yaw), so a
    working hand that moves screw to screw over one WP neither loses progress nor re-anchors;
  * a goal-switch rate (``switch_rate_hz``, a hidden-Markov goal that may change) bounds how sure the
    belief gets, so a wrong early guess recovers, and the belief carries over new reaches and
    tracking gaps instead of restarting from the prior (which cut the continuous timer);
  * a heading term: the direction of the hand's displacement since S against the direction to each
    goal, with the systematic curvature of human reaches (``curvature_bias_rad``: real right-arm
    reaches start ~20 deg clockwise, seen from above, of the goal direction and bend towards it).
    Path length alone separates two goals in nearly the same direction only to second order.
  * a re-anchored reach counts the progress the hand made while leaving S (Eq. 1 from S), and the evidence
    (progress, heading) can take a shorter median than the rest/leave filter (``evidence_window``): less lag;
  * mid-reach (``reach_window``, 1 in the default profile; the paper profile has no carry_belief and no use for it),
    farther than ``reach_radius_m`` from every WP region, the evidence takes the median of ``reach_window`` samples
    (1 = the raw hand, 0 = the evidence's own median): a 5-sample median lags a
    moving hand by two samples, 8 % of a real 1.3 s reach, while near the WPs (dwells, working motion) the evidence
    keeps its median. Only on a reach that set off from a rest away from every WP (from home, as every reach of the
    Kinect dataset): a reach that leaves a WP (to the next one, or home after the last task) keeps the median, since
    there the raw hand's tracker noise on the way home and at rest flipped the argmax to the robot's last WP and the
    twist backed off it (docs/design.md, section 6). And a raw sample farther than ``reach_gate_m`` from the
    filtered hand is a tracker outlier (the other hand, a re-acquisition): the evidence keeps its median for it.
Parameters are in seconds and metres, so 20 Hz and 30 Hz trackers give the same belief per second.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray


class CostModel(StrEnum):
    LINEAR = "linear"     # the seed paper's Eq. 1 (plus the optional MaxEnt time cost)
    SQUARED = "squared"   # the seed authors' humpred.py


FOOTPRINT_MARGIN_M = 0.01  # working motion: the hand stays over the WP's footprint up to this much past its edge
COST_LINEAR = CostModel.LINEAR
COST_SQUARED = CostModel.SQUARED


@dataclass(frozen=True)
class PredictionParams:
    beta: float = 40.0                # rationality, 1/m
    cost: str = COST_LINEAR           # "linear" (Eq. 1) or "squared" (seed humpred.py)
    time_cost_mps: float = 0.6        # kappa: path length (m) worth one second away from the goal
    goal_radius_m: float = 0.15       # hand within this of its nearest WP counts as "at" it
    rest_speed_mps: float = 0.12      # filtered hand speed below this = slow / resting
    rest_time_s: float = 0.2          # slow for this long = resting (enables re-anchoring)
    leave_radius_m: float = 0.05      # leaving the rest point by this much starts a new reach
    filter_window: int = 5            # samples in the component-wise median filter (1 = raw)
    evidence_window: int = 5          # median of this many samples for the evidence (carry_belief; 0 = filter_window)
    reach_window: int = 1             # samples: median for the evidence mid-reach (0 = evidence_window; 1 = raw hand)
    reach_radius_m: float = 0.15      # m, mid-reach = farther than this from every WP region
    reach_gate_m: float = 0.1         # m, mid-reach a raw sample farther than this from the filtered hand is an outlier (0: none)
    speed_window_s: float = 0.2       # speed = displacement of the filtered hand over this window
    max_gap_s: float = 0.5            # a longer gap: new reach (carry_belief: only the speed estimate restarts)
    carry_belief: bool = True         # fold evidence in recursively and keep it over reaches and gaps
    switch_rate_hz: float = 0.5       # goal-switch hazard, 1/s (carry_belief only; 0 = never)
    heading_sd_rad: float = 0.2618    # heading-term spread, rad (15 deg; carry_belief only; 0 = off)
    curvature_bias_rad: float = 0.0   # initial heading minus goal direction, rad, seen from above (+ = CCW)
    none_prior: float = 0.2           # prior of "none of the WPs" (carry_belief only; 0 = no such hypothesis)
    heading_outlier: float = 0.03     # heading likelihood floor (share of headings that go to no WP)
    heading_min_m: float = 0.01       # heading term off until the hand is this far from S (xy), m
    heading_full_m: float = 0.03      # ... and at full weight from this far, m
    goal_half_extent_m: tuple[float, float] = (0.15, 0.035)  # WP region: half length along / across its yaw, m
    work_speed_mps: float = 0.2       # inside a WP region and slower than this = working on it (0: rest_speed)
    max_step_s: float = 0.1           # longer sample intervals count as this much for hazard and dwell, s
    rest_away_is_start: bool = False  # without carry_belief: a hand resting away from every WP restarts Eq. 1 there

    def __post_init__(self) -> None:
        if self.cost not in tuple(CostModel):
            raise ValueError(f"cost must be '{COST_LINEAR}' or '{COST_SQUARED}', got {self.cost!r}")
        object.__setattr__(self, "cost", CostModel(self.cost))
        for name in ("beta", "goal_radius_m", "rest_speed_mps", "leave_radius_m", "speed_window_s", "max_gap_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value}")
        if not (np.isfinite(self.time_cost_mps) and self.time_cost_mps >= 0):
            raise ValueError(f"time_cost_mps must be >= 0, got {self.time_cost_mps}")
        if self.rest_time_s < 0 or int(self.filter_window) < 1 or int(self.evidence_window) < 0:
            raise ValueError("rest_time_s must be >= 0, filter_window >= 1 and evidence_window >= 0")
        if int(self.reach_window) < 0 or not (np.isfinite(self.reach_radius_m) and self.reach_radius_m >= 0):
            raise ValueError(f"reach_window and reach_radius_m must be >= 0, got {self.reach_window}, {self.reach_radius_m}")
        if not (np.isfinite(self.reach_gate_m) and self.reach_gate_m >= 0):
            raise ValueError(f"reach_gate_m must be >= 0 (0 = no outlier gate), got {self.reach_gate_m}")
        object.__setattr__(self, "goal_half_extent_m", tuple(float(v) for v in self.goal_half_extent_m))
        if not 0 <= self.none_prior < 1:
            raise ValueError(f"none_prior must be in [0, 1), got {self.none_prior}")
        if not 0 < self.heading_outlier <= 1:
            raise ValueError(f"heading_outlier must be in (0, 1], got {self.heading_outlier}")
        for name in ("switch_rate_hz", "heading_sd_rad", "work_speed_mps", "heading_min_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be >= 0, got {value}")
        if len(self.goal_half_extent_m) != 2 or not all(np.isfinite(v) and v >= 0 for v in self.goal_half_extent_m):
            raise ValueError(f"goal_half_extent_m must be two numbers >= 0, got {self.goal_half_extent_m}")
        if not np.isfinite(self.curvature_bias_rad) or abs(self.curvature_bias_rad) > np.pi / 2:
            raise ValueError(f"curvature_bias_rad must be within [-pi/2, pi/2], got {self.curvature_bias_rad}")
        if not (self.heading_full_m > self.heading_min_m and self.max_step_s > 0):
            raise ValueError("heading_full_m must exceed heading_min_m and max_step_s must be > 0")
        if self.carry_belief and self.cost != COST_LINEAR:
            raise ValueError("carry_belief needs cost 'linear' (the squared form is not recursive)")


    @classmethod
    def paper(cls, **overrides: object) -> PredictionParams:
        """Eq. 1 as the paper states it: beta 10 (humpred.py), no time cost, raw hand, evaluated from the reach's
        start S, point goals; ``overrides`` on top (config/tool_paper.yaml: cost="squared", filter_window=5)."""
        values: dict[str, object] = dict(beta=10.0, time_cost_mps=0.0, filter_window=1, evidence_window=0, carry_belief=False,
                                         switch_rate_hz=0.0, heading_sd_rad=0.0, goal_half_extent_m=(0.0, 0.0))
        values.update(overrides)
        return cls(**values)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Belief:
    probabilities: FloatArray     # (N,), sums to 1
    log_probabilities: FloatArray  # (N,)
    most_likely: int
    new_reach: bool               # this sample re-anchored S
    start_point: FloatArray       # (3,) S
    hand: FloatArray              # (3,) filtered hand position Q
    hand_seq: int                 # valid samples used so far


@dataclass
class _Reach:
    start: FloatArray
    start_time: float
    path_length_m: float = 0.0
    time_away_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    from_wp: bool = False   # set off from a rest at a WP (or started within goal_radius_m of one)


def log_normalize(log_w: FloatArray) -> FloatArray:
    """log_w - log(sum(exp(log_w))), shifted by the maximum (array methods: this runs several times a sample)."""
    m = float(log_w.max())
    return log_w - (m + math.log(float(np.exp(log_w - m).sum())))


class GoalPredictor:
    """Belief over which WP the human hand is heading to / working on. One `update` per sample."""

    def __init__(self, params: PredictionParams, wp_positions: FloatArray, log_prior: FloatArray | None = None,
                 wp_yaw: FloatArray | None = None) -> None:
        self.params = params
        hx, hy = params.goal_half_extent_m
        self._lo, self._hi = np.array([[-hx], [-hy]]), np.array([[hx], [hy]])
        self._log_outlier = float(np.log(params.heading_outlier))
        self._goals: FloatArray = np.zeros((0, 3))
        self._log_prior: FloatArray = np.zeros(0)
        # Per scene (set_workpieces), laid out for the per-sample vector math: WP centres xy as (2, N), z (N,),
        # the yaw's cos on both rows and sin as (+s, -s) (see _region_xy), the "none"-extended log prior.
        self._goals_xy: FloatArray = np.zeros((2, 0))
        self._goals_z: FloatArray = np.zeros(0)
        self._cos2: FloatArray = np.zeros((2, 0))
        self._sin2: FloatArray = np.zeros((2, 0))
        self._prior_ext: FloatArray = np.zeros(1)
        self._mix_cache: tuple[float, float, float] = (math.nan, 0.0, 0.0)   # dt -> (log(1 - mix), log(mix))
        self._seq = 0  # valid samples over the predictor's life (not reset with the reach)
        self._log_belief: FloatArray | None = None   # carry_belief: the recursive belief (without heading)
        self._last_dist: FloatArray | None = None
        self._last_q: FloatArray | None = None
        self.set_workpieces(wp_positions, log_prior, wp_yaw)

    @property
    def n_goals(self) -> int:
        return int(self._goals.shape[0])

    def set_workpieces(self, wp_positions: FloatArray, log_prior: FloatArray | None = None,
                       wp_yaw: FloatArray | None = None) -> None:
        """WP centres (N, 3) in the hand's frame (z up), optional log prior and WP yaws (N,) rad."""
        goals = validation.finite_array("workpiece positions", wp_positions)
        if goals.ndim != 2 or goals.shape[1] != 3 or goals.shape[0] == 0:
            raise InputError(f"workpiece positions: expected shape (N>0, 3), got {goals.shape}")
        if log_prior is None:
            prior: FloatArray = np.full(goals.shape[0], -np.log(goals.shape[0]))
        else:
            prior = validation.finite_array("log prior", log_prior, (goals.shape[0],))
        yaw = np.zeros(goals.shape[0]) if wp_yaw is None else validation.finite_array("workpiece yaws", wp_yaw, (goals.shape[0],))
        changed_count = goals.shape[0] != self._goals.shape[0]
        self._goals = goals.copy()
        self._log_prior = log_normalize(prior)
        c, s = np.cos(yaw), np.sin(yaw)
        self._goals_xy = np.ascontiguousarray(goals[:, :2].T)
        self._goals_z = goals[:, 2].copy()
        self._cos2 = np.stack([c, c])
        self._sin2 = np.stack([s, -s])
        self._prior_ext = self._log_prior_ext()
        if changed_count:
            self.reset()
        elif self._log_belief is not None and self._last_q is not None:
            self._last_dist = self._region_distance(self._last_q)  # moved WPs: no spurious progress

    def reset(self) -> None:
        self._reach: _Reach | None = None
        self._raw: deque[FloatArray] = deque(maxlen=max(int(self.params.filter_window), int(self.params.evidence_window),
                                                         int(self.params.reach_window)))
        self._track: deque[tuple[float, FloatArray]] = deque()
        self._last_time: float | None = None
        self._last_q = None
        self._slow_since: float | None = None
        self._rest_point: FloatArray | None = None
        self._rest_goal: int = -1
        self._log_belief = None   # carry_belief: the recursive belief (without heading)
        self._last_dist = None

    def region_points(self, q: FloatArray) -> FloatArray:
        """(N, 3): the point of each WP region nearest to q (the WP centre for point goals)."""
        return np.column_stack([self._region_xy(q).T, self._goals_z])

    def _region_xy(self, q: FloatArray) -> FloatArray:
        """(2, N): x and y of each WP region's point nearest to q. With the WP axes u = (c, s), v = (-s, c),
        q's offset r from the centre is (u.r, v.r) = (c rx + s ry, c ry - s rx) in WP coordinates, clipped to
        the half extents, and back in xy (c lx - s ly, c ly + s lx): rows of (2, N) arrays with the second
        operand's rows swapped, so one pass serves both coordinates."""
        hx, hy = self.params.goal_half_extent_m
        if hx == 0.0 and hy == 0.0:
            return self._goals_xy   # point goals
        rel = q[:2, None] - self._goals_xy
        local = self._cos2 * rel + self._sin2 * rel[::-1]
        local = np.minimum(np.maximum(local, self._lo), self._hi)
        out: FloatArray = self._goals_xy + (self._cos2 * local - self._sin2 * local[::-1])
        return out

    def _in_footprint(self, q: FloatArray, wp: int, region_xy: FloatArray) -> bool:
        """The hand is over WP ``wp``'s footprint (xy, within FOOTPRINT_MARGIN_M of its edge); ``region_xy``:
        _region_xy(q)."""
        return math.hypot(float(region_xy[0, wp]) - float(q[0]), float(region_xy[1, wp]) - float(q[1])) <= FOOTPRINT_MARGIN_M

    def _region_distance(self, q: FloatArray, region_xy: FloatArray | None = None) -> FloatArray:
        """(N,): distance from q to each WP region (``region_xy``: _region_xy(q), when already computed)."""
        xy = self._region_xy(q) if region_xy is None else region_xy
        gap = xy - q[:2, None]
        gap *= gap
        dz = self._goals_z - q[2]
        dist: FloatArray = np.sqrt(gap[0] + gap[1] + dz * dz)
        return dist

    def update(self, now: float, hand_xyz: FloatArray) -> Belief:
        """Fold in one hand sample taken at `now` (s); returns the belief after it."""
        raw = validation.position("hand position", hand_xyz)
        if not np.isfinite(now):
            raise InputError("prediction: time is not finite")
        p = self.params
        new_reach = False
        if self._last_time is not None and now < self._last_time:
            self.reset()  # time went backwards: a new session (or a bag looping)
        if self._last_time is not None and now - self._last_time > p.max_gap_s:
            self._track.clear()
            if not p.carry_belief:
                self._raw.clear()
                self._reach = None
            # carry_belief keeps the median filter's samples over the gap: the first sample after it (a
            # tracker re-acquiring the body is often wrong) is outvoted by the last ones before it.
        self._raw.append(raw)
        q = self._median(p.filter_window)
        started = False   # a reach starts at this sample (not a re-anchored one)
        if self._reach is None:
            started = True
            self._reach = _Reach(start=q.copy(), start_time=now, time_away_s=np.zeros(self.n_goals))
            self._slow_since = None
            self._rest_point = None
            self._last_q = q
            self._last_time = now
            new_reach = True
        dt = max(0.0, now - (now if self._last_time is None else self._last_time))
        assert self._last_q is not None
        speed = self._speed(now, q)
        slow = speed < p.rest_speed_mps
        region_xy = self._region_xy(q) if p.carry_belief else self._goals_xy   # point goals without carry_belief
        dist_q = self._region_distance(q, region_xy)
        nearest = int(dist_q.argmin())
        in_region = bool(dist_q[nearest] < p.goal_radius_m)
        if started and self._reach is not None:
            self._reach.from_wp = in_region   # a reach that starts in a WP's zone leaves that WP

        # Rest detection and re-anchoring of the start point S.
        if self._rest_point is not None:
            if _norm3(q - self._rest_point) <= p.leave_radius_m:
                self._rest_point += 0.05 * (q - self._rest_point)
            elif p.carry_belief and self._rest_goal >= 0 and self._in_footprint(q, self._rest_goal, region_xy):
                self._rest_point = q.copy()  # working motion over the same WP: not a new reach
            else:
                self._reanchor(now)
                new_reach = True
        elif slow:
            self._slow_since = now if self._slow_since is None else self._slow_since
            if now - self._slow_since >= p.rest_time_s:
                self._rest_point = q.copy()
                self._rest_goal = nearest if in_region else -1
        else:
            self._slow_since = None

        reach = self._reach
        reach.path_length_m += _norm3(q - self._last_q)
        working_speed = p.work_speed_mps if (p.carry_belief and p.work_speed_mps > 0) else p.rest_speed_mps
        at_goal = nearest if (speed < working_speed and in_region) else -1   # the WP being worked on, or -1
        if p.carry_belief:
            resting_away = slow and self._rest_point is not None and self._rest_goal < 0
            if p.evidence_window in (0, p.filter_window):
                q_ev, xy_ev, dist_ev = q, region_xy, dist_q
            else:
                q_ev = self._median(p.evidence_window)
                xy_ev = self._region_xy(q_ev)
                dist_ev = self._region_distance(q_ev, xy_ev)
            if (p.reach_window > 0 and p.reach_window != p.evidence_window and dist_q[nearest] >= p.reach_radius_m
                    and not reach.from_wp):
                # Mid-reach from a rest away from the WPs: a shorter median (less lag), unless this sample is an
                # outlier. The evidence telescopes whichever point it is computed on (the belief is Eq. 1's
                # beta (|S-g| - |Q-g|) at the current evidence point), so a change of source only moves Q, by the
                # lag of the longer median.
                q_short = self._median(p.reach_window)
                if p.reach_gate_m <= 0 or _norm3(q_short - q) <= p.reach_gate_m:
                    q_ev = q_short
                    xy_ev = self._region_xy(q_ev)
                    dist_ev = self._region_distance(q_ev, xy_ev)
            log_p = self._recursive(q_ev, dist_ev, at_goal, min(dt, p.max_step_s), resting_away, xy_ev)
        else:
            if p.rest_away_is_start and slow and self._rest_point is not None and self._rest_goal < 0:
                # A hand resting away from every WP is on no reach: Eq. 1's p0 is where it rests (S = Q, L = 0,
                # so the belief is the prior) until it sets off again.
                reach = self._reach = _Reach(start=q.copy(), start_time=now, time_away_s=np.zeros(self.n_goals))
            away = np.full(self.n_goals, dt)
            if at_goal >= 0:
                away[at_goal] = 0.0
            reach.time_away_s = reach.time_away_s + away
            log_p = self._log_posterior(q, dist_q)
        self._last_q = q
        self._last_time = now
        self._seq += 1
        probs = np.exp(log_p)
        probs /= probs.sum()
        return Belief(
            probabilities=probs,
            log_probabilities=log_p,
            most_likely=int(probs.argmax()),
            new_reach=new_reach,
            start_point=reach.start.copy(),
            hand=q.copy(),
            hand_seq=self._seq,
        )

    def _median(self, window: int) -> FloatArray:
        """Component-wise median of the last ``window`` raw samples (fewer right after a start)."""
        raw = self._raw
        if window == 1 or len(raw) == 1:
            return raw[-1]
        last = np.array(raw if len(raw) <= window else list(raw)[-int(window):])
        # np.median's own result (the middle sorted sample, or the mean of the two middle ones), without its
        # general-purpose overhead: sort each component and pick.
        last.sort(axis=0)
        half = last.shape[0] // 2
        median: FloatArray = last[half] if last.shape[0] % 2 else (last[half - 1] + last[half]) / 2.0
        return median

    def _reanchor(self, now: float) -> None:
        """A new reach from the rest point: S = the rest point, and a new choice of goal (evidence from S,
        as Eq. 1). The hand has already left S by leave_radius_m; that progress counts."""
        assert self._rest_point is not None
        self._reach = _Reach(start=self._rest_point.copy(), start_time=now, time_away_s=np.zeros(self.n_goals),
                             from_wp=self._rest_goal >= 0)
        self._rest_point = None
        self._slow_since = None
        self._log_belief = None
        self._last_dist = self._region_distance(self._reach.start)

    def _speed(self, now: float, q: FloatArray) -> float:
        self._track.append((now, q))
        while len(self._track) > 2 and now - self._track[1][0] >= self.params.speed_window_s:
            self._track.popleft()
        t0, q0 = self._track[0]
        if now - t0 <= 0:
            return 0.0
        return _norm3(q - q0) / (now - t0)

    def _recursive(self, q: FloatArray, dist_q: FloatArray, at_goal: int, dt: float,
                   resting_away: bool = False, region_xy: FloatArray | None = None) -> FloatArray:
        """carry_belief: fold this sample's evidence into the running belief; returns it with the heading term.

        The running belief has one hypothesis more than there are WPs: "none of them" (the hand going home
        or to a tool), prior ``none_prior``, which gains no progress, no dwell and only the heading floor.
        Its mass is spread evenly over the WPs in the output: "don't know" rather than a confident wrong WP.
        ``at_goal``: the WP the hand is working on (dwell evidence), -1 for none."""
        p = self.params
        n = self.n_goals
        prior = self._prior_ext
        if self._log_belief is None or self._last_dist is None:
            self._log_belief = prior.copy()
            if self._last_dist is None:
                self._last_dist = dist_q
        log_b = self._log_belief
        if p.switch_rate_hz > 0 and dt > 0:
            cached_dt, log_stay, log_mix = self._mix_cache
            if dt != cached_dt:   # the sample interval rarely changes: its two logs once per interval
                mix = 1.0 - float(np.exp(-p.switch_rate_hz * dt))
                log_stay, log_mix = float(np.log1p(-mix)), float(np.log(mix))
                self._mix_cache = (dt, log_stay, log_mix)
            log_b = np.logaddexp(log_stay + log_b, log_mix + prior)
        else:
            log_b = log_b.copy()
        # The evidence: progress towards each WP region, plus the dwell term for the WP worked on ("none"
        # gains neither).
        log_b[:n] += p.beta * (self._last_dist - dist_q)
        if at_goal >= 0:
            log_b[at_goal] += p.beta * p.time_cost_mps * dt
        self._log_belief = log_normalize(log_b)
        self._last_dist = dist_q
        out = self._log_belief
        if p.heading_sd_rad > 0 and not resting_away:
            # The heading is a cue of a reach in progress or ended at a WP: for a hand resting away from
            # every WP (home) it is old news, and the belief should relax to the prior.
            heading, heading_none = self._heading(q, region_xy)
            if heading is not None:   # None: too close to S for a heading (the term is zero)
                out = out.copy()
                out[:n] += heading
                out[n] += heading_none
                out = log_normalize(out)
        if p.none_prior <= 0:
            return out[:n]
        return log_normalize(np.logaddexp(out[:n], out[n] - math.log(n)))

    def _log_prior_ext(self) -> FloatArray:
        """The WP prior with the "none" hypothesis appended (log; -inf share for none_prior 0)."""
        none = self.params.none_prior
        if none <= 0:
            return np.append(self._log_prior, -np.inf)
        return np.append(self._log_prior + np.log1p(-none), np.log(none))

    def _heading(self, q: FloatArray, region_xy: FloatArray | None = None) -> tuple[FloatArray | None, float]:
        """Log-likelihood of the displacement direction since S for each goal and for "none" (None, 0 near S:
        no heading term). ``region_xy``: _region_xy(q), when already computed."""
        p = self.params
        assert self._reach is not None
        start = self._reach.start
        dx, dy = float(q[0] - start[0]), float(q[1] - start[1])
        moved = math.sqrt(dx * dx + dy * dy)
        if moved <= p.heading_min_m:
            return None, 0.0
        xy = self._region_xy(q) if region_xy is None else region_xy
        gx, gy = xy[0] - float(start[0]), xy[1] - float(start[1])   # start -> each goal region, (N,) each
        angle = np.arctan2(gx * dy - gy * dx, gx * dx + gy * dy)   # goal direction -> hand direction, CCW +
        if p.curvature_bias_rad != 0.0:
            span = np.sqrt(gx * gx + gy * gy)
            expected = p.curvature_bias_rad * (1.0 - np.clip(moved / np.maximum(span, 1e-6), 0.0, 1.0))
            diff = angle - expected
            err = np.arctan2(np.sin(diff), np.cos(diff))   # wrapped to [-pi, pi]
        else:
            err = angle   # already in [-pi, pi]
        weight = min(1.0, (moved - p.heading_min_m) / (p.heading_full_m - p.heading_min_m))
        # A robust likelihood: Gaussian in the heading error, mixed with a uniform outlier share, so a
        # hand heading to none of the WPs (home, a tool) favours none of them.
        err = err / p.heading_sd_rad
        fit = np.logaddexp(-0.5 * (err * err), self._log_outlier)
        return fit * weight, weight * self._log_outlier

    def _log_posterior(self, q: FloatArray, dist_q: FloatArray) -> FloatArray:
        p = self.params
        reach = self._reach
        assert reach is not None
        dist_s = np.linalg.norm(self._goals - reach.start, axis=1)
        cost_so_far = p.beta * (reach.path_length_m + p.time_cost_mps * reach.time_away_s)
        cost_to_go = p.beta * dist_q
        cost_start = p.beta * dist_s
        if p.cost == COST_LINEAR:
            log_w = self._log_prior - cost_so_far - cost_to_go + cost_start
        else:
            log_w = self._log_prior - (cost_so_far + cost_to_go) ** 2 + cost_start**2
        return log_normalize(log_w)


def _norm3(v: FloatArray) -> float:
    """Euclidean norm of a short vector (np.linalg.norm's sqrt(v . v) without its overhead)."""
    return math.sqrt(float(v.dot(v)))
