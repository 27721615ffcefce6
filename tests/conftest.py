"""Suite-wide settings: the Hypothesis profiles (scripts/test.sh uses 'ci', scripts/test_properties 'long')."""

from hypothesis import settings

# Derandomised: the same examples on every machine and run (a property that fails, fails again);
# no example database, so that a run does not depend on what an earlier run found.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
# The long run: new random examples every time (the seed is printed on a failure), no deadline, the
# budgets of tests/property_budget.py multiplied; not in CI.
settings.register_profile("long", derandomize=False, database=None, print_blob=True, deadline=None)
