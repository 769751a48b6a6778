"""Failsafe messages repeated while a failsafe is active.

ArduSub repeats a failsafe's warning for as long as the failsafe holds ("Leak Detected" every
20 s, the GCS failsafe every 30 s): an operator who connects late, or whose link dropped the
first STATUSTEXT, still learns why the vehicle is surfacing. `RepeatPolicy` keeps, per active
failsafe, when its message last went out, and says which are due again. Pure: vehicle time in.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Generic, TypeVar

Key = TypeVar("Key", bound=Hashable)


class RepeatPolicy(Generic[Key]):
    """When each active failsafe's message is due again."""

    def __init__(self) -> None:
        self._sent_s: dict[Key, float] = {}

    def sent(self, key: Key, t_s: float) -> None:
        """The failsafe `key` triggered, and its message went out at `t_s` (s)."""
        self._sent_s[key] = t_s

    def cleared(self, key: Key) -> None:
        """The failsafe `key` cleared: no more repeats."""
        self._sent_s.pop(key, None)

    def due(self, t_s: float, period_s: float) -> list[Key]:
        """The failsafes whose message is due again at `t_s`, each marked as sent now.

        Args:
            t_s: vehicle time, s.
            period_s: the repeat period, s; 0 turns repeats off.

        Returns:
            The keys due, in the order they triggered.
        """
        if period_s <= 0.0:
            return []
        due = [key for key, sent_s in self._sent_s.items() if t_s - sent_s >= period_s - 1e-9]
        for key in due:
            self._sent_s[key] = t_s
        return due

    def next_due_s(self, period_s: float) -> float | None:
        """Vehicle time of the next repeat, s, or None when nothing repeats."""
        if period_s <= 0.0 or not self._sent_s:
            return None
        return min(self._sent_s.values()) + period_s
