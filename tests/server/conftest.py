"""Fixtures of the server suite. Every test that takes ``db_url`` (or ``app``/``client``) runs twice: on
SQLite and on PostgreSQL (in its own schema, dropped afterwards). Outside CI a missing PostgreSQL skips the
postgres half with a reason; with CI=true it fails."""

from __future__ import annotations

import os
import secrets
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from server.config import Settings
from server.db import upgrade
from server.experiment import Experiment, load_experiment
from server.main import create_app
from server.samples import write_sample_experiment
from server.simulator import Simulator

with warnings.catch_warnings():
    # starlette warns that its test client will move to another HTTP library; nothing for us to act on
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

PG_URL = os.environ.get("VTLAB_TEST_POSTGRES", "postgresql+psycopg://postgres@127.0.0.1:5432/test")
ADMIN = "test-admin-token-" + "x" * 16


def postgres_or_skip() -> None:
    try:
        engine = create_engine(PG_URL, connect_args={"connect_timeout": 3})
        with engine.connect():
            pass
        engine.dispose()
    except Exception as exc:  # noqa: BLE001 - any failure to connect means "no PostgreSQL"
        reason = f"PostgreSQL at {make_url(PG_URL).render_as_string(hide_password=True)} unreachable: {exc}"
        if os.environ.get("CI") == "true":
            pytest.fail(f"{reason} (CI=true: a missing PostgreSQL fails the run)")
        pytest.skip(reason)


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """An empty database: a SQLite file, or a fresh PostgreSQL schema."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'vtlab.db'}"
        return
    postgres_or_skip()
    schema = f"t_{secrets.token_hex(6)}"
    admin = create_engine(PG_URL, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = make_url(PG_URL).update_query_dict({"options": f"-csearch_path={schema}"})
    try:
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


@pytest.fixture(scope="session")
def sample_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("levels")
    write_sample_experiment(d)
    return d


@pytest.fixture(scope="session")
def experiment(sample_dir: Path) -> Experiment:
    return load_experiment(sample_dir / "experiments" / "sample.yaml", sample_dir)


@pytest.fixture(scope="session")
def simulator(experiment: Experiment) -> Iterator[Simulator]:
    """One worker process for the whole suite (starting processes is the slow part)."""
    sim = Simulator(experiment.levels.values(), workers=1)
    yield sim
    sim.close()


class FakeClock:
    """The server's clock under the test's control."""

    def __init__(self) -> None:
        self.t = datetime(2026, 1, 1, 12, 0, tzinfo=UTC)

    def now(self) -> datetime:
        return self.t

    def advance(self, seconds: float) -> None:
        self.t += timedelta(seconds=seconds)


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


def make_settings(db_url: str, sample_dir: Path, **kw: Any) -> Settings:
    base: dict[str, Any] = dict(database_url=db_url, experiment=sample_dir / "experiments" / "sample.yaml",
                                levels_dir=sample_dir, static_dir=sample_dir / "static", admin_token=ADMIN,
                                workers=1, placement_rate=1000.0, placement_burst=1000)
    base.update(kw)
    return Settings(**base)


@pytest.fixture
def settings(db_url: str, sample_dir: Path) -> Settings:
    upgrade(db_url)
    return make_settings(db_url, sample_dir)


@pytest.fixture
def client(settings: Settings, experiment: Experiment, simulator: Simulator, clock: FakeClock) -> Iterator[TestClient]:
    app = create_app(settings, experiment=experiment, simulator=simulator, clock=clock)
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


@dataclass
class Participant:
    """A participant driving the API through the test client."""

    client: TestClient
    token: str
    n: int = 0

    @classmethod
    def start(cls, tc: TestClient, **body: Any) -> Participant:
        r = tc.post("/api/sessions", json=body)
        assert r.status_code == 201, r.text
        return cls(tc, r.json()["token"])

    def url(self, path: str = "") -> str:
        return f"/api/sessions/{self.token}{path}"

    def state(self) -> dict[str, Any]:
        r = self.client.get(self.url())
        assert r.status_code == 200, r.text
        return r.json()  # type: ignore[no-any-return]

    def post(self, path: str, body: Any) -> Any:
        return self.client.post(self.url(path), json=body)

    def begin(self) -> dict[str, Any]:
        assert self.post("/consent", {"agree": True}).status_code == 200
        r = self.post("/instructions", {})
        assert r.status_code == 200, r.text
        return r.json()  # type: ignore[no-any-return]

    def place(self, x: float, y: float, tool: str = "obj1", attempt_id: str | None = None, **over: Any) -> Any:
        trial = self.state()["trial"]
        self.n += 1
        body = {"trial_index": trial["index"], "level_id": trial["level_id"], "tool": tool, "x": x, "y": y,
                "client_time_ms": 1000.0 * self.n, "attempt_id": attempt_id or f"att-{self.n:04d}-{secrets.token_hex(4)}"}
        body.update(over)
        return self.post("/placements", body)


def auth() -> dict[str, str]:
    return {"Authorization": f"Bearer {ADMIN}"}
