"""The experiment's ``engine``: which preset the server simulates with, what each attempt row records, and
re-simulation of a stored attempt with that row's own settings, on SQLite and PostgreSQL."""

from __future__ import annotations

import csv
import hashlib
import io
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from sqlalchemy import select
from sqlalchemy.orm import Session

from game.settings import CHIPMUNK7_CONTACTS, FAITHFUL, ORIGINAL, ORIGINAL_ENGINE, WorldSettings
from game.simulate import Placement, simulate
from server.config import Settings
from server.db import make_engine
from server.experiment import Experiment, ExperimentError, load_experiment, parse_definition
from server.main import create_app
from server.models import AttemptRow
from server.samples import MISSING, SOLVING
from server.simulator import Simulator
from tests.server.conftest import FakeClock, Participant, TestClient, auth

BASE = {"id": "e", "title": "t", "consent": "c", "instructions": "i", "levels": ["A"],
        "completion_codes": {"completed": "X"}}


def _with_engine(sample_dir: Path, directory: Path, engine: str | None) -> Path:
    """The sample experiment (levels in ``sample_dir``) with ``engine`` set, or without the key when None."""
    data = yaml.safe_load((sample_dir / "experiments" / "sample.yaml").read_text(encoding="utf-8"))
    if engine is not None:
        data["engine"] = engine
    path = directory / f"sample-{engine}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def test_engine_defaults_to_the_original_engine_and_reads_the_former_names() -> None:
    assert parse_definition(BASE, "x.yaml").engine == "original_engine"
    assert parse_definition({**BASE, "engine": "chipmunk7_contacts"}, "x.yaml").engine == "chipmunk7_contacts"
    # files written before the rename: "faithful" was the original engine, "original" Chipmunk 7's contacts
    assert parse_definition({**BASE, "engine": "faithful"}, "x.yaml").engine == "original_engine"
    assert parse_definition({**BASE, "engine": "original"}, "x.yaml").engine == "chipmunk7_contacts"
    assert (ORIGINAL, FAITHFUL) == (CHIPMUNK7_CONTACTS, ORIGINAL_ENGINE)  # the former Python names too


@pytest.mark.parametrize("bad", ["Faithful", "chipmunk", "", 1, None, ["faithful"]])
def test_a_bad_engine_is_refused_naming_the_field_and_the_choices(bad: Any) -> None:
    with pytest.raises(ExperimentError) as exc:
        parse_definition({**BASE, "engine": bad}, "x.yaml")
    assert str(exc.value) == (
        "x.yaml: engine: must be 'original_engine' or 'chipmunk7_contacts' (the physics engine of the server's runs; "
        f"formerly 'faithful' for 'original_engine' or 'original' for 'chipmunk7_contacts'), got {bad!r}")


def test_loaded_experiment_settings_and_hash(sample_dir: Path, tmp_path: Path) -> None:
    loaded = {name: load_experiment(_with_engine(sample_dir, tmp_path, name), sample_dir)
              for name in (None, "original_engine", "faithful", "chipmunk7_contacts", "original")}
    assert loaded[None].settings == loaded["original_engine"].settings == loaded["faithful"].settings == ORIGINAL_ENGINE
    assert loaded["chipmunk7_contacts"].settings == loaded["original"].settings == CHIPMUNK7_CONTACTS
    assert ORIGINAL_ENGINE.original_narrow_phase and not CHIPMUNK7_CONTACTS.original_narrow_phase
    # a file keeps the hash its sessions were recorded under, whichever name of its engine it uses; the engines
    # hash apart; a file naming no engine ran Chipmunk 7's contacts before and the original engine now
    hashes = {name: e.content_hash for name, e in loaded.items()}
    assert hashes[None] == hashes["original_engine"] == hashes["faithful"]
    assert hashes["chipmunk7_contacts"] == hashes["original"] != hashes["faithful"]
    digest = hashlib.sha256(loaded["original"].definition.model_dump_json(exclude={"engine"}).encode())
    for lid in sorted(loaded["original"].levels):
        digest.update(loaded["original"].levels[lid].content_hash.encode())
    assert hashes["original"] == digest.hexdigest()  # as an experiment without the option was hashed
    path = _with_engine(sample_dir, tmp_path, "fast")
    with pytest.raises(ExperimentError, match=r"sample-fast.yaml: engine: must be 'original_engine' or 'chipmunk7_"):
        load_experiment(path, sample_dir)


