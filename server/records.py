"""The exported record types: one per table (attempts, sessions, events).

Each model is the single source of its table's contract: its fields, in order, are the CSV header; their
descriptions are the data dictionary; ``*_record(...)`` builds it from the database rows. The first ten
attempt columns are the published Virtual Tools layout.
"""

from __future__ import annotations

import json
from typing import Any, get_args

from pydantic import BaseModel, Field

from server.models import AttemptRow, EventRow, SessionRow, TrialRow

FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r", "\uff1d", "\uff0b", "\uff0d", "\uff20", "'")
"""A text cell starting with one of these is written to CSV with a ``'`` in front (``server.export``)."""
NEUTRALISED = ("; in CSV a value starting with = + - @ tab, carriage return (or their full-width forms) or ' has "
               "one ' put in front so that spreadsheets do not run it as a formula (strip one leading ' to undo; "
               "the JSON export is exact)")


def _d(description: str) -> Any:
    return Field(description=description)


def _p(description: str) -> Any:
    """A column of text the participant's browser supplied: neutralised in CSV, as its description says."""
    return Field(description=description + NEUTRALISED)


class AttemptRecord(BaseModel):
    """One row per legal placement."""

    ID: str = _d("participant (session) id, as in the sessions table")
    Trial: str = _d("level id")
    AttemptNum: int = _d("attempt number within the level, from 0")
    Tool: str = _d("tool placed")
    PosX: float = _d("x of the click, world coordinates (0..600, left to right)")
    PosY: float = _d("y of the click, world coordinates (0..600, bottom to top)")
    Time: float = _d("ms since the level started, by the participant's clock (recorded, never trusted)")
    SuccessTrial: bool = _d("whether the participant solved this level (in any attempt)")
    TrialOrder: int = _d("position of the level in this participant's sequence, from 1 (0 = practice)")
    SuccessPlace: bool = _d("whether this placement solved the level (authoritative server simulation)")
    experiment_id: str = _d("experiment id")
    experiment_version: str = _d("version field of the experiment file")
    experiment_hash: str = _d("SHA-256 of the experiment definition and its levels' content hashes")
    session_kind: str = _d("live, test or pilot (test and pilot are left out of balancing)")
    session_status: str = _d("active, completed, declined or abandoned (idle too long; out of balancing), at "
                                "export time")
    recruiter: str = _d("prolific, mturk, or empty")
    recruiter_id: str = _p("the recruiter's participant id (PROLIFIC_PID or workerId), trimmed, lower-case for "
                            "Prolific, upper-case for MTurk (params_json keeps it verbatim)")
    prolific_study_id: str = _p("Prolific STUDY_ID, verbatim")
    prolific_session_id: str = _p("Prolific SESSION_ID, verbatim")
    mturk_assignment_id: str = _p("MTurk assignmentId, verbatim")
    mturk_hit_id: str = _p("MTurk hitId, verbatim")
    pair: str = _d("matched pair this level was drawn from (empty for unmatched levels); Trial is the member")
    practice: bool = _d("whether this is the practice level")
    trial_index: int = _d("index in the session's sequence, from 0 (practice first when present)")
    attempt_id: str = _p("client-generated attempt id (idempotency key)")
    server_time: str = _d("when the server received the placement, UTC ISO-8601")
    server_elapsed_ms: int = _d("ms since the level started, by the server's clock")
    remaining_ms: int = _d("ms of the level's time limit left when the placement arrived (server clock)")
    success_time_s: float | None = _d("game time (s) at which the goal was met, empty if not solved")
    reward: float | None = _d("1 - min distance to goal / no-action distance (1 when solved)")
    level_hash: str = _d("SHA-256 content hash of the level version played")
    engine_version: str = _d("simulation engine version")
    engine_settings: str = _d("engine settings as JSON (re-simulate with WorldSettings.from_dict)")


class SessionRecord(BaseModel):
    """One row per session, complete or not."""

    ID: str = _d("participant (session) id")
    experiment_id: str = _d("experiment id")
    experiment_version: str = _d("version field of the experiment file")
    experiment_hash: str = _d("SHA-256 of the experiment definition and its levels")
    kind: str = _d("live, test or pilot")
    status: str = _d("active, completed, declined or abandoned (no request for VTLAB_ABANDON_AFTER_MINUTES; "
                      "kept, but out of the balancing of pairs)")
    phase: str = _d("consent, instructions, practice, trials, done or declined")
    recruiter: str = _d("prolific, mturk, or empty")
    recruiter_id: str = _p("PROLIFIC_PID or workerId, trimmed, lower-case for Prolific, upper-case for MTurk")
    params_json: str = _d("every query parameter the participant arrived with, verbatim, as JSON")
    seed: int = _d("seed of the random level order and tie-breaks of the assignment")
    assignment: str = _d("pair=member for each matched pair, ';'-separated")
    level_order: str = _d("level ids in the order played, ';'-separated (practice first)")
    current_index: int = _d("index of the current (or last) level")
    n_trials: int = _d("number of trials, practice excluded")
    attempts: int = _d("attempts recorded")
    solved: int = _d("levels solved (practice included)")
    created_at: str = _d("session start, UTC ISO-8601")
    last_seen_at: str = _d("the participant's last request that recorded something, UTC ISO-8601")
    consent_at: str = _d("consent answered, UTC ISO-8601")
    completed_at: str = _d("completed or declined, UTC ISO-8601")
    completion_code: str = _d("completion code given")
    user_agent: str = _p("browser user agent at session start")
    screen: str = _d("screen width x height (CSS px) at session start")
    window: str = _d("window width x height (CSS px) at session start")
    device_pixel_ratio: float | None = _d("device pixel ratio at session start")
    language: str = _p("browser language")
    timezone: str = _p("browser time zone")


