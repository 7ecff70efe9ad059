"""What every request needs, built once per app: settings, experiment, database, simulator, clock, limiter,
prediction worker."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Protocol

from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from server.config import Settings
from server.experiment import Experiment
from server.predictions import Predictor
from server.simulator import Simulator


class Clock(Protocol):
    def now(self) -> datetime: ...


class SystemClock:
    """The server's clock, which alone decides deadlines."""

    def now(self) -> datetime:
        return datetime.now(UTC)


class RateLimiter:
    """A token bucket per session: ``rate`` placements per second sustained, ``burst`` at once."""

    def __init__(self, rate: float, burst: int):
        self.rate = rate
        self.burst = float(burst)
        self._buckets: dict[int, tuple[float, float]] = {}
        self._lock = threading.Lock()

    def take(self, key: int, now: float) -> float:
        """Take one token; return 0 if allowed, else the seconds until one is available."""
        with self._lock:
            tokens, last = self._buckets.get(key, (self.burst, now))
            tokens = min(self.burst, tokens + (now - last) * self.rate)
            if tokens >= 1.0:
                self._buckets[key] = (tokens - 1.0, now)
                return 0.0
            self._buckets[key] = (tokens, now)
            return (1.0 - tokens) / self.rate


@dataclass
class AppContext:
    settings: Settings
    experiment: Experiment
    engine: Engine
    write: sessionmaker[Session]
    read: sessionmaker[Session]
    check: sessionmaker[Session]  # one-statement checks (PostgreSQL: no transaction)
    simulator: Simulator
    admin_token: str
    clock: Clock = field(default_factory=SystemClock)
    limiter: RateLimiter = field(default_factory=lambda: RateLimiter(2.0, 5))
    predictor: Predictor = field(default_factory=Predictor)  # started on the first prediction request
