"""Suite-wide settings: the Hypothesis profiles (scripts/test.sh uses 'ci', scripts/test_properties 'long'),
the order tests are handed to pytest-xdist's workers in, and the `solo` marker (a test that runs with no
other test alongside)."""

from __future__ import annotations

import fcntl
import os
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
LONGEST_FIRST = ("test_study_modes", "test_station", "test_tool_core_equivalence", "test_bags", "test_human_nodes",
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


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
    """With HRC_TEST_TIMELINE=FILE: one JSON line per test (worker, node id, wall start and end, s since the epoch),
    appended by every worker, to see how a two-worker run spent its time (who waited for a solo test)."""
    path = os.environ.get("HRC_TEST_TIMELINE")
    if not path:
        return (yield)
    import json
    import time
    start = time.time()
    try:
        return (yield)
    finally:
        line = json.dumps({"worker": os.environ.get("PYTEST_XDIST_WORKER", "main"), "test": item.nodeid,
                           "start": start, "end": time.time()})
        with open(path, "a") as out:
            out.write(line + "\n")
