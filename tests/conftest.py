"""Suite-wide settings: the Hypothesis profiles (scripts/test.sh uses 'ci', scripts/test_properties 'long'),
the order tests are handed to pytest-xdist's workers in, the `solo` marker (a test that runs with no
other test alongside), and the watchdogs that keep a hung test from hanging the run."""

from __future__ import annotations

import faulthandler
import fcntl
import json
import os
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings

# Derandomised: the same examples on every machine and run (a property that fails, fails again);
# no example database, so that a run does not depend on what an earlier run found.
# No deadline: scripts/test.sh runs two workers on two cores, and a per-example time limit is a timed
# test (speed targets live in the benchmarks, never in a test).
settings.register_profile("ci", derandomize=True, database=None, print_blob=True, deadline=None)
# The long run: new random examples every time (the seed is printed on a failure), no deadline, the
# budgets of tests/property_budget.py multiplied; not in CI.
settings.register_profile("long", derandomize=False, database=None, print_blob=True, deadline=None)


# The test modules, longest first (their total time in a two-worker run, 2026-12-17: the study and station
# sessions 3-6 min each, the equivalence, bag, human-node and graph tests ~2-3, the rest under 1.5; the unit
# modules with sessions, renders or scripts in them 15-45 s). A scheduling hint only: a module not listed
# runs after the listed ones of its kind, and an error here costs time, not correctness.
LONGEST_FIRST = ("test_study_modes", "test_station", "test_multihost_failsafe", "test_multihost", "test_hardware_launch",
                 "test_tool_core_equivalence", "test_bags", "test_human_nodes",
                 "test_tool_graph", "test_perception_node", "test_fault_campaign", "test_calibration_live",
                 "test_safety_node", "test_tracker_calibration_live", "test_wp_move", "test_bags_damaged")
UNIT_LONGEST_FIRST = ("test_bags", "test_bags_damaged", "test_station_calibration", "test_detector",
                      "test_scripts_bad_input", "test_scene_detection",
                      "test_station_lockstep", "test_intrinsics_sources", "test_raster", "test_study",
                      "test_synth_edges", "test_participant", "test_prediction")


def _is_live(item: pytest.Item) -> bool:
    """A test that starts a ROS graph (the integration tests, except those marked `offline`)."""
    return "integration" in item.path.parts and item.get_closest_marker("offline") is None


def _is_solo(item: pytest.Item) -> bool:
    return item.get_closest_marker("solo") is not None


