"""A participant's own logged attempt with its run: what the page shows again after a reload.

The run is not stored; the engine is deterministic, so it is re-simulated with the level version and the
engine settings recorded on the attempt's row (as the experimenter's replay does).
"""

from __future__ import annotations

from server import limits
from server.context import AppContext
from server.db import transaction
from server.errors import ApiError
from server.schemas import AttemptResultOut
from server.services.placements import recorded_settings
from server.services.sessions import get_session
from server.services.views import attempt_out
from server.simulator import SimulationUnavailable


def attempt_result(ctx: AppContext, token: str, trial_index: int, attempt_num: int) -> AttemptResultOut:
    """One attempt of this token's session and the authoritative run it produced (runs in a worker thread)."""
    with transaction(ctx.read) as db:
        session = get_session(db, token, experiment_id=ctx.experiment.id)
        trial = next((t for t in session.trials if t.index == trial_index), None)
        if trial is None:
            raise ApiError(404, "unknown_trial", f"this session has no trial {trial_index}")
        attempt = next((a for a in trial.attempts if a.attempt_num == attempt_num), None)
        if attempt is None:
            raise ApiError(404, "unknown_attempt", f"trial {trial_index} has no attempt {attempt_num}",
                           {"attempts": len(trial.attempts)})
        out = attempt_out(attempt)
        level_hash = attempt.level_hash
        settings = recorded_settings(attempt)
        session_id = session.id
    if not ctx.simulator.knows(level_hash):
        raise ApiError(409, "level_changed", "the level of this attempt has changed since it was recorded",
                       {"level_hash": level_hash})
    # a re-simulation costs as much as a placement: the same per-session budget (kept in the database)
    with transaction(ctx.write) as db:
        ctx.limiter.enforce(db, ctx.clock.now().timestamp(), limits.placement_by_session(session_id))
    try:
        run = ctx.simulator.run(level_hash, out.tool, out.x, out.y, settings=settings)
    except SimulationUnavailable as exc:
        raise ApiError(503, "simulation_unavailable", str(exc)) from None
    return AttemptResultOut(attempt=out, result=run.result_json)
