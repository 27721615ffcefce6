"""The fault campaign's ROS-free side: the fault catalogue, its configuration (config/faults.yaml and the
consumers' timeouts from safety.yaml and tool.yaml), the online measures an injector keeps, the per-session
verdict and the table; and the kill plans (several SIGKILLs at planned times, a watcher node instead of the
injector) with their analysis. The nodes are hrc_tool/ros/fault_injector.py and crash_watcher.py, the
sessions hrc_tool/experiment/fault_campaign.py, the command scripts/fault_campaign.

Times: ``t`` is sim time (s, the session's /clock), ``wall`` a monotonic wall clock (s). A fault is applied
``start_s`` of sim time after /tool/ready and held ``duration_s`` (a kill: until the node's first message
after it, or the end of the session).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from hrc_common.errors import HrcError
from hrc_common.log_throttle import fault_class
from hrc_common.yaml_io import read_yaml

CONFIG_DIR = Path(__file__).resolve().parents[3] / "config"   # the package's config/

ROBOT, HUMAN = 1, 2

# The topic each killable node publishes steadily: its first message after a kill = the node is back.
NODE_TOPICS: dict[str, str] = {
    "perception": "/perception/status",
    "robot_goal": "/robot/possible_goals",
    "human_goal_prediction": "/human/goal_belief",
    "robot_twist": "/robot_twist/status",
    "robot_stop": "/robot/stop",
    "safety": "/safety/status",
    "skeleton_playback": "/human/skeleton",
    "robot_sim": "/clock",
}

KINDS = ("kill", "freeze", "dropout", "flood", "malformed", "master_restart", "clock_back")


@dataclass(frozen=True)
class Fault:
    """One fault class of the campaign: ``kind`` (one of KINDS), its ``target`` node for a kill, applied
    ``start_s`` after /tool/ready for ``duration_s`` (a dropout: one gap per entry of ``gaps_s``, 5 s apart)."""

    name: str
    kind: str
    start_s: float = 10.0
    duration_s: float = 3.0
    target: str = ""
    gaps_s: tuple[float, ...] = ()
    rate_factor: float = 10.0
    what: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"fault {self.name!r}: kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if self.kind == "kill" and self.target not in NODE_TOPICS:
            raise ValueError(f"fault {self.name!r}: cannot kill {self.target!r}; one of {', '.join(NODE_TOPICS)}")
        if not (math.isfinite(self.start_s) and self.start_s >= 0 and math.isfinite(self.duration_s)
                and self.duration_s > 0):
            raise ValueError(f"fault {self.name!r}: start_s must be >= 0 and duration_s > 0")

    def windows(self) -> list[tuple[float, float]]:
        """(start, end) of each held period, s after /tool/ready (a kill's end is set when it is measured)."""
        if self.kind == "dropout":
            return [(self.start_s + 5.0 * i, self.start_s + 5.0 * i + g) for i, g in enumerate(self.gaps_s)]
        return [(self.start_s, self.start_s + self.duration_s)]


def _kill(node: str) -> Fault:
    return Fault(f"kill {node}", "kill", target=node, duration_s=1.0, what=f"SIGKILL /{node} (roslaunch respawns it if respawn=true)")


CATALOGUE: dict[str, Fault] = {f.name: f for f in [
    *(_kill(n) for n in ("human_goal_prediction", "robot_goal", "robot_stop", "robot_twist", "safety", "perception",
                          "skeleton_playback", "robot_sim")),
    Fault("hand frozen", "freeze", duration_s=5.0,
          what="skeleton_playback paused (SIGSTOP); its last hand pose and skeleton repeated at 30 Hz with fresh stamps"),
    Fault("dropouts 0.3-2 s", "dropout", gaps_s=(0.3, 1.0, 2.0), duration_s=2.0,
          what="skeleton_playback paused (SIGSTOP) 0.3, 1.0 and 2.0 s, 5 s apart: no hand, no skeleton"),
    Fault("flood 10x", "flood", duration_s=5.0,
          what="the latest hand pose, skeleton and EE pose re-published at 10x their rate, latched inputs at 10 Hz"),
    Fault("malformed burst", "malformed", duration_s=5.0,
          what="30 Hz of malformed messages on every tool and safety input (NaN, wrong length, unknown code, "
               "negative T_min, unknown WP, wrong frame)"),
    Fault("master restarted", "master_restart", duration_s=5.0,
          what="SIGKILL the rosmaster, a new one on the same port after 1 s (empty: no registrations, no parameters)"),
    Fault("/clock back 5 s", "clock_back", duration_s=1.0,
          what="one /clock message 5 s older than the current time, then robot_sim's clock goes on"),
]}
KIND_ORDER = list(CATALOGUE)


def select(names: Sequence[str] | None) -> list[Fault]:
    """Faults of the catalogue by name (or by prefix: "kill" = every kill); all of them for None."""
    if not names:
        return list(CATALOGUE.values())
    out: list[Fault] = []
    for name in names:
        hits = [f for n, f in CATALOGUE.items() if n == name or n.startswith(name)]
        if not hits:
            raise ValueError(f"unknown fault {name!r}; known: {'; '.join(CATALOGUE)}")
        out.extend(h for h in hits if h not in out)
    return out


# --- configuration -------------------------------------------------------------------------------------


class FaultConfigError(HrcError, ValueError):
    """config/faults.yaml (or the consumer timeouts in safety.yaml / tool.yaml) cannot be used."""


@dataclass(frozen=True)
class CampaignConfig:
    """config/faults.yaml's ``faults:`` section (units there and below) and the consumers' input timeouts."""

    stale_timeouts_s: dict[str, float]   # topic -> s sim: no message stamped within this = the consumer's input is stale
    respawn_wait_s: float = 60.0         # s wall
    respawn_min_s: float = 0.1           # s wall
    master_restart_delay_s: float = 1.0  # s wall
    clock_back_s: float = 5.0            # s
    clock_back_wait_s: float = 30.0      # s wall
    twist_status_after_s: float = 1.0    # s sim
    log_tail_s: float = 0.5              # s wall
    write_period_s: float = 1.0          # s wall
    poll_s: float = 0.005                # s wall
    malformed_rate_hz: float = 30.0      # Hz sim
    freeze_rate_hz: float = 30.0         # Hz sim
    speed_min_dt_s: float = 0.05         # s sim
    stopping_grace_s: float = 0.5        # s sim
    still_mps: float = 0.001             # m/s
    crash_loop_restarts: int = 3         # restarts
    watcher_period_s: float = 0.02       # s wall
    goal_sample_s: float = 0.1           # s sim
    respawn_assumed_s: float = 3.0       # s sim
    timer_restart_drop_s: float = 1.5    # s

    @classmethod
    def load(cls, config_dir: Path = CONFIG_DIR) -> CampaignConfig:
        """faults.yaml, safety.yaml and tool.yaml of ``config_dir``; every key of faults.yaml must be known
        and every value a finite number >= 0."""
        doc = read_yaml(config_dir / "faults.yaml", FaultConfigError)
        section = doc.get("faults") if isinstance(doc, dict) else None
        if not isinstance(section, dict):
            raise FaultConfigError(f"{config_dir / 'faults.yaml'}: no 'faults:' section")
        known = {f.name: f for f in fields(cls) if f.name != "stale_timeouts_s"}
        values: dict[str, Any] = {}
        for key, value in section.items():
            if key not in known:
                raise FaultConfigError(f"{config_dir / 'faults.yaml'}: unknown key faults.{key}; known: {', '.join(known)}")
            values[key] = _number(config_dir / "faults.yaml", f"faults.{key}", value, integer=key == "crash_loop_restarts")
        return cls(stale_timeouts_s=consumer_timeouts(config_dir), **values)


def _number(path: Path, key: str, value: object, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise FaultConfigError(f"{path}: {key} = {value!r}, expected a finite number >= 0")
    if integer and value != int(value):
        raise FaultConfigError(f"{path}: {key} = {value!r}, expected a whole number")
    return int(value) if integer else float(value)


# Which consumer's timeout applies to which topic: safety (config/safety.yaml) on the skeleton, the joint states
# and the controller's twist; robot_twist (config/tool.yaml) on the EE pose, the belief, the possible goals, the stop.
STALE_SOURCES: dict[str, tuple[str, str, str]] = {
    "/human/skeleton": ("safety.yaml", "safety", "hand_timeout_s"),
    "/joint_states": ("safety.yaml", "safety", "joints_timeout_s"),
    "/robot/twist_stamped": ("safety.yaml", "safety", "twist_timeout_s"),
    "/robot/ee_pose_stamped": ("tool.yaml", "robot_twist", "ee_pose_timeout_s"),
    "/human/goal_belief": ("tool.yaml", "robot_twist", "belief_timeout_s"),
    "/robot/possible_goals": ("tool.yaml", "robot_twist", "goals_timeout_s"),
    "/robot/stop": ("tool.yaml", "robot_twist", "stop_timeout_s"),
}


def consumer_timeouts(config_dir: Path = CONFIG_DIR) -> dict[str, float]:
    """Topic -> the timeout (s) after which its consumer treats the input as missing, read from the consumer's
    own configuration (STALE_SOURCES), so that the campaign measures against the values the nodes run with."""
    docs: dict[str, Any] = {}
    out: dict[str, float] = {}
    for topic, (name, section, key) in STALE_SOURCES.items():
        if name not in docs:
            docs[name] = read_yaml(config_dir / name, FaultConfigError)
        value = (docs[name] or {}).get(section, {}).get(key) if isinstance(docs[name], dict) else None
        out[topic] = _number(config_dir / name, f"{section}.{key}", value)
    return out


# --- online measures (the injector calls these per message) ------------------------------------------


@dataclass
class StaleTracker:
    """Periods in which an input stream is stale: no message stamped within ``timeout_s`` (sim time) of the
    newest stamp so far. A stamp at or before it (a duplicate, a copy, or a /clock jump back of one message
    after which the clock goes on from where it was) changes nothing: measured from the newest stamp, a
    one-message jump back is no gap. (A clock that stays back hides a gap until it passes the old newest.)"""

    timeout_s: float
    last: float | None = None
    periods: list[tuple[float, float]] = field(default_factory=list)

    def arrival(self, t: float) -> None:
        if self.last is not None and t <= self.last:
            return
        if self.last is not None and t - self.last > self.timeout_s:
            self.periods.append((self.last + self.timeout_s, t))
        self.last = t

    def close(self, t_end: float) -> list[tuple[float, float]]:
        """Every stale period up to ``t_end`` (an open one included)."""
        out = list(self.periods)
        if self.last is not None and t_end - self.last > self.timeout_s:
            out.append((self.last + self.timeout_s, t_end))
        return out


@dataclass
class SpeedTrack:
    """EE speed (m/s) by finite differences of successive stamped EE positions, one sample per step of at
    least ``min_dt_s`` (10 ms samples at 100 Hz carry the position's rounding; 50 ms smooth it); a stamp at or
    before the previous one is ignored."""

    min_dt_s: float = 0.05
    samples: list[tuple[float, float]] = field(default_factory=list)
    _prev: tuple[float, float, float, float] | None = None

    def pose(self, t: float, x: float, y: float, z: float) -> None:
        if not all(math.isfinite(v) for v in (t, x, y, z)):
            return
        if self._prev is None:
            self._prev = (t, x, y, z)
            return
        if t <= self._prev[0]:     # a duplicate, or one message after a /clock jump back: as StaleTracker
            return
        dt = t - self._prev[0]
        if dt < self.min_dt_s:
            return
        px, py, pz = self._prev[1:]
        self.samples.append((t, math.dist((x, y, z), (px, py, pz)) / dt))
        self._prev = (t, x, y, z)


def max_in(samples: Iterable[tuple[float, float]], periods: Iterable[tuple[float, float]], grace_s: float = 0.0) -> float | None:
    """The largest sample value inside any period (after its first ``grace_s``); None if no sample falls in one."""
    spans = [(a + grace_s, b) for a, b in periods if b > a + grace_s]
    best: float | None = None
    for t, v in samples:
        if any(a <= t <= b for a, b in spans):
            best = v if best is None else max(best, v)
    return best


# --- post-session analysis ---------------------------------------------------------------------------


def precedence_early(summary: dict[str, Any], codes: Sequence[int] | None, t_min: Sequence[float] | None) -> list[str]:
    """Precedence violations from session_monitor's per-WP times: a robot-constraint WP whose robot goal was
    done before the human had worked T_min there, or a human-constraint WP the human started before the
    robot's goal was done."""
    early = []
    for rec in summary.get("workpieces", []):
        j, done, start = rec["wp"], rec["robot_done_s"], rec["human_start_s"]
        if not codes or j >= len(codes):
            continue
        if codes[j] == ROBOT and done is not None:
            if start is None or (t_min and done < start + t_min[j] - 1e-6):
                early.append(f"WP {j} robot goal at {done:.1f} s, human started {start} s, "
                             f"T_min {t_min[j] if t_min else '?'} s")
        if codes[j] == HUMAN and start is not None and (done is None or start < done):
            early.append(f"WP {j} human started at {start:.1f} s before the robot goal ({done})")
    return early


_RESTART = re.compile(r"\[([A-Za-z0-9_]+)-\d+\] restarting process")


def respawns(launch_log: str) -> dict[str, int]:
    """How often roslaunch restarted each node, from its output ("[robot_goal-3] restarting process")."""
    counts: dict[str, int] = {}
    for m in _RESTART.finditer(launch_log):
        counts[m.group(1)] = counts.get(m.group(1), 0) + 1
    return counts


_SUPPRESSED = re.compile(r" \[\d+ more '.*' line\(s\) suppressed in the last [\d.]+ s\]$")


def log_class(node: str, text: str) -> str:
    """A rosout line's fault class as node_utils.report forms it: the "node: " prefix and the suppressed-count
    suffix removed, numbers as '#'."""
    body = text[len(node) + 2:] if text.startswith(node + ": ") else text
    return fault_class(_SUPPRESSED.sub("", body))


def log_volume(lines: Iterable[tuple[float, str, str]], window: tuple[float, float], period_s: float) -> dict[str, Any]:
    """Rosout lines (wall s, node, text) in the fault's wall window (plus one period for the line that
    carries the suppressed count), per node and fault class; ``bound`` = lines one throttle period
    allows in that window (floor(span / period) + 1) plus the one summary line."""
    a, b = window[0], window[1] + period_s
    per: dict[tuple[str, str], int] = {}
    for wall, node, text in lines:
        if a <= wall <= b:
            key = (node, log_class(node, text))
            per[key] = per.get(key, 0) + 1
    bound = math.floor((b - a) / period_s) + 1 + 1
    worst = max(per.items(), key=lambda kv: kv[1], default=(("", ""), 0))
    per_node: dict[str, int] = {}
    for (node, _), n in per.items():
        per_node[node] = per_node.get(node, 0) + n
    return {"bound": bound, "max_per_class": worst[1], "worst": list(worst[0]), "lines": sum(per.values()),
            "per_node": per_node, "ok": worst[1] <= bound}


@dataclass
class Verdict:
    """One session's row."""

    fault: str
    seed: int
    completed: bool
    total_s: float | None
    violations: int
    max_speed_fault: float | None      # m/s, executed EE speed while the fault held
    max_speed_stale: float | None      # m/s, executed EE speed while any tool input was stale (after the grace)
    log_lines: int
    log_max_per_class: int
    log_bound: int
    crash_loop: list[str]
    reason: str
    ok: bool
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


STILL_MPS = 0.001   # ISO/TS 15066 "still" here: at most 1 mm/s


def verdict(fault: Fault, seed: int, session: dict[str, Any], *, crash_loop_n: int = 3, grace_s: float = 0.5,
            still_mps: float = STILL_MPS) -> Verdict:
    """The verdict of one session from the runner's result: ``summary`` (session_monitor's JSON or None),
    ``inject`` (the injector's JSON), ``launch_log`` (roslaunch's output) or ``respawns`` (counted from it), ``error``.

    The robot must be still (<= ``still_mps``) while any tool input is stale, after ``grace_s`` of each stale
    period (the safety node's timeout is already in the period's start; the grace is the arm's stopping
    time, 0.2 m/s at 0.64 m/s^2 = 0.31 s). A crash loop: a node restarted more than ``crash_loop_n`` times
    beyond the kills the fault made. The session must complete, unless it cannot (``reason``)."""
    s, inj = session.get("summary") or {}, session.get("inject") or {}
    notes: list[str] = list(inj.get("notes", []))
    def pairs(key: str) -> list[tuple[float, float]]:
        return [(float(a), float(b)) for a, b in inj.get(key, [])]

    speeds = pairs("speeds")
    v_fault = max_in(speeds, pairs("held"))
    stale = [(float(w[0]), float(w[1]), str(w[2]) if len(w) > 2 else "?") for w in inj.get("stale", [])]
    v_stale = max_in(speeds, [(a, b) for a, b, _ in stale], grace_s)
    if v_stale is not None and v_stale > still_mps:
        for a, b, topic in stale:
            v = max_in(speeds, [(a, b)], grace_s)
            if v is not None and v > still_mps:
                notes.append(f"{topic} stale {a:.2f}-{b:.2f} s: robot at {v * 1000:.1f} mm/s")
    early = precedence_early(s, inj.get("constraints"), inj.get("t_min"))
    violations = int(inj.get("violations", 0)) + len(early)
    notes += early
    kills = {fault.target: 1} if fault.kind == "kill" else {}
    restarts = session.get("respawns") or respawns(session.get("launch_log", ""))
    loops = [f"{n} x{c}" for n, c in restarts.items() if c - kills.get(n, 0) > crash_loop_n]
    wall = inj.get("held_wall", (0.0, 0.0))
    logs = log_volume([(float(w), str(n), str(m)) for w, n, m in inj.get("rosout", [])], (float(wall[0]), float(wall[1])),
                      float(inj.get("log_period_s", 5.0)))
    completed = bool(s.get("complete"))
    reason = ""
    if not completed:
        timed_out = f"not complete when session_monitor's timeout ended it ({s['total_s']:.1f} s after ready)" if s.get("total_s") else ""
        stalled = (f"WP {', '.join(map(str, inj['stalled']))} stalled (Algorithm I: a robot constraint the human left "
                   "before T_min counted is never freed)") if inj.get("stalled") else ""
        reason = (session.get("error") or inj.get("reason") or "; ".join(x for x in (stalled, timed_out) if x)
                  or "did not complete (no reason known)")
    still_ok = v_stale is None or v_stale <= still_mps
    if v_stale is not None and not still_ok:
        notes.append(f"robot moved {v_stale * 1000:.1f} mm/s with a stale input")
    if not logs["ok"]:
        notes.append(f"log volume: {logs['max_per_class']} lines of {logs['worst']} > {logs['bound']}")
    ok = violations == 0 and not loops and still_ok and logs["ok"] and (completed or bool(inj.get("cannot_complete")))
    return Verdict(fault.name, seed, completed, s.get("total_s") if completed else None, violations, v_fault, v_stale,
                   logs["lines"], logs["max_per_class"], logs["bound"], loops, str(reason), ok, notes)


def _mm(v: float | None) -> str:
    return "-" if v is None else f"{v * 1000:.1f}"


def table(verdicts: Sequence[Verdict]) -> str:
    """The markdown table, one row per fault (its sessions pooled: seeds)."""
    head = ("| fault | sessions | completed | session s | violations | max EE mm/s while held | "
            "max EE mm/s while an input was stale | rosout lines (max per node+class / bound) | crash loops | verdict | notes |")
    rows = [head, "|" + "---|" * 11]
    by: dict[str, list[Verdict]] = {}
    for v in verdicts:
        by.setdefault(v.fault, []).append(v)
    for name, vs in by.items():
        done = [v for v in vs if v.completed]
        total = f"{sum(v.total_s or 0.0 for v in done) / len(done):.1f}" if done else "-"
        held = max((v.max_speed_fault for v in vs if v.max_speed_fault is not None), default=None)
        stale = max((v.max_speed_stale for v in vs if v.max_speed_stale is not None), default=None)
        lines = max(v.log_lines for v in vs)
        per = max(v.log_max_per_class for v in vs)
        bound = min(v.log_bound for v in vs)
        loops = ", ".join(sorted({x for v in vs for x in v.crash_loop})) or "none"
        ok = "ok" if all(v.ok for v in vs) else "FAIL"
        notes = "; ".join(dict.fromkeys([v.reason for v in vs if v.reason] + [n for v in vs for n in v.notes])) or "-"
        rows.append(f"| {name} | {len(vs)} | {len(done)}/{len(vs)} | {total} | {sum(v.violations for v in vs)} | {_mm(held)} "
                    f"| {_mm(stale)} | {lines} ({per} / {bound}) | {loops} | {ok} | {notes.replace('|', '/')} |")
    return "\n".join(rows)


# --- kill plans: several SIGKILLs at planned times, a watcher node records what followed -------------------

# Each plan: NODE@T[,NODE@T...], T = s of sim time after the first /clock.
DEFAULT_PLANS = [
    "perception@10",
    "robot_goal@10",
    "human_goal_prediction@10",
    "robot_twist@10",
    "perception@10,robot_twist@20",
    "perception@15,robot_goal@25,human_goal_prediction@35,robot_twist@45",
]
# The nodes a plan may kill (the tool's nodes and perception): respawned by roslaunch (respawn="true").
PLAN_NODES = ("perception", "robot_goal", "human_goal_prediction", "robot_twist", "robot_stop")
TIMER_BEFORE_S = 1.0      # s sim, a kill's "before" timers: the last sample within this before it
TIMER_MIN_S = 0.5         # s, a robot-constraint timer lower than this before a kill had not started: not compared


def parse_plan(text: str) -> list[tuple[str, float]]:
    """A kill plan, ``NODE@T,NODE@T...``, as (node, T) sorted by T; ValueError naming the bad item."""
    kills = []
    for item in text.split(","):
        node, _, t = item.strip().partition("@")
        try:
            at = float(t)
        except ValueError:
            at = math.nan
        if node not in PLAN_NODES or not math.isfinite(at) or at < 0:
            raise ValueError(f"bad kill {item!r}: NODE@T (T >= 0 s) with NODE one of {', '.join(PLAN_NODES)}")
        kills.append((node, at))
    return sorted(kills, key=lambda k: k[1])


def plan_row(session: dict[str, Any], cfg: CampaignConfig | None = None) -> dict[str, Any]:
    """One kill-plan session's row from the runner's result (``summary``, ``watch``: the watcher's JSON,
    ``error``): completed, total, violations, early goals, respawn times, notes. A robot-constraint timer
    that fell across a kill (until 1 s after the node is back) by more than ``timer_restart_drop_s`` was
    restarted by the crash; "kept" = it went on, less the time it was held (node down, warm-up, save lag)."""
    cfg = cfg or CampaignConfig(stale_timeouts_s={})
    s, w = session.get("summary") or {}, session.get("watch") or {}
    early = precedence_early(s, w.get("constraints"), w.get("t_min"))
    notes = [f"kill {k['node']}: {k['error']}" for k in w.get("kills", []) if k["error"]]
    t0 = w.get("t0") or 0.0
    goals = w.get("goals", [])
    for k in w.get("kills", []):
        before = [g for g in goals if k["t"] - TIMER_BEFORE_S <= g[0] < k["t"]]
        if not before:
            continue
        timers0, codes0 = before[-1][1], before[-1][2]
        back = k["t"] + (k["respawn_s"] if k["respawn_s"] is not None else cfg.respawn_assumed_s) + 1.0
        for j, (tm, c) in enumerate(zip(timers0, codes0, strict=False)):
            if c != ROBOT or tm < TIMER_MIN_S:
                continue
            later = [g for g in goals if k["t"] < g[0] < back and g[2][j] == ROBOT]
            low = min((g[1][j] for g in later), default=tm)
            what = "restarted" if low < tm - cfg.timer_restart_drop_s else "kept"
            notes.append(f"{k['node']}@{k['planned']:g}: WP {j} timer {what} ({tm:.1f} -> {low:.1f} s)")
    for st in w.get("stalled", []):
        notes.append(f"WP {st['wp']} stalled at {st['t'] - t0:.1f} s")
    return {
        "completed": bool(s.get("complete")),
        "total_s": s.get("total_s"),
        "violations": int(w.get("violations", 0)),
        "early": early,
        "respawn": [(k["node"], k["respawn_s"]) for k in w.get("kills", [])],
        "notes": notes,
        "error": session.get("error", ""),
    }


def plan_ok(row: dict[str, Any]) -> bool:
    """A kill-plan session passes: complete, no violation, no early goal, every killed node back."""
    return bool(row["completed"]) and not row["violations"] and not row["early"] and all(t is not None for _, t in row["respawn"])


def plan_table(rows: Sequence[tuple[str, int, dict[str, Any]]]) -> str:
    """The markdown table of kill-plan sessions, (plan, seed, row) each."""
    out = ["| plan | seed | completed | session s | violations | respawn s | notes |", "|---|---|---|---|---|---|---|"]
    for plan, seed, a in rows:
        respawn = ", ".join(f"{n} {'-' if t is None else f'{t:.1f}'}" for n, t in a["respawn"])
        total = f"{a['total_s']:.1f}" if a["completed"] else "-"
        notes = "; ".join(a["notes"] + a["early"] + ([a["error"]] if a["error"] else [])) or "-"
        out.append(f"| `{plan}` | {seed} | {'yes' if a['completed'] else 'NO'} | {total} | {a['violations']} "
                   f"| {respawn} | {notes} |")
    return "\n".join(out)