class EventRecord(BaseModel):
    """One row per event: paradata, reloads, refused (illegal) placements."""

    ID: str = _d("participant (session) id")
    event_id: int = _d("event id (increasing in arrival order)")
    type: str = _d("focus, blur, visibility, resize, reset, reload (data.via = recruiter_id: resumed from "
                    "another device), paradata, illegal_placement, …")
    trial_index: int | None = _d("index of the level current when the event arrived")
    client_time_ms: float | None = _d("the client's clock (Date.now(), ms since 1970)")
    level_time_ms: float | None = _d("the client's ms since the level started")
    server_time: str = _d("when the server received it, UTC ISO-8601")
    data_json: str = _d("event details as JSON")


# Where each stored attempt column goes in the export: nothing the database records about an attempt is left
# out of the attempts table (a test checks this against the ORM model).
ATTEMPT_COLUMN_TO_FIELD = {
    "attempt_num": "AttemptNum", "tool": "Tool", "x": "PosX", "y": "PosY", "client_time_ms": "Time",
    "outcome": "SuccessPlace", "client_attempt_id": "attempt_id", "server_time": "server_time",
    "elapsed_ms": "server_elapsed_ms", "remaining_ms": "remaining_ms", "success_time": "success_time_s",
    "reward": "reward", "level_hash": "level_hash", "engine_version": "engine_version", "settings": "engine_settings",
    "session_id": "ID", "trial_id": "Trial",
}

TABLES: dict[str, type[BaseModel]] = {"attempts": AttemptRecord, "sessions": SessionRecord, "events": EventRecord}


def header(model: type[BaseModel]) -> list[str]:
    return list(model.model_fields)


def dictionary() -> list[dict[str, str]]:
    """Every exported column: table, column, type, description."""
    rows = []
    for table, model in TABLES.items():
        for name, f in model.model_fields.items():
            ann = f.annotation
            kinds = [a for a in get_args(ann)] or [ann]
            type_name = "/".join(getattr(k, "__name__", str(k)) for k in kinds if k is not type(None))
            rows.append({"table": table, "column": name, "type": type_name, "description": f.description or ""})
    return rows


def _s(v: object) -> str:
    return "" if v is None else str(v)


def attempt_record(a: AttemptRow, t: TrialRow, s: SessionRow) -> AttemptRecord:
    p = s.params or {}
    return AttemptRecord(
        ID=s.public_id, Trial=t.level_id, AttemptNum=a.attempt_num, Tool=a.tool, PosX=a.x, PosY=a.y,
        Time=a.client_time_ms, SuccessTrial=t.solved_at is not None, TrialOrder=t.trial_order or 0,
        SuccessPlace=a.outcome == "solved", experiment_id=s.experiment_id, experiment_version=s.experiment_version,
        experiment_hash=s.experiment_hash, session_kind=s.kind, session_status=s.status, recruiter=_s(s.recruiter),
        recruiter_id=_s(s.recruiter_id), prolific_study_id=_s(p.get("STUDY_ID")),
        prolific_session_id=_s(p.get("SESSION_ID")), mturk_assignment_id=_s(p.get("assignmentId")),
        mturk_hit_id=_s(p.get("hitId")), pair=_s(t.pair), practice=t.practice, trial_index=t.index,
        attempt_id=a.client_attempt_id, server_time=a.server_time.isoformat(), server_elapsed_ms=a.elapsed_ms,
        remaining_ms=a.remaining_ms, success_time_s=a.success_time, reward=a.reward, level_hash=a.level_hash,
        engine_version=a.engine_version, engine_settings=json.dumps(a.settings, sort_keys=True),
    )


def session_record(s: SessionRow, attempts: int) -> SessionRecord:
    c = s.client or {}

    def dims(w: str, h: str) -> str:
        return f"{c[w]}x{c[h]}" if c.get(w) is not None and c.get(h) is not None else ""

    return SessionRecord(
        ID=s.public_id, experiment_id=s.experiment_id, experiment_version=s.experiment_version, experiment_hash=s.experiment_hash,
        kind=s.kind, status=s.status, phase=s.phase, recruiter=_s(s.recruiter), recruiter_id=_s(s.recruiter_id),
        params_json=json.dumps(s.params, sort_keys=True, ensure_ascii=False), seed=s.seed,
        assignment=";".join(f"{t.pair}={t.level_id}" for t in sorted(s.trials, key=lambda t: t.pair or "") if t.pair),
        level_order=";".join(t.level_id for t in s.trials), current_index=s.current_index, n_trials=s.n_trials,
        attempts=attempts, solved=sum(1 for t in s.trials if t.solved_at is not None),
        created_at=s.created_at.isoformat(), last_seen_at=s.last_seen.isoformat(),
        consent_at=_s(s.consent_at and s.consent_at.isoformat()),
        completed_at=_s(s.completed_at and s.completed_at.isoformat()), completion_code=_s(s.completion_code),
        user_agent=_s(c.get("user_agent")), screen=dims("screen_width", "screen_height"),
        window=dims("window_width", "window_height"), device_pixel_ratio=c.get("device_pixel_ratio"),
        language=_s(c.get("language")), timezone=_s(c.get("timezone")),
    )


def event_record(e: EventRow, public_id: str) -> EventRecord:
    return EventRecord(
        ID=public_id, event_id=e.id, type=e.type, trial_index=e.trial_index, client_time_ms=e.client_time_ms,
        level_time_ms=e.level_time_ms, server_time=e.server_time.isoformat(),
        data_json=json.dumps(e.data, sort_keys=True, ensure_ascii=False),
    )
