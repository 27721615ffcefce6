"""Human goal prediction: maximum-entropy inverse optimal control (SPEC 3.1, seed Eq. 1).

    log P(g | xi) = log P(g) - C_g(xi_{S->Q}) - C*(Q->g) + C*(S->g) - log Z

C*(A->g) = beta * |A - g| (straight-line cost-to-go). The observed cost is
C_g(xi) = beta * (L + kappa * t_away_g): L is the path length since the start point S (the same
for every goal, so it cancels in the linear form) and t_away_g the time since S that the hand
has *not* spent slow inside goal g's region. With kappa = 0 this is exactly the spec's formula.

Why kappa: with C = beta * path length alone the posterior only sees progress
|S - g| - |Q - g|. By the triangle inequality a WP further along the same line gains at least
as much progress as the WP the hand stopped on, so a hand resting on a middle WP of a row can
never make that WP exceed P = 0.5, whatever beta; Algorithm I would never free a robot
constraint there. A time cost that a goal-directed human stops paying once it is working on its
goal is the MaxEnt way to let a dwell count as evidence (tests/unit/test_prediction.py shows
both the failure at kappa = 0 and the fix).

The start point S is re-anchored when a new reach begins: the hand has rested (filtered speed
below rest_speed for rest_time) and then leaves the rest point by more than leave_radius.
The seed authors' squared variant (humpred.py: beta = 10, costs squared) is cost="squared".
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray


class CostModel(StrEnum):
    LINEAR = "linear"     # SPEC Eq. 1 (plus the optional MaxEnt time cost)
    SQUARED = "squared"   # the seed authors' humpred.py


COST_LINEAR = CostModel.LINEAR
COST_SQUARED = CostModel.SQUARED


@dataclass(frozen=True)
class PredictionParams:
    beta: float = 20.0                # rationality, 1/m
    cost: str = COST_LINEAR           # "linear" (Eq. 1) or "squared" (seed humpred.py)
    time_cost_mps: float = 0.6        # kappa: path length (m) worth one second away from the goal
    goal_radius_m: float = 0.15       # hand within this of its nearest WP counts as "at" it
    rest_speed_mps: float = 0.12      # filtered hand speed below this = slow / resting
    rest_time_s: float = 0.2          # slow for this long = resting (enables re-anchoring)
    leave_radius_m: float = 0.05      # leaving the rest point by this much starts a new reach
    filter_window: int = 5            # samples in the component-wise median filter (1 = raw)
    speed_window_s: float = 0.2       # speed = displacement of the filtered hand over this window
    max_gap_s: float = 0.5            # a longer gap between samples starts a new reach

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
        if self.rest_time_s < 0 or int(self.filter_window) < 1:
            raise ValueError("rest_time_s must be >= 0 and filter_window >= 1")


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


def log_normalize(log_w: FloatArray) -> FloatArray:
    m = float(np.max(log_w))
    return log_w - (m + float(np.log(np.sum(np.exp(log_w - m)))))


class GoalPredictor:
    """Belief over which WP the human hand is heading to / working on. One `update` per sample."""

    def __init__(self, params: PredictionParams, wp_positions: FloatArray, log_prior: FloatArray | None = None) -> None:
        self.params = params
        self._goals: FloatArray = np.zeros((0, 3))
        self._log_prior: FloatArray = np.zeros(0)
        self._seq = 0  # valid samples over the predictor's life (not reset with the reach)
        self.set_workpieces(wp_positions, log_prior)

    @property
    def n_goals(self) -> int:
        return int(self._goals.shape[0])

    def set_workpieces(self, wp_positions: FloatArray, log_prior: FloatArray | None = None) -> None:
        goals = validation.finite_array("workpiece positions", wp_positions)
        if goals.ndim != 2 or goals.shape[1] != 3 or goals.shape[0] == 0:
            raise InputError(f"workpiece positions: expected shape (N>0, 3), got {goals.shape}")
        if log_prior is None:
            prior: FloatArray = np.full(goals.shape[0], -np.log(goals.shape[0]))
        else:
            prior = validation.finite_array("log prior", log_prior, (goals.shape[0],))
        changed_count = goals.shape[0] != self._goals.shape[0]
        self._goals = goals.copy()
        self._log_prior = log_normalize(prior)
        if changed_count:
            self.reset()

    def reset(self) -> None:
        self._reach: _Reach | None = None
        self._raw: deque[FloatArray] = deque(maxlen=int(self.params.filter_window))
        self._track: deque[tuple[float, FloatArray]] = deque()
        self._last_time: float | None = None
        self._last_q: FloatArray | None = None
        self._slow_since: float | None = None
        self._rest_point: FloatArray | None = None

    def update(self, now: float, hand_xyz: FloatArray) -> Belief:
        """Fold in one hand sample taken at `now` (s); returns the belief after it."""
        raw = validation.position("hand position", hand_xyz)
        if not np.isfinite(now):
            raise InputError("prediction: time is not finite")
        p = self.params
        new_reach = False
        if self._last_time is not None and (now < self._last_time or now - self._last_time > p.max_gap_s):
            self._raw.clear()
            self._track.clear()
            self._reach = None
        self._raw.append(raw)
        q = np.median(np.asarray(self._raw), axis=0) if len(self._raw) > 1 else raw
        if self._reach is None:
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

        # Rest detection and re-anchoring of the start point S.
        if self._rest_point is not None:
            if np.linalg.norm(q - self._rest_point) > p.leave_radius_m:
                self._reach = _Reach(start=self._rest_point.copy(), start_time=now, time_away_s=np.zeros(self.n_goals))
                self._rest_point = None
                self._slow_since = None
                new_reach = True
            else:
                self._rest_point += 0.05 * (q - self._rest_point)
        elif slow:
            self._slow_since = now if self._slow_since is None else self._slow_since
            if now - self._slow_since >= p.rest_time_s:
                self._rest_point = q.copy()
        else:
            self._slow_since = None

        reach = self._reach
        reach.path_length_m += float(np.linalg.norm(q - self._last_q))
        dist_q = np.linalg.norm(self._goals - q, axis=1)
        at_goal = np.zeros(self.n_goals, dtype=bool)
        nearest = int(np.argmin(dist_q))
        if slow and dist_q[nearest] < p.goal_radius_m:
            at_goal[nearest] = True
        reach.time_away_s = reach.time_away_s + np.where(at_goal, 0.0, dt)

        log_p = self._log_posterior(q, dist_q)
        self._last_q = q
        self._last_time = now
        self._seq += 1
        probs = np.exp(log_p)
        probs /= probs.sum()
        return Belief(
            probabilities=probs,
            log_probabilities=log_p,
            most_likely=int(np.argmax(probs)),
            new_reach=new_reach,
            start_point=reach.start.copy(),
            hand=q.copy(),
            hand_seq=self._seq,
        )

    def _speed(self, now: float, q: FloatArray) -> float:
        self._track.append((now, q))
        while len(self._track) > 2 and now - self._track[1][0] >= self.params.speed_window_s:
            self._track.popleft()
        t0, q0 = self._track[0]
        if now - t0 <= 0:
            return 0.0
        return float(np.linalg.norm(q - q0) / (now - t0))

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
