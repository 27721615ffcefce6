"""Bounded log volume under floods of bad input: at most one line per fault class and period.

A node reports each fault with a class (by default the message with every number replaced by '#', cut
at 120 characters: "ignoring human/hand_pose: expected # values, got #"); the
first line of a class is let through, then nothing of that class for ``period_s``, and the next line
that gets through carries the count of what was suppressed meanwhile. Unlike a rule that only
suppresses a message identical to the previous one from the same call site, alternating faults (NaN,
wrong length, NaN, ...) are each throttled, and values that change with every message (a count, a
stamp) do not make a new class. At most ``max_classes`` classes are kept; any further one shares the
class "other", so the volume stays bounded whatever the input. ROS-free, explicit ``now`` (a monotonic
wall clock in the nodes, so a sim clock jumping back cannot unthrottle it).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf", re.IGNORECASE)
OTHER = "other"


def fault_class(message: str) -> str:
    """The default class of a message: the message with every number as '#', cut at 120 characters."""
    return _NUMBER.sub("#", message.strip())[:120]


@dataclass
class LogThrottle:
    period_s: float = 5.0
    max_classes: int = 64
    _last: dict[str, float] = field(default_factory=dict)
    _suppressed: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.period_s, bool) or not (isinstance(self.period_s, int | float) and math.isfinite(self.period_s)
                                                   and self.period_s > 0):
            raise ValueError(f"period_s must be a positive number, got {self.period_s!r}")

    def admit(self, key: str, now: float) -> int | None:
        """None if a line of class ``key`` at ``now`` (s) is to be suppressed; else the number of lines of
        that class suppressed since the last one let through (0 the first time)."""
        if key not in self._last and len(self._last) >= self.max_classes:
            key = OTHER
        last = self._last.get(key)
        if last is not None and 0.0 <= now - last < self.period_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return None
        self._last[key] = now
        return self._suppressed.pop(key, 0)

    def suppressed(self, key: str) -> int:
        """Lines of class ``key`` suppressed and not yet reported."""
        return self._suppressed.get(key, 0)

    def format(self, message: str, key: str, now: float) -> str | None:
        """The line to log for ``message`` (with the suppressed count appended), or None to log nothing."""
        if key not in self._last and len(self._last) >= self.max_classes:
            key = OTHER
        n = self.admit(key, now)
        if n is None:
            return None
        return message if n == 0 else f"{message} [{n} more '{key}' line(s) suppressed in the last {self.period_s:g} s]"
