"""A one-entry memo for pure functions of one float array (the same input bytes give the same output).

A control step asks the same question several times (the EE matrix's quaternion for the controller's
input, the photo task and the session log; the arm's link segments for the safety monitor and its
figures): remembering the last answer makes the repeats free and keeps their result bit-identical.
The key is the input's shape and bytes (as float64), so any change of input, even -0.0 for 0.0, is a miss;
the output is copied on the way out, so a caller that writes into its result cannot change the memo.
Thread-safe: the entry is one tuple, replaced by one assignment (rospy callbacks run in threads).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]   # as hrc_common.geometry's (which imports this module)


class LastCall:
    """``fn`` wrapped: calls ``fn`` only when the input differs from the previous call's."""

    def __init__(self, fn: Callable[[FloatArray], FloatArray]) -> None:
        self.fn = fn
        self._entry: tuple[tuple[int, ...], bytes, FloatArray] | None = None
        self.hits = 0
        self.misses = 0
        functools.update_wrapper(self, fn)

    def __call__(self, x: ArrayLike) -> FloatArray:
        a = np.asarray(x, dtype=float)
        key = a.tobytes()
        entry = self._entry
        if entry is not None and entry[0] == a.shape and entry[1] == key:
            self.hits += 1
            return entry[2].copy()
        out = np.asarray(self.fn(a), dtype=float)
        self.misses += 1
        self._entry = (a.shape, key, out.copy())
        return out

    def clear(self) -> None:
        self._entry = None
        self.hits = self.misses = 0
