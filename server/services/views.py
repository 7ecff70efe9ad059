"""Rows to response bodies: the session state, trials and attempts as the participant sees them."""

from __future__ import annotations

from datetime import datetime
from typing import Protocol
from urllib.parse import quote, urlsplit

from server.experiment import Experiment
from server.models import AttemptRow, SessionRow, TrialRow
from server.schemas import (
    AttemptOut,
    CompletionOut,
    ExperimentRef,
    MTurkSubmit,
    StateOut,
    TrialOut,
    state_json,
)


class TrialFields(Protocol):
    """What the participant is told of a trial: a ``TrialRow``, or the columns a statement returned."""

    @property
    def index(self) -> int: ...
    @property
    def practice(self) -> bool: ...
    @property
    def trial_order(self) -> int | None: ...
    @property
    def level_id(self) -> str: ...
    @property
    def time_limit_ms(self) -> int: ...
    @property
    def started_at(self) -> datetime | None: ...
    @property
    def deadline_at(self) -> datetime | None: ...
    @property
    def solved_at(self) -> datetime | None: ...


def iso(t: datetime | None) -> str | None:
    return None if t is None else t.isoformat()


def remaining_ms(trial: TrialFields, now: datetime) -> int:
    """Time left on the server's clock (the full limit before the level has started)."""
    if trial.deadline_at is None:
        return trial.time_limit_ms
    return max(0, int((trial.deadline_at - now).total_seconds() * 1000))


def attempt_out(a: AttemptRow) -> AttemptOut:
    return AttemptOut(
        attempt_num=a.attempt_num,
        tool=a.tool,
        x=a.x,
        y=a.y,
        client_time_ms=a.client_time_ms,
        outcome=a.outcome,
        success_time=a.success_time,
        server_time=a.server_time.isoformat(),
        remaining_ms=a.remaining_ms,
    )


def trial_out(
    trial: TrialRow, session: SessionRow, experiment: Experiment, now: datetime, *, with_level: bool = True
) -> TrialOut:
    return trial_view(trial, session.n_trials, [attempt_out(a) for a in trial.attempts], experiment, now,
                      with_level=with_level)


def trial_view(trial: TrialFields, n_trials: int, attempts: list[AttemptOut], experiment: Experiment, now: datetime,
               *, with_level: bool = True) -> TrialOut:
    """A trial as the participant sees it, from its fields, its session's number of trials and its attempts."""
    left = remaining_ms(trial, now)
    solved = trial.solved_at is not None
    level = experiment.levels.get(trial.level_id)
    return TrialOut(
        index=trial.index,
        practice=trial.practice,
        trial_order=trial.trial_order,
        n_trials=n_trials,
        level_id=trial.level_id,
        level=level.public_dict() if (with_level and level is not None) else None,
        time_limit_ms=trial.time_limit_ms,
        started_at=iso(trial.started_at),
        remaining_ms=left,
        solved=solved,
        can_advance=solved or (trial.deadline_at is not None and left == 0),
        attempts=attempts,
    )


def current_trial(session: SessionRow) -> TrialRow | None:
    if session.phase not in ("practice", "trials"):
        return None
    for t in session.trials:
        if t.index == session.current_index:
            return t
    return None


MTURK_HOSTS = ("www.mturk.com", "workersandbox.mturk.com")
"""Where an MTurk HIT may be submitted: the live marketplace and the sandbox, over HTTPS."""


def mturk_submit_url(turk_submit_to: str) -> str | None:
    """The externalSubmit URL for a ``turkSubmitTo`` parameter, or None unless it is one of MTurk's own origins.

    The participant supplies the parameter, so only the exact origins ``https://www.mturk.com`` and
    ``https://workersandbox.mturk.com`` are accepted (no other scheme, host, port or credentials), and the URL
    is rebuilt from the host alone rather than from the participant's string.
    """
    try:
        parts = urlsplit(turk_submit_to.strip())
        port = parts.port
    except ValueError:
        return None
    host = parts.hostname or ""
    if parts.scheme != "https" or host not in MTURK_HOSTS or port not in (None, 443) or "@" in parts.netloc:
        return None
    return f"https://{host}/mturk/externalSubmit"


def completion_out(session: SessionRow, experiment: Experiment) -> CompletionOut | None:
    if session.phase not in ("done", "declined"):
        return None
    code = session.completion_code
    template = experiment.definition.redirect_url
    redirect = template.replace("{code}", quote(code, safe="")) if (template and code) else None
    mturk = None
    params = session.params or {}
    submit_url = mturk_submit_url(params.get("turkSubmitTo", ""))
    # only MTurk's own origins: a participant-supplied URL must not become a place we send people (and data) to
    if session.recruiter == "mturk" and submit_url is not None and params.get("assignmentId"):
        mturk = MTurkSubmit(submit_url=submit_url, assignment_id=params["assignmentId"])
        redirect = None
    return CompletionOut(code=code, redirect_url=redirect, mturk=mturk)


def state_out(session: SessionRow, experiment: Experiment, now: datetime, *, with_level: bool = True) -> StateOut:
    trial = current_trial(session)
    return StateOut(
        session_id=session.public_id,
        phase=session.phase,  # type: ignore[arg-type]
        experiment=ExperimentRef(id=experiment.id, title=experiment.definition.title),
        trial=None if trial is None else trial_out(trial, session, experiment, now, with_level=with_level),
        completion=completion_out(session, experiment),
    )


def state_answer(session: SessionRow, experiment: Experiment, now: datetime, *, token: str | None = None,
                 resumed: bool = False) -> bytes:
    """``state_out``'s JSON (with ``token``: a ``CreatedOut``), the current level's encoded once per experiment."""
    trial = current_trial(session)
    level = None if trial is None else experiment.level_json.get(trial.level_id)
    return state_json(state_out(session, experiment, now, with_level=False), level, token=token, resumed=resumed)
