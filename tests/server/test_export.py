"""Exports: the published column layout, a data dictionary covering every column, JSON, offline CLI."""

from __future__ import annotations

import csv
import io
import json

from server.records import TABLES, AttemptRecord, dictionary, header
from server.samples import MISSING, SOLVING
from tests.server.conftest import Participant, auth
from vtlab.cli import main as vtlab

PUBLISHED = ["ID", "Trial", "AttemptNum", "Tool", "PosX", "PosY", "Time", "SuccessTrial", "TrialOrder", "SuccessPlace"]


def test_attempt_header_starts_with_the_published_layout() -> None:
    cols = header(AttemptRecord)
    assert cols[:10] == PUBLISHED
    for needed in ("experiment_id", "session_status", "recruiter_id", "pair", "server_time", "remaining_ms",
                   "level_hash", "engine_version", "engine_settings"):
        assert needed in cols[10:]


def test_dictionary_describes_every_exported_column() -> None:
    rows = dictionary()
    described = {(r["table"], r["column"]) for r in rows if r["description"] and r["type"]}
    for table, model in TABLES.items():
        for col in header(model):
            assert (table, col) in described, f"{table}.{col} has no description"


def _play(client) -> Participant:
    p = Participant.start(client, params={"PROLIFIC_PID": "exp1", "STUDY_ID": "s", "SESSION_ID": "q"})
    p.begin()
    assert p.place(*MISSING, client_time_ms=1234.5).status_code == 200
    assert p.place(*SOLVING, tool="obj2").status_code == 200
    return p


def test_attempts_csv_rows(client) -> None:
    p = _play(client)
    r = client.get("/api/admin/export/attempts.csv", headers=auth())
    assert r.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(r.text)))
    assert rows[0] == header(AttemptRecord)
    first = dict(zip(rows[0], rows[1], strict=True))
    assert first["ID"] == p.state()["session_id"] and first["Trial"] == "P" and first["Time"] == "1234.5"
    assert (first["PosX"], first["PosY"]) == ("100.0", "300.0")
    assert first["SuccessTrial"] == "True" and first["SuccessPlace"] == "False"
    settings = json.loads(first["engine_settings"])
    assert settings["substeps_per_frame"] == 11
    assert len(first["level_hash"]) == 64 and first["server_time"].endswith("+00:00")
    assert rows[2][3] == "obj2"


def test_json_export_and_offline_cli_agree(client, settings, tmp_path) -> None:
    _play(client)
    data = client.get("/api/admin/export/data.json", headers=auth()).json()
    assert len(data["sessions"]) == 1 and len(data["attempts"]) == 2 and data["events"] == []
    assert {r["column"] for r in data["dictionary"]} >= set(PUBLISHED)
    http_csv = client.get("/api/admin/export/attempts.csv", headers=auth()).text
    out = tmp_path / "a.csv"
    assert vtlab(["export", "attempts", "--database", settings.database_url, "--out", str(out)]) == 0
    assert out.read_bytes().decode("utf-8") == http_csv
    for table in ("sessions", "events", "json", "dictionary"):
        assert vtlab(["export", table, "--database", settings.database_url, "--out", str(tmp_path / table)]) == 0
    sessions = list(csv.DictReader(io.StringIO((tmp_path / "sessions").read_text(encoding="utf-8"))))
    assert sessions[0]["recruiter_id"] == "exp1" and json.loads(sessions[0]["params_json"])["STUDY_ID"] == "s"
    assert sessions[0]["assignment"].startswith("Pair1=Pair1_")


def test_export_cli_explains_an_empty_database(tmp_path, capsys) -> None:
    assert vtlab(["export", "attempts", "--database", f"sqlite:///{tmp_path}/none.db", "--out", "-"]) == 2
    assert "vtlab db upgrade" in capsys.readouterr().err


def test_every_stored_attempt_column_is_exported() -> None:
    from server.models import AttemptRow
    from server.records import ATTEMPT_COLUMN_TO_FIELD

    stored = {c.name for c in AttemptRow.__table__.columns} - {"id"}
    assert stored == set(ATTEMPT_COLUMN_TO_FIELD)
    assert set(ATTEMPT_COLUMN_TO_FIELD.values()) <= set(header(AttemptRecord))
