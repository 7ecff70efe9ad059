"""Rate limits kept in the database, so that every server process against one database shares them.

A limit is a token bucket: ``burst`` tokens at most, refilled at ``rate`` per second; a request takes ``cost``
tokens (one placement, n events, n bytes) or is refused with how long to wait. Each bucket is one row of
``rate_limits``, keyed by the limit's name and whom it limits (a session or a client address), and is taken
with one atomic ``INSERT ... ON CONFLICT DO UPDATE ... WHERE enough RETURNING`` (one SQL text for both databases,
built once: every request takes a bucket or two, and building the statement anew each time cost more CPU than
running it): PostgreSQL serialises
concurrent takes of one row on its row lock, SQLite on its single writer, so two processes can never both
spend the last token. Taking happens in the caller's write transaction: if the request fails afterwards,
the rollback gives the tokens back (unless the caller commits the refusal on purpose). A placement's admission
commits its takes without waiting for the disk (``server.db.unflushed_transaction``): a take lost in a crash of
the database gives its tokens back, which no limit needs to prevent. Callers take a client
address's buckets before they lock the session's row, and its session's buckets after: one lock order, so
concurrent requests of one participant never deadlock on PostgreSQL.

    limiter = Limiter({"placements": Bucket(rate=2, burst=5)})
    limiter.enforce(db, now, [("placements", f"session:{sid}", 1)])   # ApiError 429 when over the limit
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, cast

from sqlalchemy import Connection, CursorResult, Table, delete, text
from sqlalchemy.orm import Session

from server.config import Settings
from server.errors import ApiError
from server.models import RateLimitRow

_TABLE = cast(Table, RateLimitRow.__table__)
STALE_S = 24 * 3600.0  # a bucket untouched this long is full again (if it refills in less), so its row can go

# what the row's bucket holds at :now: refilled at :rate since it was last refilled, at most :burst (a clock
# behind the row's, another process's, refills nothing)
_AVAILABLE = ("CASE WHEN r.tokens + CASE WHEN r.refilled_at < :now THEN :now - r.refilled_at ELSE 0.0 END * :rate"
              " > :burst THEN :burst"
              " ELSE r.tokens + CASE WHEN r.refilled_at < :now THEN :now - r.refilled_at ELSE 0.0 END * :rate END")
_TAKE = text(
    "INSERT INTO rate_limits AS r (key, tokens, refilled_at) VALUES (:key, :burst - :cost, :now)"
    f" ON CONFLICT (key) DO UPDATE SET tokens = {_AVAILABLE} - :cost,"
    " refilled_at = CASE WHEN r.refilled_at < :now THEN :now ELSE r.refilled_at END"
    f" WHERE {_AVAILABLE} >= :cost RETURNING tokens"
)
_LEFT = text(f"SELECT {_AVAILABLE} FROM rate_limits AS r WHERE r.key = :key")


@dataclass(frozen=True)
class Bucket:
    """``rate`` tokens per second sustained, ``burst`` at once."""

    rate: float
    burst: float


class Limiter:
    """Named buckets, applied per key (``session:<id>``, ``address:<ip>``) in the database."""

    def __init__(self, buckets: dict[str, Bucket]):
        for name, b in buckets.items():
            if b.rate <= 0 or b.burst < 1:
                raise ValueError(f"limit {name!r}: rate must be > 0 and burst >= 1, got {b}")
        self.buckets = dict(buckets)

    def take(self, db: Session | Connection, name: str, key: str, now: float, cost: float = 1.0) -> float:
        """Take ``cost`` tokens from bucket ``name`` of ``key``: 0 if taken, else the seconds until they are there.

        A cost over the burst can never be taken: it answers the time a full bucket would need (the caller
        refuses the request, it does not wait).
        """
        b = self.buckets[name]
        row_key = f"{name}:{key}"[:200]
        if cost > b.burst:
            return (cost - b.burst) / b.rate
        params = {"key": row_key, "now": float(now), "cost": float(cost), "rate": float(b.rate),
                  "burst": float(b.burst)}
        if db.execute(_TAKE, params).first() is not None:
            return 0.0
        left = db.execute(_LEFT, params).scalar_one()
        return max(0.0, (cost - float(left)) / b.rate)

    def enforce(self, db: Session | Connection, now: float, takes: Iterable[tuple[str, str, float]]) -> None:
        """Take every ``(bucket, key, cost)`` or raise 429 ``rate_limited`` (the transaction's rollback then
        returns what was already taken)."""
        for name, key, cost in takes:
            wait = self.take(db, name, key, now, cost)
            if wait > 0:
                who = key.split(":", 1)[0]
                raise ApiError(429, "rate_limited", f"too many requests ({name} per {who}): wait {wait:.1f} s",
                               {"retry_after_ms": int(wait * 1000) + 1, "limit": name, "per": who})

    def purge(self, db: Session, now: float) -> int:
        """Delete buckets untouched for a day (they are full again, the same as no row); returns how many."""
        result = cast(CursorResult[Any], db.execute(delete(_TABLE).where(_TABLE.c.refilled_at < now - STALE_S)))
        return result.rowcount or 0


def limiter_for(settings: Settings) -> Limiter:
    """The server's limits: per session, and ``address_factor`` times as much per client address."""
    f = settings.address_factor
    per_session = {
        "placements": Bucket(settings.placement_rate, settings.placement_burst),
        "events": Bucket(settings.events_rate, settings.events_burst),
        "event_bytes": Bucket(settings.event_bytes_rate, settings.event_bytes_burst),
    }
    per_address = {f"address_{name}": Bucket(b.rate * f, b.burst * f) for name, b in per_session.items()}
    sessions = {"address_sessions": Bucket(settings.sessions_per_address_rate, settings.sessions_per_address_burst)}
    return Limiter(per_session | per_address | sessions)


def placement_by_address(address: str) -> list[tuple[str, str, float]]:
    """What one placement request takes from its client address (taken first: unknown tokens cost too)."""
    return [("address_placements", f"address:{address}", 1)]


def placement_by_session(session_id: int) -> list[tuple[str, str, float]]:
    """What one placement request takes from its session (a replay of a used attempt id too)."""
    return [("placements", f"session:{session_id}", 1)]


def events_by_address(address: str, count: int, size: int) -> list[tuple[str, str, float]]:
    """What a batch of ``count`` events of ``size`` bytes takes from its client address (taken first)."""
    return [("address_events", f"address:{address}", count), ("address_event_bytes", f"address:{address}", size)]


def events_by_session(session_id: int, count: int, size: int) -> list[tuple[str, str, float]]:
    """What a batch of ``count`` events of ``size`` bytes takes from its session."""
    return [("events", f"session:{session_id}", count), ("event_bytes", f"session:{session_id}", size)]


def session_start(address: str) -> list[tuple[str, str, float]]:
    """What starting (or resuming by recruiter id) a session takes."""
    return [("address_sessions", f"address:{address}", 1)]
