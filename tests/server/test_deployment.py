"""What can be checked of the container set-up without a Docker engine: the compose file and Dockerfile."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]


def test_compose_runs_the_app_on_postgres_after_the_database_is_healthy() -> None:
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text(encoding="utf-8"))
    db, app = compose["services"]["db"], compose["services"]["app"]
    assert db["image"].startswith("postgres:") and "healthcheck" in db
    assert app["depends_on"]["db"]["condition"] == "service_healthy"
    url = app["environment"]["VTLAB_DATABASE_URL"]
    assert url.startswith("postgresql+psycopg://") and "@db:5432/" in url
    assert app["build"] == "." and "8000:8000" in app["ports"]
    # no secret is written into the file: passwords and tokens come from the environment
    assert db["environment"]["POSTGRES_PASSWORD"].startswith("${")
    assert "${VTLAB_DB_PASSWORD}" in url
    assert app["environment"]["VTLAB_ADMIN_TOKEN"].startswith("${")


def test_dockerfile_serves_with_migrations_and_copies_what_the_server_needs() -> None:
    text = (ROOT / "Dockerfile").read_text(encoding="utf-8")
    copied = set(re.findall(r"^COPY (\S+)/ ", text, flags=re.M))
    assert {"game", "server", "vtlab", "migrations", "levels", "static"} <= copied
    for path in copied:
        assert (ROOT / path).is_dir(), f"the Dockerfile copies {path}/, which does not exist"
    assert (ROOT / "alembic.ini").exists()
    # pip install builds the compiled original contacts: their setup.py and a C compiler are in the image
    assert re.search(r"^COPY .*\bsetup.py\b", text, flags=re.M) and "gcc" in text
    assert 'CMD ["vtlab", "serve", "--host", "0.0.0.0"' in text  # serve applies the migrations first
    assert "USER vtlab" in text