def _run_order(item: pytest.Item) -> int:
    order = LONGEST_FIRST if _is_live(item) else UNIT_LONGEST_FIRST
    module = item.path.stem
    return order.index(module) if module in order else len(order)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The order of the run: the live tests, longest modules first; then the `solo` ones, each followed by
    its share of the unit tests (longest modules first); then any unit tests left.

    scripts/test.sh hands tests to two pytest-xdist workers, each to whichever is free (--dist loadgroup;
    the whole station sessions form one group that one worker runs in turn). The long live sessions start
    early. A solo test runs with no other live test alongside (see `_solo_or_shared`), so the other worker
    would wait; with unit tests queued behind it, that worker runs those meanwhile. Every worker collects
    the same order, as the scheduler requires (the sorts are stable, the split is by count).
    """
    live = sorted((i for i in items if _is_live(i) and not _is_solo(i)), key=_run_order)
    solo = [i for i in items if _is_live(i) and _is_solo(i)]
    unit = sorted((i for i in items if not _is_live(i)), key=_run_order)
    ordered = list(live)
    share = len(unit) // (len(solo) + 1)
    for k, test in enumerate(solo):
        ordered += [test, *unit[k * share:(k + 1) * share]]
    ordered += unit[len(solo) * share:]
    assert len(ordered) == len(items)
    items[:] = ordered


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log: object) -> object | None:
    """pytest-xdist's loadgroup scheduler, with a crashed worker's work handed back correctly (below)."""
    if config.getoption("dist", default=None) != "loadgroup":
        return None
    from xdist.scheduler import LoadGroupScheduling

    class CrashSafeLoadGroupScheduling(LoadGroupScheduling):  # type: ignore[misc]
        """When a worker dies, xdist 3.8's loadscope/loadgroup scheduler puts every work unit the worker was ever
        given back in the queue, those it had finished too. Handed out again, a finished unit sends the worker no
        test, so no report comes back to ask for more work, while the queue is never empty: the run waits for
        ever (CI stop 26 hung this way after a worker crash; 40 one-test units with an abort in one reproduce
        it). Here only the unfinished tests go back, less the crashed one: it is reported failed and not rerun,
        as xdist's plain load scheduler does.

        And when two workers die close together, xdist's `schedule()` (called as one replacement finishes
        collecting) hands work to the other replacement too, which has not finished collecting yet: a KeyError
        that ends the run (seen once in tests/unit/test_suite_watchdogs.py). Here a worker still collecting is
        skipped; its own `schedule()` call gives it work when it is done."""

        def _reschedule(self, node: object) -> None:
            if node in self.registered_collections:
                super()._reschedule(node)

        def remove_node(self, node: object) -> str | None:
            workload = self.assigned_work.pop(node)
            unfinished = [(scope, nodeid) for scope, unit in workload.items()
                          for nodeid, done in unit.items() if not done]
            if not unfinished:
                return None
            crash_scope, crashitem = unfinished[0]  # a worker runs its tests in the order it was sent them
            workload[crash_scope][crashitem] = True
            for scope, unit in workload.items():
                if not all(unit.values()):
                    self.workqueue[scope] = unit
            for other in self.assigned_work:
                self._reschedule(other)
            return crashitem

    return CrashSafeLoadGroupScheduling(config, log)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "solo: a live test that asserts wall-clock timing (a real-time graph, a driver's clock): under "
        "pytest-xdist no other live test runs while it does")
    config.addinivalue_line(
        "markers", "offline: an integration test that starts no ROS graph (bags read in-process, rosbag's CLI): "
        "scheduled and locked like a unit test, so it can run beside a solo test")


@pytest.fixture(autouse=True)
def _solo_or_shared(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """A readers-writer lock across the xdist workers: `solo` tests take it exclusively, the other live tests
    shared; unit tests (one process, no master) do not take it.

    Two live tests side by side on two cores are each slower but still right when their clocks wait for
    their work (sim time, the clock gate); a test that asserts real-time behaviour or timing within a cycle
    (twist gaps, rosbag play's clock, a graph paced to real time, the equivalence driver's fixed-rate clock) is
    not, so no other live test runs with it, and at most one core
    is taken by a unit test. A gate lock taken before either gives the solo test precedence: a waiting solo
    test is not starved by the other worker's stream of shared ones. Without xdist (HRC_TEST_WORKERS=0)
    there is nothing to wait for.
    """
    if "PYTEST_XDIST_WORKER" not in os.environ or not _is_live(request.node):
        yield
        return
    shared_dir = Path(tmp_path_factory.getbasetemp()).parent  # one per run, common to its workers
    solo = _is_solo(request.node)
    with open(shared_dir / "solo.gate", "a") as gate, open(shared_dir / "solo.lock", "a") as lock:
        fcntl.flock(gate, fcntl.LOCK_EX)
        try:
            fcntl.flock(lock, fcntl.LOCK_EX if solo else fcntl.LOCK_SH)
        finally:
            fcntl.flock(gate, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


# How much longer than its pytest-timeout limit a test may run before the hard watchdog ends its process
# (HRC_TEST_HARD_TIMEOUT_MARGIN_S: tests/unit/test_suite_watchdogs.py sets it short).
HARD_TIMEOUT_MARGIN_S = float(os.environ.get("HRC_TEST_HARD_TIMEOUT_MARGIN_S", "120"))


def _stderr_fd(config: pytest.Config) -> int:
    """The terminal's stderr, not the capture file: the descriptor pytest's faulthandler plugin writes to (a crashed
    process's captured output is lost with it)."""
    try:
        from _pytest.faulthandler import fault_handler_stderr_fd_key
        return config.stash[fault_handler_stderr_fd_key]
    except (ImportError, KeyError):
        return sys.__stderr__.fileno() if sys.__stderr__ is not None else 2


def _timeout_s(item: pytest.Item) -> float:
    """The test's pytest-timeout limit (its marker, else --timeout), 0 for none."""
    marker = item.get_closest_marker("timeout")
    if marker is not None and marker.args:
        return float(marker.args[0])
    value = item.config.getoption("timeout", default=None)
    return float(value) if value else 0.0


@pytest.hookimpl(trylast=True)
def pytest_sessionstart(session: pytest.Session) -> None:
    """A process told to stop (scripts/test.sh's whole-run limit sends SIGTERM) first prints where every thread
    is, so that a hung run says where it hung."""
    faulthandler.register(signal.SIGTERM, file=_stderr_fd(session.config), all_threads=True, chain=True)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
    """The hard watchdog, and the timeline.

    pytest-timeout's signal method raises in the test's main thread, which works only while Python code runs
    there; a test stuck in C code (a wait on a lock, a native library) would hold its worker, and the whole run,
    for ever. So each test also arms faulthandler's watchdog thread at its limit plus HARD_TIMEOUT_MARGIN_S: it
    prints every thread's stack and ends the process, which pytest-xdist reports as a crashed test and replaces.

    With HRC_TEST_TIMELINE=FILE: one JSON line per test (worker, node id, wall start and end, s since the epoch),
    appended by every worker, to see how a two-worker run spent its time (who waited for a solo test)."""
    limit = _timeout_s(item)
    if limit > 0:
        faulthandler.dump_traceback_later(limit + HARD_TIMEOUT_MARGIN_S, exit=True, file=_stderr_fd(item.config))
    path = os.environ.get("HRC_TEST_TIMELINE")
    start = time.time()
    try:
        return (yield)
    finally:
        if limit > 0:
            faulthandler.cancel_dump_traceback_later()
        if path:
            line = json.dumps({"worker": os.environ.get("PYTEST_XDIST_WORKER", "main"), "test": item.nodeid,
                               "start": start, "end": time.time()})
            with open(path, "a") as out:
                out.write(line + "\n")
