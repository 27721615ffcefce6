"""validation.probabilities: one reduction for the finiteness and sum checks, the same errors as before."""

import numpy as np
import pytest

from hrc_common import validation
from hrc_common.errors import InputError


@pytest.mark.parametrize(("values", "match"), [
    ([0.5, np.nan, 0.5], "contains NaN or infinite values"),
    ([0.5, np.inf, 0.5], "contains NaN or infinite values"),
    ([np.inf, -np.inf], "contains NaN or infinite values"),
    ([1e308, 1e308], r"sum to 1 \(sum inf\)"),          # finite values whose sum overflows
    ([], "expected a non-empty 1-D array"),
    ([[0.5, 0.5]], "expected a non-empty 1-D array"),
    ([1.2, -0.2], r"must be >= 0 and sum to 1 \(sum 1.0000\)"),
    ([0.5, 0.4], r"sum to 1 \(sum 0.9000\)"),
])
def test_bad_beliefs_are_refused_with_the_reason(values, match):
    with pytest.raises(InputError, match=match):
        validation.probabilities(values)


def test_size_mismatch_and_a_valid_belief():
    with pytest.raises(InputError, match="3 values for 4 workpieces"):
        validation.probabilities([0.2, 0.3, 0.5], 4)
    out = validation.probabilities([0.2, 0.3, 0.5], 3)
    assert out.dtype == float and out.tolist() == [0.2, 0.3, 0.5]
    assert validation.probabilities([0.0, 1.0 + 5e-4]).tolist() == [0.0, 1.0005]   # within the 1e-3 slack
