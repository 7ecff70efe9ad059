"""Server settings: one pydantic-settings class, read from ``VTLAB_*`` environment variables.

Every field is documented in ``docs/server.md`` (a test checks that).
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr, ValidationError, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

REPO = Path(__file__).resolve().parent.parent
DEFAULT_DATABASE = "sqlite:///var/vtlab.db"
_PLACEHOLDERS = {"changeme", "change-me", "secret", "admin", "password", "token", "test"}


class Settings(BaseSettings):
    """How the server runs. Environment variables are the field names in capitals with prefix ``VTLAB_``."""

    model_config = SettingsConfigDict(env_prefix="VTLAB_", extra="ignore")

    environment: Literal["development", "production"] = "production"
    database_url: str = DEFAULT_DATABASE
    experiment: Path = REPO / "levels" / "experiments" / "demo.yaml"
    levels_dir: Path = REPO / "levels"
    static_dir: Path = REPO / "static"
    admin_token: SecretStr | None = None
    workers: int = Field(default_factory=lambda: max(1, os.cpu_count() or 1), ge=1, le=64)
    placement_rate: float = Field(default=2.0, gt=0, description="placements per second a session may sustain")
    placement_burst: int = Field(default=5, ge=1, description="placements a session may send at once")
    events_rate: float = Field(default=5.0, gt=0, description="paradata events per second a session may sustain")
    events_burst: int = Field(default=300, ge=100, description="paradata events a session may send at once")
    event_bytes_rate: float = Field(default=512.0, gt=0, description="bytes of paradata per second per session")
    event_bytes_burst: int = Field(default=256 * 1024, ge=64 * 1024, description="bytes of paradata at once")
    address_factor: float = Field(default=20.0, ge=1, description="per client address: this many times the "
                                  "per-session placement and event limits")
    sessions_per_address_rate: float = Field(default=0.1, gt=0, description="sessions per second one client "
                                             "address may start, sustained")
    sessions_per_address_burst: int = Field(default=20, ge=1, description="sessions one address may start at once")
    abandon_after_minutes: float = Field(default=30.0, gt=0, description="an active session idle this long is "
                                         "abandoned")
    api_docs: bool = Field(default=False, description="serve the interactive API documentation at /docs")
    max_body_bytes: int = Field(default=64 * 1024, ge=1024)
    threads: int = Field(default=40, ge=1, le=1000, description="requests one process works on at once")
    db_pool_size: int = Field(default=10, ge=1, le=500, description="PostgreSQL connections a process keeps open")
    db_max_overflow: int = Field(default=20, ge=0, le=500, description="extra PostgreSQL connections at peaks")
    keep_alive_s: int = Field(default=30, ge=1, le=3600, description="idle seconds before closing a connection")
    predictions_public: bool = Field(default=False, description="serve model predictions without the admin token")
    model_params: str = Field(default="", description="model parameters of the predictions other than the shipped "
                              "fit: NAME=VALUE separated by spaces, e.g. 'collision_elasticity=0 collision_direction=0'")

    @field_validator("admin_token")
    @classmethod
    def _empty_is_unset(cls, v: SecretStr | None) -> SecretStr | None:
        return None if v is None or v.get_secret_value() == "" else v

    @model_validator(mode="after")
    def _no_placeholder(self) -> Settings:
        # a guessable experimenter token would expose every participant's data
        if self.admin_token is not None and self.environment != "development":
            secret = self.admin_token.get_secret_value()
            if secret.lower() in _PLACEHOLDERS or len(secret) < 16:
                raise ValueError(
                    "VTLAB_ADMIN_TOKEN is a placeholder or shorter than 16 characters; "
                    "use a long random token (or unset it and vtlab serve generates one)"
                )
        return self


@lru_cache
def get_settings() -> Settings:
    """The process's settings, read once."""
    return Settings()


def settings_problems(exc: ValidationError) -> str:
    """A settings error as the user can act on it: the environment variable and the problem, ``; ``-separated."""
    parts = []
    for e in exc.errors():
        where = "".join(f"VTLAB_{str(p).upper()}" for p in e["loc"][:1])
        problem = str(e["msg"]).removeprefix("Value error, ")
        parts.append(f"{where}: {problem}" if where else problem)
    return "; ".join(parts)
