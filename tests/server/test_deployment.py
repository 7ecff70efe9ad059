"""What can be checked of the set-up without a Docker engine: the compose file, the Dockerfile, the Makefile."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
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


def _dry_run(target: str, venv: Path) -> list[str]:
    """The commands `make <target>` would run on a fresh clone (nothing is executed)."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    out = subprocess.run(["make", "-n", target, f"VENV={venv}"], cwd=ROOT, capture_output=True, text=True, check=True)
    return out.stdout.splitlines()


def test_make_run_installs_only_the_server_and_make_test_everything_ci_needs(tmp_path: Path) -> None:
    installs = [line for line in _dry_run("run", tmp_path / "v") if "pip install" in line and "--upgrade pip" not in line]
    assert installs == [f"{tmp_path / 'v'}/bin/python -m pip install -q -e ."], "no extras (PyTorch) before serving"
    assert _dry_run("run", tmp_path / "v")[-1] == f"{tmp_path / 'v'}/bin/vtlab serve"
    test = _dry_run("test", tmp_path / "w")
    assert f"{tmp_path / 'w'}/bin/python -m pip install -q -e '.[test,dask,rl]'" in test
    assert "node --test static/tests/" in test and f"{tmp_path / 'w'}/bin/python -m pytest" in test


def test_ci_runs_the_readme_s_test_command() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    command = re.search(r"^(make \S+)\s+# .*run every test", readme, flags=re.M)
    assert command is not None, "the README names its test command first"
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert command.group(1) in ci
