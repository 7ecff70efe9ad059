"""The placement answer, written without pydantic's encoder, is PlacementOut's JSON (the browser and the tests
read it)."""

from __future__ import annotations

import json

from game.simulate import Placement, simulate
from server.experiment import Experiment
from server.samples import ILLEGAL, MISSING, SOLVING
from server.schemas import AttemptOut, PlacementOut, TrialOut, placement_json
from server.simulator import Simulator


def test_the_placement_json_is_placement_outs_with_the_run_as_the_engine_gave_it(experiment: Experiment) -> None:
    inline = Simulator(experiment.levels.values(), workers=0)
    level = experiment.levels["U2"]
    attempt = AttemptOut(attempt_num=3, tool="obj2", x=450.25, y=300.0, client_time_ms=1234.5, outcome="solved",
                         success_time=None, server_time="2026-12-18T10:00:00.123456+00:00", remaining_ms=0)
    trial = TrialOut(index=1, practice=False, trial_order=0, n_trials=4, level_id="U2", level=None,
                     time_limit_ms=120_000, started_at="2026-12-18T09:59:00+00:00", remaining_ms=60_000, solved=True,
                     can_advance=True, attempts=[attempt, attempt.model_copy(update={"success_time": 1.5})])
    for xy in (SOLVING, MISSING, ILLEGAL):
        run = inline.run(level.content_hash, "obj2", *xy, settings=experiment.settings)
        engine = simulate(level, Placement("obj2", *xy), settings=experiment.settings).to_json()
        for replayed in (False, True):
            expected = PlacementOut(attempt=attempt, result=engine, trial=trial, replayed=replayed).model_dump_json()
            assert json.loads(placement_json(attempt, run.result, trial, replayed)) == json.loads(expected)
    assert json.loads(run.result) == run.result_json and run.outcome == "illegal"


def test_the_state_answers_are_state_outs_json_with_the_level_encoded_once(client, experiment: Experiment) -> None:
    """Every phase's state answer (and a session start's) is StateOut's JSON as pydantic would write it, the
    current level included, from the same rows."""
    from server.db import transaction
    from server.services.sessions import participant_session
    from server.services.views import state_answer, state_out
    from tests.server.conftest import Participant

    ctx = client.app.state.ctx
    p = Participant.start(client)
    seen = set()
    steps = ["consent", "instructions"] + ["placement", "next"] * (experiment.definition.n_trials + 1)
    for step in steps:
        if "done" in seen:
            break
        if step == "placement":
            assert p.place(*SOLVING).status_code == 200
        elif step == "next":
            trial = p.state()["trial"]
            assert p.post("/next", {"trial_index": trial["index"]}).status_code == 200
        else:
            assert p.post(f"/{step}", {"agree": True} if step == "consent" else {}).status_code == 200
        now = ctx.clock.now()
        with transaction(ctx.read) as db:
            s = participant_session(db, p.token, experiment_id=experiment.id, now=now, idle=ctx.idle_limit)
            expected = json.loads(state_out(s, experiment, now).model_dump_json())
            assert json.loads(state_answer(s, experiment, now)) == expected
            assert json.loads(state_answer(s, experiment, now, token="t", resumed=True)) == {
                "token": "t", "state": expected, "resumed": True}
        assert p.state() == expected  # what the HTTP answer says
        seen.add(expected["phase"])
        if expected["trial"] is not None:
            assert expected["trial"]["level"] == experiment.levels[expected["trial"]["level_id"]].public_dict()
    assert {"instructions", "practice", "trials", "done"} <= seen