@pytest.fixture
def faithful_client(settings: Settings, simulator: Simulator, clock: FakeClock, sample_dir: Path,
                    tmp_path: Path) -> Iterator[TestClient]:
    exp = load_experiment(_with_engine(sample_dir, tmp_path, "faithful"), sample_dir)
    with TestClient(create_app(settings, experiment=exp, simulator=simulator, clock=clock),
                    raise_server_exceptions=False) as c:
        yield c


def _expected(experiment: Experiment, xy: tuple[float, float], settings: WorldSettings) -> dict[str, Any]:
    result = simulate(experiment.levels["P"], Placement("obj1", *xy), settings=settings)
    return result.to_json()


def _exported_settings(client: TestClient) -> list[dict[str, Any]]:
    r = client.get("/api/admin/export/attempts.csv", headers=auth())
    assert r.status_code == 200, r.text
    return [json.loads(row["engine_settings"]) for row in csv.DictReader(io.StringIO(r.text))]


def test_the_sample_placements_tell_the_engines_apart(experiment: Experiment) -> None:
    # without this the tests below could not notice the wrong engine: the miss's trajectory differs
    assert _expected(experiment, MISSING, ORIGINAL_ENGINE) != _expected(experiment, MISSING, CHIPMUNK7_CONTACTS)


def test_a_faithful_experiment_simulates_and_records_faithful(faithful_client: TestClient,
                                                              experiment: Experiment) -> None:
    p = Participant.start(faithful_client)
    p.begin()
    for xy in (MISSING, SOLVING):
        r = p.place(*xy)
        assert r.status_code == 200, r.text
        want = _expected(experiment, xy, ORIGINAL_ENGINE)
        body = r.json()
        assert body["result"] == want
        assert (body["attempt"]["outcome"], body["attempt"]["success_time"]) == (want["outcome"], want["success_time"])
    assert body["attempt"]["outcome"] == "solved"
    sid = p.state()["session_id"]
    replay = faithful_client.get(f"/api/admin/sessions/{sid}/trials/0/attempts/0/replay", headers=auth()).json()
    assert replay["settings"] == ORIGINAL_ENGINE.as_dict() and replay["result"] == _expected(experiment, MISSING, ORIGINAL_ENGINE)
    rows = _exported_settings(faithful_client)
    assert len(rows) == 2
    for stored in rows:
        assert stored["original_narrow_phase"] is True
        assert WorldSettings.from_dict(stored) == ORIGINAL_ENGINE


@pytest.fixture
def chipmunk7_client(settings: Settings, simulator: Simulator, clock: FakeClock, sample_dir: Path,
                     tmp_path: Path) -> Iterator[TestClient]:
    exp = load_experiment(_with_engine(sample_dir, tmp_path, "original"), sample_dir)  # the former name
    with TestClient(create_app(settings, experiment=exp, simulator=simulator, clock=clock),
                    raise_server_exceptions=False) as c:
        yield c


def test_the_default_engine_is_the_original_engine(client: TestClient, experiment: Experiment) -> None:
    p = Participant.start(client)
    p.begin()
    r = p.place(*MISSING)
    assert r.status_code == 200, r.text
    assert r.json()["result"] == _expected(experiment, MISSING, ORIGINAL_ENGINE)
    [stored] = _exported_settings(client)
    assert stored["original_narrow_phase"] is True and WorldSettings.from_dict(stored) == ORIGINAL_ENGINE


def test_an_experiment_can_still_ask_for_chipmunk7_contacts(chipmunk7_client: TestClient,
                                                            experiment: Experiment) -> None:
    p = Participant.start(chipmunk7_client)
    p.begin()
    r = p.place(*MISSING)
    assert r.status_code == 200, r.text
    assert r.json()["result"] == _expected(experiment, MISSING, CHIPMUNK7_CONTACTS)
    [stored] = _exported_settings(chipmunk7_client)
    assert stored["original_narrow_phase"] is False and WorldSettings.from_dict(stored) == CHIPMUNK7_CONTACTS


def test_settings_recorded_before_the_contact_option_existed_replay_chipmunk7() -> None:
    recorded = CHIPMUNK7_CONTACTS.as_dict()
    del recorded["original_narrow_phase"]  # as rows stored before the option was added
    assert WorldSettings.from_dict(recorded) == CHIPMUNK7_CONTACTS


