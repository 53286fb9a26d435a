"""Scene time: what animated systems read, separate from wall-clock time so it can pause."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SceneClock:
    """Seconds of scene time; ``advance`` does nothing while paused."""

    time: float = 0.0
    dt: float = 0.0
    paused: bool = False

    def advance(self, seconds: float) -> None:
        self.dt = 0.0 if self.paused else max(0.0, seconds)
        self.time += self.dt
