"""rospy helpers shared by the thin nodes: typed parameters, rate-limited log lines, freshness.

Log levels, for every node: ERROR (`report`) and WARN (`warn`) are for what a user must act on (a
rejected input, a config error, a crashed or starved node, a session that cannot complete); they reach
the terminal of ``scripts/run_demo.sh``. INFO (`note`, `expected`) is for state changes and for the
station's expected events (a tag hidden by the hand or the arm, a tracking dropout, an occluded or
stale WP, a replan): they go to the node's log and rosout only. Every helper is throttled per fault
class, so a condition that lasts does not flood rosout.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from typing import Any, TypeVar

import rosgraph
import rospy

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.log_throttle import LogThrottle, fault_class
from hrc_tool.ros import connection_watch

T = TypeVar("T")
ERROR_PERIOD_S = 5.0


# Renamed user-facing parameters: old name -> new name. The old name still works, with a warning.
# (rps read as revolutions per second; every angular rate is now *_radps.)
DEPRECATED_PARAMS: dict[str, str] = {
    "max_angular_rps": "max_angular_radps",
    "max_angular_accel_rps2": "max_angular_accel_radps2",
    "reject_angular_rps": "reject_angular_radps",
}


def init_node(name: str, **kwargs: Any) -> None:
    """``rospy.init_node`` and this project's connection watch (hrc_tool.ros.connection_watch: a subscription
    that lost rospy's registration race is connected again instead of waiting for ever)."""
    rospy.init_node(name, **kwargs)
    connection_watch.start()


def get_param_with_alias(ns: str, name: str, default: Any) -> Any:
    """Parameter ``ns + name``; if only its deprecated spelling is set, that one (with a warning)."""
    old = {new: old for old, new in DEPRECATED_PARAMS.items()}.get(name)
    if old is not None and not rospy.has_param(ns + name) and rospy.has_param(ns + old):
        rospy.logwarn(f"{rospy.get_name()}: parameter {ns}{old} is deprecated, use {ns}{name}")
        return rospy.get_param(ns + old)
    return rospy.get_param(ns + name, default)


def load_params(cls: type[T], ns: str = "~") -> T:
    """Build a core parameter dataclass from private ROS parameters (defaults = dataclass's)."""
    kwargs: dict[str, Any] = {}
    for field in dataclasses.fields(cls):  # type: ignore[arg-type]
        kwargs[field.name] = get_param_with_alias(ns, field.name, field.default)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        rospy.logfatal(f"{rospy.get_name()}: invalid parameter: {exc}")
        raise SystemExit(2) from exc


BASE_FRAME_DEFAULT = "robot_base"


@functools.cache
def base_frame() -> str:
    """The robot base frame (REP 103): ``~base_frame``, else the global ``/base_frame``, else robot_base.
    Read once per process (after ``rospy.init_node``), so that 100 Hz loops do not ask the master."""
    return str(rospy.get_param("~base_frame", rospy.get_param("/base_frame", BASE_FRAME_DEFAULT)))


def probability_threshold() -> float:
    """P^T, set once for robot_goal and robot_stop: the launch namespace's ``probability_threshold``
    (tool.yaml's top level). A node's own ``~probability_threshold`` (the old per-node spelling) still
    works, with a warning; an invalid value is fatal."""
    if rospy.has_param("~probability_threshold"):
        rospy.logwarn(f"{rospy.get_name()}: ~probability_threshold is deprecated: set probability_threshold once "
                      "for the tool (tool.yaml top level)")
        value = rospy.get_param("~probability_threshold")
    else:
        value = rospy.get_param("probability_threshold", validation.DEFAULT_PROBABILITY_THRESHOLD)
    try:
        return validation.probability_threshold(value)
    except InputError as exc:
        rospy.logfatal(f"{rospy.get_name()}: invalid parameter: {exc}")
        raise SystemExit(2) from exc