def _set_row_settings(db_url: str, settings: dict[str, Any]) -> None:
    engine = make_engine(db_url)
    try:
        with Session(engine) as db, db.begin():
            for row in db.scalars(select(AttemptRow)):
                row.settings = settings
    finally:
        engine.dispose()


def test_replays_use_the_rows_own_settings(client: TestClient, settings: Settings, experiment: Experiment) -> None:
    p = Participant.start(client)
    p.begin()
    first = p.place(*MISSING, attempt_id="kept-attempt-id")
    assert first.status_code == 200, first.text
    sid = p.state()["session_id"]
    url = f"/api/admin/sessions/{sid}/trials/0/attempts/0/replay"
    same = client.get(url, headers=auth()).json()
    assert same["settings"] == ORIGINAL_ENGINE.as_dict() and same["result"] == first.json()["result"]
    # the row as a run on Chipmunk 7's contacts stored it (the former default): the server re-runs it that way
    _set_row_settings(settings.database_url, CHIPMUNK7_CONTACTS.as_dict())
    chipmunk7 = _expected(experiment, MISSING, CHIPMUNK7_CONTACTS)
    r = client.get(url, headers=auth())
    assert r.status_code == 200, r.text
    assert r.json()["settings"] == CHIPMUNK7_CONTACTS.as_dict() and r.json()["result"] == chipmunk7
    # a participant's retry is answered from the row, never simulated again (so its trajectory is not resent)
    retry = p.place(*MISSING, attempt_id="kept-attempt-id")
    assert retry.status_code == 200 and retry.json()["replayed"] and retry.json()["attempt"] == first.json()["attempt"]
    assert retry.json()["result"] == {"outcome": "not_solved", "reason": None, "success_time": None,
                                      "reward": first.json()["result"]["reward"], "trajectory": None}


def test_a_row_with_settings_this_version_cannot_run_is_a_clear_409(client: TestClient, settings: Settings) -> None:
    p = Participant.start(client)
    p.begin()
    assert p.place(*MISSING).status_code == 200
    _set_row_settings(settings.database_url, {**ORIGINAL_ENGINE.as_dict(), "warp_drive": True})
    sid = p.state()["session_id"]
    r = client.get(f"/api/admin/sessions/{sid}/trials/0/attempts/0/replay", headers=auth())
    assert r.status_code == 409 and r.json()["error"]["code"] == "settings_unknown"
    assert "warp_drive" in r.json()["error"]["message"]


def test_workers_compute_the_experiments_baselines_when_they_start(sample_dir: Path, tmp_path: Path) -> None:
    """No participant's first placement on a level waits for the no-action baseline (a second run)."""
    from game.simulate import _BASELINES

    exp = load_experiment(_with_engine(sample_dir, tmp_path, "faithful"), sample_dir)
    keys = {(lv.content_hash, ORIGINAL_ENGINE) for lv in exp.levels.values()}
    for key in keys:
        _BASELINES.pop(key, None)
    Simulator(exp.levels.values(), workers=0, baseline=exp.settings)  # inline: the worker set-up runs here
    assert keys <= set(_BASELINES)


def test_a_simulation_failing_inside_the_engine_is_answered_logged_and_not_recorded(
        settings: Settings, experiment: Experiment, clock: FakeClock, monkeypatch: pytest.MonkeyPatch,
        caplog: pytest.LogCaptureFixture) -> None:
    from game.contacts import RunState

    def broken(self: RunState, arb: Any, space: Any, data: Any) -> None:
        raise RuntimeError("tracker state lost")

    monkeypatch.setattr(RunState, "_region_begin", broken)
    monkeypatch.setattr(RunState, "_solid_begin", broken)
    inline = Simulator(experiment.levels.values(), workers=0)  # in this process, so the patch applies
    with TestClient(create_app(settings, experiment=experiment, simulator=inline, clock=clock),
                    raise_server_exceptions=False) as c:
        p = Participant.start(c)
        p.begin()
        r = p.place(*SOLVING)
        assert r.status_code == 500, r.text
        assert r.json()["error"]["code"] == "simulation_failed"
        assert "nothing was recorded" in r.json()["error"]["message"]
        assert _exported_settings(c) == []
    assert any("simulation failed" in rec.getMessage() and "tracker state lost" in rec.getMessage()
               for rec in caplog.records)
