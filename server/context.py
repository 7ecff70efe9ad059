"""What every request needs, built once per app: settings, experiment, database, simulator, limiter, clock,
prediction worker."""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Protocol

from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from server.config import Settings
from server.experiment import Experiment
from server.limits import Limiter
from server.predictions import Predictor
from server.simulator import Simulator


class Clock(Protocol):
    def now(self) -> datetime: ...


class SystemClock:
    """The server's clock, which alone decides deadlines."""

    def now(self) -> datetime:
        return datetime.now(UTC)


@dataclass
class AppContext:
    settings: Settings
    experiment: Experiment
    engine: Engine
    write: sessionmaker[Session]
    read: sessionmaker[Session]
    simulator: Simulator
    admin_token: str
    limiter: Limiter  # in the database: shared by every server process
    clock: Clock = field(default_factory=SystemClock)
    predictor: Predictor = field(default_factory=Predictor)  # started on the first prediction request

    @property
    def idle_limit(self) -> timedelta:
        """How long an active session may go without a participant's request before it is abandoned."""
        return timedelta(minutes=self.settings.abandon_after_minutes)