def param(name: str, default: Any, positive: bool = False) -> Any:
    value = rospy.get_param("~" + name, default)
    if positive and not (isinstance(value, int | float) and value > 0):
        rospy.logfatal(f"{rospy.get_name()}: parameter ~{name} must be > 0, got {value!r}")
        raise SystemExit(2)
    return value


# One throttle per process (= per node) and per level: at most one line per fault class and ERROR_PERIOD_S
# of wall time, with the count of what was suppressed (hrc_common.log_throttle).
_ERRORS = LogThrottle(ERROR_PERIOD_S)
_WARNINGS = LogThrottle(ERROR_PERIOD_S)
_NOTES = LogThrottle(ERROR_PERIOD_S)
_EXPECTED = LogThrottle(ERROR_PERIOD_S)


def report(message: str, fault: str | None = None) -> None:
    """A rosout error, at most one per fault class (``fault``, default: the text before the message's
    first ':') every ERROR_PERIOD_S seconds, carrying the count of the suppressed ones."""
    line = _ERRORS.format(message, fault or fault_class(message), time.monotonic())
    if line is not None:
        rospy.logerr(f"{rospy.get_name()}: {line}")


def parsed(topic: str, parse: Callable[..., T], *args: Any, then: str = "") -> T | None:
    """``parse(*args)``; on an InputError, None after a rate-limited "ignoring TOPIC: why[: then]" error."""
    try:
        return parse(*args)
    except InputError as exc:
        report(f"ignoring {topic}: {exc}" + (f": {then}" if then else ""))
        return None


def warn(message: str, fault: str | None = None) -> None:
    """A rosout warning, throttled as ``report``."""
    line = _WARNINGS.format(message, fault or fault_class(message), time.monotonic())
    if line is not None:
        rospy.logwarn(f"{rospy.get_name()}: {line}")


def note(message: str, fault: str | None = None) -> None:
    """A rosout info line for a state change (stop reason, zero-twist reason), throttled as ``report``: an
    input that flips the state at every message must not flood rosout (the state is on its topic anyway)."""
    line = _NOTES.format(message, fault or fault_class(message), time.monotonic())
    if line is not None:
        rospy.loginfo(f"{rospy.get_name()}: {line}")


def expected(message: str, fault: str | None = None) -> None:
    """A rosout info line for an expected event of the station (a tag hidden by the hand or the arm, a
    tracking dropout, an occluded or stale WP, a replan), throttled as ``report``: the node log keeps it,
    the terminal does not show it as a warning, since there is nothing for the user to do."""
    line = _EXPECTED.format(message, fault or fault_class(message), time.monotonic())
    if line is not None:
        rospy.loginfo(f"{rospy.get_name()}: {line}")


def publish(pub: rospy.Publisher, msg: Any) -> None:
    """Publish, except while rospy shuts down: it closes publishers in its shutdown hooks *before*
    ``is_shutdown()`` turns true, and a callback racing with that is not an error."""
    try:
        pub.publish(msg)
    except rospy.ROSException:
        if not rospy.core.is_shutdown_requested():
            raise


def guarded(callback: Callable[..., None]) -> Callable[..., None]:
    """A subscriber/timer callback that ends quietly when it races with shutdown."""

    def wrapped(*args: Any) -> None:
        try:
            callback(*args)
        except rospy.ROSException:
            if not rospy.core.is_shutdown_requested():
                raise

    return wrapped


def init_node_on_station_clock(name: str, poll_s: float = 0.2) -> Any:
    """``rospy.init_node(name)`` once the master is up and has ``/use_sim_time`` (station.launch sets it): a
    node started beside the launch, before it, then follows the simulator's ``/clock`` like the launch's own.
    Returns the ``rosgraph.Master`` proxy it polled, for the caller's own lookups."""
    while not rosgraph.is_master_online():
        time.sleep(poll_s)
    master = rosgraph.Master(f"/{name}")
    while True:
        try:
            if master.hasParam("/use_sim_time"):
                break
        except Exception:  # noqa: BLE001 - the master is still coming up
            pass
        time.sleep(poll_s)
    rospy.init_node(name, disable_signals=False)
    return master
