"""``GET /api/levels/{id}/predictions``: token, 202 then 200, the database cache across app instances, errors."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from game import Outcome, Placement, simulate
from server.config import Settings
from server.experiment import Experiment
from server.main import create_app
from server.predictions import VARIANT_NAMES, Predictor
from server.simulator import Simulator
from tests.server.conftest import FakeClock, TestClient, auth, make_settings
from tests.server.serving import children

URL = "/api/levels/U1/predictions?variant=full&n=3"


@pytest.fixture(scope="module")
def predictor() -> Iterator[Predictor]:
    """One prediction worker for the module (its start and the model's imports are the slow part)."""
    p = Predictor()
    yield p
    p.close()


def app_client(settings: Settings, experiment: Experiment, simulator: Simulator, predictor: Predictor) -> TestClient:
    app = create_app(settings, experiment=experiment, simulator=simulator, clock=FakeClock(), predictor=predictor)
    return TestClient(app, raise_server_exceptions=False)


def poll(c: TestClient, url: str, timeout: float = 60.0) -> tuple[list[int], dict[str, Any]]:
    """Request until 200; return every status seen and the final body."""
    seen: list[int] = []
    jobs: list[str] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        r = c.get(url, headers=auth())
        seen.append(r.status_code)
        if r.status_code == 200:
            return seen, r.json()
        assert r.status_code == 202, r.text
        body = r.json()
        assert body["status"] == "pending" and body["job_id"] and r.headers["Location"] == body["poll"]
        jobs.append(body["job_id"])
        url = body["poll"]
        time.sleep(0.2)
    raise AssertionError(f"no result within {timeout} s: {seen}")


def test_pending_then_done_cached_across_app_instances(
    settings: Settings, experiment: Experiment, simulator: Simulator, predictor: Predictor
) -> None:
    with app_client(settings, experiment, simulator, predictor) as c:
        assert c.get(URL).status_code == 401
        seen, first = poll(c, URL)
        assert seen[0] == 202 and seen[-1] == 200
        assert first["level_hash"] == experiment.levels["U1"].content_hash
        assert first["variant"] == "full" and first["n"] == 3 and len(first["placements"]) == 3
        for p in first["placements"]:
            assert p["tool"] in ("obj1", "obj2", "obj3")
            assert 0.0 <= p["p_success"] <= 1.0 and p["reward"] <= 1.0
        again = c.get(URL, headers=auth())
        assert again.status_code == 200 and again.json() == first
    # a new app on the same database (a restart): answered from the database, nothing recomputed
    with app_client(settings, experiment, simulator, predictor) as c2:
        submitted = predictor.submitted
        r = c2.get(URL, headers=auth())
        assert r.status_code == 200, r.text
        assert r.json() == first and predictor.submitted == submitted
    # with a fresh worker: 202 "starting" while it starts (no job), then the cached result
    fresh = Predictor()
    try:
        with app_client(settings, experiment, simulator, fresh) as c3:
            seen, body = poll(c3, URL)
            assert body == first and fresh.submitted == 0
            assert seen[-1] == 200
    finally:
        fresh.close()


def test_other_key_is_a_new_job(client: TestClient, experiment: Experiment) -> None:
    # a different n is a different cache entry: a new job, so 202 first
    seen, body = poll(client, "/api/levels/U2/predictions?n=2&variant=guess", timeout=60)
    assert seen[0] == 202 and body["variant"] == "guess" and len(body["placements"]) == 2
    # every placement is one the authoritative run accepts (legal), best first
    rewards = [p["reward"] for p in body["placements"]]
    assert rewards == sorted(rewards, reverse=True)
    for p in body["placements"]:
        result = simulate(experiment.levels["U2"], Placement(p["tool"], p["x"], p["y"]), record_every=0)
        assert result.outcome != Outcome.ILLEGAL, (p, result.reason)


NOISELESS = ("collision_direction=0", "collision_elasticity=0")


def test_model_params_of_the_predictor(
    settings: Settings, experiment: Experiment, simulator: Simulator, predictor: Predictor
) -> None:
    # with an imagination without noise the predicted chance of success is the authoritative outcome
    url = "/api/levels/U2/predictions?n=6&variant=full"
    noiseless = Predictor(NOISELESS)
    try:
        with app_client(settings, experiment, simulator, noiseless) as c:
            _, body = poll(c, url)
            assert noiseless.params_hash(wait=30) != predictor.params_hash(wait=30)  # another cache key
            assert body["params_hash"] == noiseless.params_hash()
            for p in body["placements"]:
                assert p["p_success"] in (0.0, 1.0), p
                result = simulate(experiment.levels["U2"], Placement(p["tool"], p["x"], p["y"]), record_every=0)
                assert result.solved == (p["p_success"] == 1.0), (p, result.outcome)
    finally:
        noiseless.close()
    # a wrong parameter: the endpoint says what is wrong, nothing is cached
    wrong = Predictor(("collision_noise=0",))
    try:
        with app_client(settings, experiment, simulator, wrong) as c:
            r = c.get(url, headers=auth())
            for _ in range(100):
                if r.status_code != 202:
                    break
                time.sleep(0.2)
                r = c.get(url, headers=auth())
            assert r.status_code == 503, r.text
            assert r.json()["error"]["code"] == "prediction_unavailable"
            assert "collision_noise" in r.json()["error"]["message"]
    finally:
        wrong.close()


def test_model_params_setting(db_url: str, sample_dir: Any, experiment: Experiment, simulator: Simulator) -> None:
    assert make_settings(db_url, sample_dir).model_params == ""
    settings = make_settings(db_url, sample_dir, model_params="  ".join(NOISELESS))
    app = create_app(settings, experiment=experiment, simulator=simulator)
    assert app.state.ctx.predictor.params == NOISELESS  # the worker is started on the first request only


def test_errors(settings: Settings, experiment: Experiment, simulator: Simulator, predictor: Predictor) -> None:
    with app_client(settings, experiment, simulator, predictor) as c:
        r = c.get("/api/levels/Nope/predictions", headers=auth())
        assert r.status_code == 404 and r.json()["error"]["code"] == "unknown_level"
        assert "U1" in r.json()["error"]["message"]
        r = c.get("/api/levels/U1/predictions?variant=best", headers=auth())
        assert r.status_code == 422 and r.json()["error"]["code"] == "validation_error"
        assert "variant" in r.json()["error"]["message"] and "full" in r.json()["error"]["message"]
        for n in ("0", "201", "many"):
            r = c.get(f"/api/levels/U1/predictions?n={n}", headers=auth())
            assert r.status_code == 422 and "query.n" in r.json()["error"]["message"], r.text
        assert c.get("/api/levels/Nope/predictions").status_code == 401  # the token is checked first


def test_public_setting(
    db_url: str, sample_dir: Any, experiment: Experiment, simulator: Simulator, predictor: Predictor
) -> None:
    from server.db import upgrade

    upgrade(db_url)
    settings = make_settings(db_url, sample_dir, predictions_public=True)
    with app_client(settings, experiment, simulator, predictor) as c:
        assert c.get("/api/levels/Nope/predictions").status_code == 404  # no token needed


def test_variant_names_match_the_model() -> None:
    from analysis.model import VARIANTS

    assert set(VARIANT_NAMES) == set(VARIANTS)


def test_server_does_not_import_analysis() -> None:
    # the model is imported inside the prediction worker only
    code = (
        "import sys, server.main, server.services.predictions, server.routes.predictions; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'analysis'))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_prediction_worker_ends_when_the_server_is_killed() -> None:
    # a server killed by a signal never closes its pool; the worker must not run on as an orphan
    script = (
        "import time\n"
        "from server.predictions import Predictor\n"
        "p = Predictor()\n"
        "assert p.params_hash(wait=120)\n"
        "print('ready', flush=True)\n"
        "time.sleep(600)\n"
    )
    server = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    workers: list[int] = []
    try:
        assert server.stdout is not None and server.stdout.readline().strip() == "ready"
        workers = [pid for pid in children(server.pid) if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()]
        assert len(workers) == 1, workers
        server.send_signal(signal.SIGTERM)
        server.wait(10)
        deadline = time.monotonic() + 15
        while Path(f"/proc/{workers[0]}").exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not Path(f"/proc/{workers[0]}").exists(), "the prediction worker outlived its killed server"
    finally:
        server.kill()
        for pid in workers:
            if Path(f"/proc/{pid}").exists():
                os.kill(pid, signal.SIGKILL)
