"""Response bodies of the dashboard's endpoints (``/api/admin/dashboard/...``): live sessions, the
placements and statistics per level, the balance of pair members."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from server.schemas import SessionSummary


class LiveSession(SessionSummary):
    """A session as the live monitor shows it: where it is now, how long it has left, when it last did
    anything (the latest of its own, its trials', attempts' and events' times)."""

    current_level_id: str | None
    current_level_title: str | None
    current_trial_order: int | None
    practice: bool | None
    current_attempts: int | None
    remaining_ms: int | None  # on the current level's server clock; None before it has started
    last_activity_at: str
    idle_ms: int


class LiveSessionsPage(BaseModel):
    total: int  # sessions matching the filters
    offset: int
    limit: int
    sessions: list[LiveSession]


class PlacementPoint(BaseModel):
    session_id: str
    attempt_num: int
    tool: str
    x: float
    y: float
    solved: bool
    first: bool  # the participant's first placement on this level


class ParticipantOnLevel(BaseModel):
    session_id: str
    trial_order: int | None
    attempts: int
    solved: bool
    attempts_to_solve: int | None
    solve_time_ms: float | None


class CurvePoint(BaseModel):
    k: int  # attempts
    solved: int  # participants who solved the level within k attempts
    share: float  # of the participants who started it


class LevelPicture(BaseModel):
    level_id: str
    level: dict[str, Any]
    tools: list[str]
    placements: list[PlacementPoint]
    participants: list[ParticipantOnLevel]
    curve: list[CurvePoint]


class LevelSummary(BaseModel):
    level_id: str
    practice: bool
    participants: int
    solved: int
    attempts: int
    median_solve_time_ms: float | None
    curve: list[CurvePoint]


class PairMember(BaseModel):
    level_id: str
    sessions: int  # live sessions, started or completed, that play this member (what assignment balances)
    completed: int


class PairBalance(BaseModel):
    pair: str
    members: list[PairMember]


class StudySummary(BaseModel):
    levels: list[LevelSummary]
    curve: list[CurvePoint]  # over every non-practice level
    solve_times_ms: list[float]
    attempts_per_participant: list[int]
    pairs: list[PairBalance]
