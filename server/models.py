"""Database tables (SQLAlchemy 2 declarative, ``Mapped[...]``): sessions, trials, attempts, events, predictions,
rate limits.

A session owns its trials (one per level it will see, in order, created at the start); a trial owns its
attempts. Illegal placements and paradata are events. Times are stored as timezone-aware UTC.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    MetaData,
    String,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

# named constraints so Alembic migrations are stable across backends
NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class UTCDateTime(TypeDecorator[datetime]):
    """A datetime that always comes back timezone-aware in UTC (SQLite stores no zone)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime: vtlab stores UTC-aware times only")
        return value.astimezone(UTC)

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def utcnow() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING)


class SessionRow(Base):
    """One participant's run through one experiment."""

    __tablename__ = "sessions"
    __table_args__ = (UniqueConstraint("experiment_id", "recruiter", "recruiter_id", name="uq_sessions_recruiter"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    public_id: Mapped[str] = mapped_column(String(32), unique=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    experiment_id: Mapped[str] = mapped_column(String(64), index=True)
    experiment_version: Mapped[str] = mapped_column(String(64))
    experiment_hash: Mapped[str] = mapped_column(String(64))
    kind: Mapped[str] = mapped_column(String(8), default="live")
    status: Mapped[str] = mapped_column(String(16), default="active")
    phase: Mapped[str] = mapped_column(String(16), default="consent")
    recruiter: Mapped[str | None] = mapped_column(String(16))
    recruiter_id: Mapped[str | None] = mapped_column(String(200))
    params: Mapped[dict[str, Any]] = mapped_column(JSON)
    client: Mapped[dict[str, Any]] = mapped_column(JSON)
    seed: Mapped[int] = mapped_column(BigInteger)
    current_index: Mapped[int] = mapped_column(Integer, default=0)
    n_trials: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    # the participant's last request that changed something; idle past VTLAB_ABANDON_AFTER_MINUTES -> "abandoned"
    # (always set; nullable only so that migration 0003 could add it to SQLite tables in place)
    last_seen_at: Mapped[datetime | None] = mapped_column(UTCDateTime, default=utcnow)
    consent_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    completed_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    completion_code: Mapped[str | None] = mapped_column(String(100))

    trials: Mapped[list[TrialRow]] = relationship(
        back_populates="session", order_by="TrialRow.index", cascade="all, delete-orphan"
    )

    @property
    def last_seen(self) -> datetime:
        """The participant's last recorded activity (``last_seen_at``, which the server always sets)."""
        return self.last_seen_at or self.created_at


class TrialRow(Base):
    """One level in a session's sequence; index 0 is the practice level when there is one."""

    __tablename__ = "trials"
    __table_args__ = (UniqueConstraint("session_id", "index", name="uq_trials_session_index"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id"), index=True)
    index: Mapped[int] = mapped_column(Integer)
    level_id: Mapped[str] = mapped_column(String(64))
    level_hash: Mapped[str] = mapped_column(String(64))
    practice: Mapped[bool] = mapped_column(Boolean, default=False)
    trial_order: Mapped[int | None] = mapped_column(Integer)
    pair: Mapped[str | None] = mapped_column(String(64), index=True)
    time_limit_ms: Mapped[int] = mapped_column(Integer)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    deadline_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    solved_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    left_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    n_attempts: Mapped[int] = mapped_column(Integer, default=0)

    session: Mapped[SessionRow] = relationship(back_populates="trials")
    attempts: Mapped[list[AttemptRow]] = relationship(back_populates="trial", order_by="AttemptRow.attempt_num")


class AttemptRow(Base):
    """One legal placement and its authoritative outcome; enough to re-simulate it."""

    __tablename__ = "attempts"
    __table_args__ = (
        UniqueConstraint("session_id", "client_attempt_id", name="uq_attempts_client_id"),
        UniqueConstraint("trial_id", "attempt_num", name="uq_attempts_trial_num"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id"), index=True)
    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id"))
    attempt_num: Mapped[int] = mapped_column(Integer)
    client_attempt_id: Mapped[str] = mapped_column(String(64))
    tool: Mapped[str] = mapped_column(String(64))
    x: Mapped[float] = mapped_column(Float)
    y: Mapped[float] = mapped_column(Float)
    client_time_ms: Mapped[float] = mapped_column(Float)
    server_time: Mapped[datetime] = mapped_column(UTCDateTime)
    elapsed_ms: Mapped[int] = mapped_column(Integer)
    remaining_ms: Mapped[int] = mapped_column(Integer)
    outcome: Mapped[str] = mapped_column(String(16))
    success_time: Mapped[float | None] = mapped_column(Float)
    reward: Mapped[float | None] = mapped_column(Float)
    level_hash: Mapped[str] = mapped_column(String(64))
    engine_version: Mapped[str] = mapped_column(String(100))
    settings: Mapped[dict[str, Any]] = mapped_column(JSON)

    trial: Mapped[TrialRow] = relationship(back_populates="attempts")


class EventRow(Base):
    """Paradata and refused actions: focus, blur, visibility, resize, reset, reload, illegal placements…"""

    __tablename__ = "events"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id"), index=True)
    trial_index: Mapped[int | None] = mapped_column(Integer)
    type: Mapped[str] = mapped_column(String(32))
    client_time_ms: Mapped[float | None] = mapped_column(Float)
    level_time_ms: Mapped[float | None] = mapped_column(Float)
    server_time: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    data: Mapped[dict[str, Any]] = mapped_column(JSON)


class PredictionRow(Base):
    """A cached model prediction for one level version: pending, done (with its placements) or failed.

    ``params_hash`` fingerprints the model parameters the worker used, so a change of parameters is a miss.
    ``runner`` is the server process computing a pending row, which holds it until ``lease_until``: with several
    server processes on one database, the others answer "pending" meanwhile instead of computing it again.
    """

    __tablename__ = "predictions"
    __table_args__ = (
        UniqueConstraint("level_hash", "variant", "n", "params_hash", name="uq_predictions_key"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    job_id: Mapped[str] = mapped_column(String(32), unique=True)
    level_id: Mapped[str] = mapped_column(String(64))
    level_hash: Mapped[str] = mapped_column(String(64))
    variant: Mapped[str] = mapped_column(String(16))
    n: Mapped[int] = mapped_column(Integer)
    params_hash: Mapped[str] = mapped_column(String(64))
    seed: Mapped[int] = mapped_column(BigInteger)
    status: Mapped[str] = mapped_column(String(8), default="pending")
    placements: Mapped[list[dict[str, Any]] | None] = mapped_column(JSON)
    error: Mapped[str | None] = mapped_column(String(1000))
    seconds: Mapped[float | None] = mapped_column(Float)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    runner: Mapped[str | None] = mapped_column(String(32))
    lease_until: Mapped[datetime | None] = mapped_column(UTCDateTime)


class RateLimitRow(Base):
    """One token bucket of ``server.limits``: what is left of it, and when it was last refilled.

    Kept in the database so that every server process against it shares one limit per session and address.
    """

    __tablename__ = "rate_limits"

    key: Mapped[str] = mapped_column(String(200), primary_key=True)
    tokens: Mapped[float] = mapped_column(Float)
    refilled_at: Mapped[float] = mapped_column(Float)  # seconds since 1970 (UTC), the server clock's
