"""Request and response bodies of the HTTP API (pydantic).

Requests are strict: extra fields, non-finite numbers, strings where numbers belong (``"x": "300"``), numbers or
strings where booleans belong, and text with control characters or lone surrogates are all refused with 422
before any service runs, so what is stored is the same valid text and JSON on SQLite and PostgreSQL.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal

import orjson
from pydantic import AfterValidator, BaseModel, ConfigDict, Field

LEVEL_ID = r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$"
Kind = Literal["live", "test", "pilot"]
Phase = Literal["consent", "instructions", "practice", "trials", "done", "declined"]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Pixels = Annotated[int, Field(ge=0, le=100_000)]

# C0 controls (NUL included), DEL and lone surrogates: PostgreSQL cannot store NUL in text, no database can store
# a lone surrogate as UTF-8, and none of them belongs in an identifier or in paradata
_UNSAFE = re.compile(r"[\x00-\x1f\x7f\ud800-\udfff]")
MAX_JSON_DEPTH = 8


def safe_text(value: str) -> str:
    """``value`` unchanged, or a ValueError naming the first control character or lone surrogate."""
    m = _UNSAFE.search(value)
    if m is not None:
        what = "a lone surrogate" if m.group() >= "\ud800" else "a control character"
        raise ValueError(f"contains {what} (U+{ord(m.group()):04X}) at position {m.start()}; "
                         "text may not contain control characters")
    return value


def safe_json(value: Any, depth: int = 0) -> Any:
    """A JSON value that every database stores and every parser reads back: finite numbers, safe text, shallow."""
    if depth > MAX_JSON_DEPTH:
        raise ValueError(f"is nested deeper than {MAX_JSON_DEPTH} levels")
    if isinstance(value, dict):
        for k, v in value.items():
            safe_text(k)
            safe_json(v, depth + 1)
    elif isinstance(value, list):
        for v in value:
            safe_json(v, depth + 1)
    elif isinstance(value, str):
        safe_text(value)
    elif isinstance(value, float) and not math.isfinite(value):
        raise ValueError("contains NaN or an infinity, which JSON cannot represent")
    elif isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 2**63:
        raise ValueError("contains an integer beyond 64 bits")
    return value


SafeText = Annotated[str, AfterValidator(safe_text)]
"""A string without control characters or lone surrogates."""
Name = Annotated[SafeText, Field(max_length=100)]
ShortText = Annotated[SafeText, Field(max_length=500)]
JsonObject = Annotated[dict[Name, Any], Field(max_length=50), AfterValidator(safe_json)]


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)


class ClientInfo(_In):
    """Browser paradata; every field optional."""

    user_agent: Annotated[SafeText, Field(max_length=1000)] | None = None
    screen_width: Pixels | None = None
    screen_height: Pixels | None = None
    window_width: Pixels | None = None
    window_height: Pixels | None = None
    device_pixel_ratio: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)] | None = None
    language: Name | None = None
    timezone: Name | None = None


class CreateSessionIn(_In):
    params: Annotated[dict[Name, ShortText], Field(max_length=50)] = {}
    client: ClientInfo | None = None
    kind: Kind = "live"


class ResumeIn(_In):
    client: ClientInfo | None = None


class ConsentIn(_In):
    agree: bool


class EmptyIn(_In):
    pass


class PlacementIn(_In):
    trial_index: Annotated[int, Field(ge=0, le=10_000)]
    level_id: Annotated[str, Field(pattern=LEVEL_ID)]
    tool: Annotated[SafeText, Field(min_length=1, max_length=64)]
    x: Annotated[float, Field(ge=-10_000, le=10_000, allow_inf_nan=False)]
    y: Annotated[float, Field(ge=-10_000, le=10_000, allow_inf_nan=False)]
    client_time_ms: Annotated[float, Field(ge=0, le=1e9, allow_inf_nan=False)]
    attempt_id: Annotated[str, Field(pattern=r"^[A-Za-z0-9_\-]{8,64}$")]


class NextIn(_In):
    trial_index: Annotated[int, Field(ge=0, le=10_000)]


EventType = Literal["focus", "blur", "visibility", "resize", "reset", "reload", "paradata", "tool_select", "drag",
                    "other"]


class EventIn(_In):
    type: EventType
    client_time_ms: Annotated[float, Field(ge=0, le=1e14, allow_inf_nan=False)] | None = None
    level_time_ms: Annotated[float, Field(ge=0, le=1e9, allow_inf_nan=False)] | None = None
    data: JsonObject = {}


class EventsIn(_In):
    events: Annotated[list[EventIn], Field(min_length=1, max_length=100)]


class KindIn(_In):
    kind: Kind


# -- responses ---------------------------------------------------------------------------------------------


class ExperimentOut(BaseModel):
    id: str
    title: str
    consent: str
    instructions: str
    time_limit_s: float
    n_trials: int
    has_practice: bool


class AttemptOut(BaseModel):
    attempt_num: int
    tool: str
    x: float
    y: float
    client_time_ms: float
    outcome: str
    success_time: float | None
    server_time: str
    remaining_ms: int


class TrialOut(BaseModel):
    index: int
    practice: bool
    trial_order: int | None
    n_trials: int
    level_id: str
    level: dict[str, Any] | None
    time_limit_ms: int
    started_at: str | None
    remaining_ms: int
    solved: bool
    can_advance: bool
    attempts: list[AttemptOut]


class MTurkSubmit(BaseModel):
    submit_url: str
    assignment_id: str


class CompletionOut(BaseModel):
    code: str | None
    redirect_url: str | None
    mturk: MTurkSubmit | None


class ExperimentRef(BaseModel):
    id: str
    title: str


class StateOut(BaseModel):
    session_id: str
    phase: Phase
    experiment: ExperimentRef
    trial: TrialOut | None
    completion: CompletionOut | None


class CreatedOut(BaseModel):
    token: str
    state: StateOut
    resumed: bool = False  # an unfinished session of the same recruiter id, continued with a new token


class PlacementOut(BaseModel):
    """The answer to a placement (its JSON is written by ``placement_json``; this model documents it)."""

    attempt: AttemptOut
    result: dict[str, Any]
    trial: TrialOut
    replayed: bool


def placement_json(attempt: AttemptOut, result: bytes, trial: TrialOut, replayed: bool) -> bytes:
    """``PlacementOut``'s JSON, with ``result`` (the run, thousands of floats) already encoded: the simulation
    worker's bytes go into the answer as they are, never decoded, validated and encoded again."""
    return orjson.dumps({"attempt": attempt.model_dump(), "result": orjson.Fragment(result),
                         "trial": trial.model_dump(), "replayed": replayed})


