"""Every setting is documented; placeholder admin tokens are refused outside development."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from server.config import REPO, Settings


def test_every_setting_is_documented() -> None:
    doc = (REPO / "docs" / "server.md").read_text(encoding="utf-8")
    for name in Settings.model_fields:
        assert f"`VTLAB_{name.upper()}`" in doc, f"VTLAB_{name.upper()} is not in docs/server.md"


def test_placeholder_admin_token_refused_outside_development(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("VTLAB_ENVIRONMENT", raising=False)
    with pytest.raises(ValidationError, match="placeholder"):
        Settings(admin_token="changeme")
    assert Settings(admin_token="changeme", environment="development").admin_token is not None
    assert Settings(admin_token="").admin_token is None


def test_environment_is_read(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VTLAB_DATABASE_URL", "sqlite:///x.db")
    monkeypatch.setenv("VTLAB_WORKERS", "3")
    s = Settings()
    assert s.database_url == "sqlite:///x.db" and s.workers == 3


def test_a_short_admin_token_stops_serve_with_a_clean_message(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    from vtlab.cli import main as vtlab

    monkeypatch.delenv("VTLAB_ENVIRONMENT", raising=False)
    monkeypatch.setenv("VTLAB_ADMIN_TOKEN", "short")
    assert vtlab(["serve", "--port", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vtlab: error: VTLAB_ADMIN_TOKEN is a placeholder or shorter than 16 characters")
    assert ": :" not in err and "Value error" not in err
    monkeypatch.setenv("VTLAB_ADMIN_TOKEN", "x" * 32)
    monkeypatch.setenv("VTLAB_PLACEMENT_RATE", "-1")
    assert vtlab(["serve", "--port", "1"]) == 2
    assert "vtlab: error: VTLAB_PLACEMENT_RATE: Input should be greater than 0" in capsys.readouterr().err
