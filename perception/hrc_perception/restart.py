"""The WP poses a perception node last published, as plain data to store across a node restart
(ROS-free; the node keeps it on the ROS parameter server, which outlives a crashed node).

The record is keyed by the scene: its name and its WPs' names and tag ids in scene order. A record
of another scene, of other WPs, from a later time than now (a new session whose clock restarted) or
malformed is not used: ``parse_restart_state`` says why. ``RestartRecorder`` decides what is stored
and when; ``restore`` seeds an estimator with a stored record after a restart.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hrc_common.geometry import FloatArray
from hrc_perception.workpieces import WorkpieceEstimator

VERSION = 1
REFRESH_PERIOD_S = 1.0   # the stored last-seen times are refreshed at most this often, s


@dataclass(frozen=True)
class RestoredPose:
    name: str
    position_m: FloatArray       # (3,) WP centre in robot_base, m
    quat_xyzw: FloatArray        # (4,)
    last_seen_s: float           # time of the last accepted measurement before the restart, s (node clock)


def scene_key(scene_name: str, names: Sequence[str], tag_ids: Sequence[int]) -> dict[str, Any]:
    return {"scene": str(scene_name), "names": [str(n) for n in names], "tag_ids": [int(i) for i in tag_ids]}


def restart_state(key: dict[str, Any], positions_m: FloatArray, quats_xyzw: FloatArray,
                  last_seen_s: Sequence[float], stamp_s: float) -> dict[str, Any]:
    """The record (plain lists, floats and strings: storable on the parameter server) of the poses
    published at ``stamp_s``."""
    return {**key, "version": VERSION, "stamp_s": float(stamp_s),
            "positions_m": [[float(v) for v in p] for p in np.asarray(positions_m, dtype=float)],
            "quats_xyzw": [[float(v) for v in q] for q in np.asarray(quats_xyzw, dtype=float)],
            "last_seen_s": [float(t) for t in last_seen_s]}


def parse_restart_state(saved: object, key: dict[str, Any], now: float) -> tuple[list[RestoredPose] | None, str]:
    """(poses in scene order, "") if ``saved`` is a valid record of the scene ``key`` not later than
    ``now``; else (None, why not)."""
    if not isinstance(saved, dict):
        return None, f"not a restart record ({type(saved).__name__})"
    if saved.get("version") != VERSION:
        return None, f"record version {saved.get('version')!r}, expected {VERSION}"
    for field in ("scene", "names", "tag_ids"):
        if saved.get(field) != key[field]:
            return None, f"stored for {field} {saved.get(field)!r}, this scene has {key[field]!r}"
    n = len(key["names"])
    try:
        pos = np.asarray(saved["positions_m"], dtype=float)
        quat = np.asarray(saved["quats_xyzw"], dtype=float)
        seen = np.asarray(saved["last_seen_s"], dtype=float)
        stamp = float(saved["stamp_s"])
    except (KeyError, TypeError, ValueError) as exc:
        return None, f"malformed record: {exc!r}"
    if pos.shape != (n, 3) or quat.shape != (n, 4) or seen.shape != (n,):
        return None, f"malformed record: shapes {pos.shape}, {quat.shape}, {seen.shape} for {n} WPs"
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)) and np.all(np.isfinite(seen)) and math.isfinite(stamp)):
        return None, "malformed record: NaN or inf"
    norms = np.linalg.norm(quat, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        return None, f"malformed record: quaternion norms {norms.round(4).tolist()}"
    if stamp > now or np.any(seen > now):
        return None, f"stored at t = {stamp:.2f} s, later than now ({now:.2f} s): a new session"
    return [RestoredPose(str(name), pos[i].copy(), quat[i] / norms[i], float(seen[i]))
            for i, name in enumerate(key["names"])], ""


def restore(estimator: WorkpieceEstimator, saved: object, key: dict[str, Any], now: float) -> tuple[list[RestoredPose] | None, str]:
    """After a restart: seed ``estimator`` (with no estimate yet) with the poses of ``saved`` if it is a
    valid record of the scene ``key`` (``parse_restart_state``); their last-seen times are the stored
    ones, so a restored WP is stale as it would have been. Returns the poses (None and why not)."""
    poses, why = parse_restart_state(saved, key, now)
    if poses is not None:
        for i, r in enumerate(poses):
            estimator.restore(i, r.position_m, r.quat_xyzw, r.last_seen_s)
    return poses, why


class RestartRecorder:
    """What a perception node stores for a restart, and when.

    A record is made of every publication of the WP poses (``published``): the published poses, their
    stamp and the WPs' last-seen times (a WP never measured since its pose was restored or assumed: the
    publication's stamp). While nothing is published, the stored last-seen times are refreshed
    (``refresh``) at most every ``period_s`` and only when one changed, so that a restarted node's WP
    ages are right without a write to the parameter server at every image. The caller stores a record
    and then calls ``stored``; a record it could not store is made again at the next refresh."""

    def __init__(self, key: dict[str, Any], period_s: float = REFRESH_PERIOD_S) -> None:
        self.key = key
        self.period_s = float(period_s)
        self.published_stamp = -math.inf
        self.stored_value: tuple[float, tuple[float, ...]] | None = None   # (stamp, last-seen times) stored
        self.stored_at = -math.inf

    def _last_seen(self, estimator: WorkpieceEstimator, n: int) -> tuple[float, ...]:
        return tuple(self.published_stamp if t is None else t for t in (estimator.last_seen(i) for i in range(n)))

    def record(self, published: list[tuple[FloatArray, FloatArray]] | None,
               estimator: WorkpieceEstimator) -> dict[str, Any] | None:
        """The record of the poses last ``published`` (position, quaternion per WP; None: nothing yet)."""
        if published is None:
            return None
        seen = self._last_seen(estimator, len(published))
        return restart_state(self.key, np.array([p for p, _ in published]), np.array([q for _, q in published]),
                             seen, self.published_stamp)

    def published(self, stamp_s: float, published: list[tuple[FloatArray, FloatArray]] | None,
                  estimator: WorkpieceEstimator) -> dict[str, Any] | None:
        """The poses ``published`` were published, stamped ``stamp_s``: the record to store."""
        self.published_stamp = float(stamp_s)
        return self.record(published, estimator)

    def refresh(self, now: float, published: list[tuple[FloatArray, FloatArray]] | None,
                estimator: WorkpieceEstimator) -> dict[str, Any] | None:
        """The record to store at ``now`` if a last-seen time changed since the stored one and that one is
        ``period_s`` old (None otherwise, and before anything was stored)."""
        if self.stored_value is None or published is None or now - self.stored_at < self.period_s:
            return None
        if (self.published_stamp, self._last_seen(estimator, len(published))) == self.stored_value:
            return None
        return self.record(published, estimator)

    def stored(self, record: dict[str, Any], now: float) -> None:
        """``record`` was stored at ``now``."""
        self.stored_value = (float(record["stamp_s"]), tuple(float(t) for t in record["last_seen_s"]))
        self.stored_at = now
