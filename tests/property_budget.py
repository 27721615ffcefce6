"""Example budgets of the property tests: the derandomised 'ci' profile runs them as written; the long run
(scripts/test_properties: profile 'long', HRC_HYPOTHESIS_SCALE examples per written example) multiplies them."""

from __future__ import annotations

import os


def examples(n: int) -> int:
    """``n`` in the suite, ``n * HRC_HYPOTHESIS_SCALE`` in the long run."""
    return n * max(1, int(os.environ.get("HRC_HYPOTHESIS_SCALE", "1")))
