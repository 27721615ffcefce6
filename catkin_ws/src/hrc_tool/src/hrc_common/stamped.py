"""The latest value of an input and when it arrived: the one freshness rule of every node and core."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass
class Stamped(Generic[T]):
    """The latest value of one input and when it arrived (s, the caller's clock)."""

    timeout_s: float | None
    value: T | None = None
    t_s: float | None = None

    def set(self, value: T, now: float) -> None:
        self.value, self.t_s = value, now

    def clear(self) -> None:
        self.value, self.t_s = None, None

    def problem(self, name: str, now: float) -> str:
        """'' if usable at ``now``, else why not (missing / stale)."""
        if self.value is None or self.t_s is None:
            return f"no {name} yet"
        if self.timeout_s is not None and now - self.t_s > self.timeout_s:
            return f"{name} stale ({now - self.t_s:.2f} s old > {self.timeout_s} s)"
        return ""