def state_json(state: StateOut, level: bytes | None, *, token: str | None = None, resumed: bool = False) -> bytes:
    """``StateOut``'s JSON (with ``token``: ``CreatedOut``'s), its trial's ``level`` spliced in already encoded
    (``Experiment.level_json``); ``state.trial.level`` is then None."""
    body: dict[str, Any] = state.model_dump()
    if level is not None and body["trial"] is not None:
        body["trial"]["level"] = orjson.Fragment(level)
    if token is not None:
        return orjson.dumps({"token": token, "state": body, "resumed": resumed})
    return orjson.dumps(body)


class AttemptResultOut(BaseModel):
    attempt: AttemptOut
    result: dict[str, Any]  # the run (Result.to_json()), re-simulated with the attempt's recorded settings


class RecordedOut(BaseModel):
    recorded: int


class SessionSummary(BaseModel):
    session_id: str
    kind: Kind
    status: str
    phase: Phase
    recruiter: str | None
    recruiter_id: str | None
    created_at: str
    completed_at: str | None
    current_index: int
    n_trials: int
    attempts: int
    solved: int


class AdminTrial(BaseModel):
    index: int
    level_id: str
    practice: bool
    trial_order: int | None
    pair: str | None
    started_at: str | None
    solved_at: str | None
    left_at: str | None
    attempts: list[AttemptOut]


class SessionDetail(SessionSummary):
    params: dict[str, str]
    client: dict[str, Any]
    seed: int
    trials: list[AdminTrial]


class LevelStats(BaseModel):
    level_id: str
    participants: int
    attempts: int
    solved: int
    solve_rate: float | None
    median_solve_time_ms: float | None
    median_attempts_to_solve: float | None


class ReplayOut(BaseModel):
    level: dict[str, Any]
    attempt: AttemptOut
    settings: dict[str, Any]  # the engine settings of the attempt's row, which the re-simulation used
    result: dict[str, Any]


class HealthOut(BaseModel):
    status: Literal["ok"]
    experiment: str
    database: str
