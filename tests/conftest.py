"""Suite-wide settings: the Hypothesis profile used by scripts/test.sh."""

from hypothesis import settings

# Derandomised: the same examples on every machine and run (a property that fails, fails again);
# no example database, so that a run does not depend on what an earlier run found.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
