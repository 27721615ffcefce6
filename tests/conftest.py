"""Suite-wide settings: the Hypothesis profiles (scripts/test.sh uses 'ci', scripts/test_properties 'long'),
and the order tests are handed to pytest-xdist's workers in."""

from __future__ import annotations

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


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Live (integration) tests first, each group in its collected order.

    They are the long ones (a roscore and real nodes, 10-140 s each): started first, the unit tests fill in
    around them and the run does not end on one long test with the other worker idle. Every xdist worker
    collects the same order, which the scheduler requires.
    """
    items.sort(key=lambda item: 0 if "integration" in item.path.parts else 1)
