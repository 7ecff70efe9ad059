"""Experiment definitions: a YAML or JSON file naming the levels, texts, time limit and completion codes.

    id: demo
    title: Virtual Tools
    consent: |
      ...
    instructions: |
      ...
    practice: Practice            # optional; shown first, not counted as a trial
    levels: [Basic, Bridge]       # every participant plays all of these
    pairs:                        # each participant plays one member of each pair (balanced)
      Falling: [Falling_A, Falling_B]
    time_limit_s: 120             # per level, kept by the server's clock
    completion_codes: {completed: C0DE, declined: N0C0NSENT}
    redirect_url: https://app.prolific.com/submissions/complete?cc={code}
    engine: original_engine       # optional: the physics of the authoritative runs (see ENGINES)

Levels are loaded by id from the levels folder (``<levels_dir>/<id>.json``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal

import orjson
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from game.level import LEVEL_ID_PATTERN, Level, LevelError, load_level
from game.settings import CHIPMUNK7_CONTACTS, ORIGINAL_ENGINE, WorldSettings

LevelId = Annotated[str, Field(pattern=LEVEL_ID_PATTERN)]

ENGINES: dict[str, WorldSettings] = {"original_engine": ORIGINAL_ENGINE, "chipmunk7_contacts": CHIPMUNK7_CONTACTS}
"""The ``engine`` choices: ``original_engine`` (the default) is the original browser game with its engine's
broad and narrow phase (chipmunk-js 6.1), which reproduces the recorded human data's outcomes;
``chipmunk7_contacts`` keeps the original game's clock, stepping and solver settings but leaves the contacts to
Chipmunk 7 (docs/server.md, docs/fidelity.md)."""
EngineName = Literal["original_engine", "chipmunk7_contacts"]

ENGINE_ALIASES: dict[str, EngineName] = {"faithful": "original_engine", "original": "chipmunk7_contacts"}
"""The engines' former names, which experiment files written before the rename still use."""

DEFAULT_ENGINE: EngineName = "original_engine"

# the hash of an experiment names its engine as the files before the rename did, so that a file keeps its hash
# whichever name it uses: Chipmunk 7's contacts (the former default) are left out, the original engine is "faithful"
_HASHED_ENGINE = {"original_engine": "faithful"}


class ExperimentError(ValueError):
    """An experiment file that cannot be used; the message names the file, the field and the problem."""


class CompletionCodes(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    completed: Annotated[str, Field(min_length=1, max_length=100)]
    declined: Annotated[str, Field(min_length=1, max_length=100)] | None = None


class ExperimentDef(BaseModel):
    """The validated content of an experiment file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$")]
    title: Annotated[str, Field(min_length=1, max_length=200)]
    version: str = "1"
    consent: Annotated[str, Field(min_length=1)]
    instructions: Annotated[str, Field(min_length=1)]
    practice: LevelId | None = None
    levels: list[LevelId] = []
    pairs: dict[str, tuple[LevelId, LevelId]] = {}
    time_limit_s: Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)] = 120.0
    completion_codes: CompletionCodes
    redirect_url: str | None = None
    engine: EngineName = DEFAULT_ENGINE

    @field_validator("engine", mode="before")
    @classmethod
    def _engine(cls, v: object) -> object:
        if isinstance(v, str) and v in ENGINE_ALIASES:
            return ENGINE_ALIASES[v]
        if not isinstance(v, str) or v not in ENGINES:
            choices = " or ".join(repr(k) for k in ENGINES)
            former = " or ".join(f"{old!r} for {new!r}" for old, new in ENGINE_ALIASES.items())
            raise ValueError(f"must be {choices} (the physics engine of the server's runs; formerly {former}), "
                             f"got {v!r}")
        return v

    @field_validator("redirect_url")
    @classmethod
    def _template(cls, v: str | None) -> str | None:
        if v is not None and not v.startswith(("https://", "http://")):
            raise ValueError("must be an http(s) URL, with {code} where the completion code goes")
        return v

    @model_validator(mode="after")
    def _distinct(self) -> ExperimentDef:
        seen: dict[str, str] = {}
        named = [("practice", self.practice)] if self.practice else []
        named += [(f"levels.{i}", lid) for i, lid in enumerate(self.levels)]
        named += [(f"pairs.{k}", lid) for k, pair in self.pairs.items() for lid in pair]
        for where, lid in named:
            if lid in seen:
                raise ValueError(f"{where}: level {lid!r} is already used in {seen[lid]}; each level appears once")
            seen[lid] = where
        if not self.levels and not self.pairs:
            raise ValueError("levels, pairs: an experiment needs at least one level besides the practice")
        return self

    def level_ids(self) -> list[str]:
        ids = [self.practice] if self.practice else []
        return ids + list(self.levels) + [lid for pair in self.pairs.values() for lid in pair]

    @property
    def n_trials(self) -> int:
        return len(self.levels) + len(self.pairs)


@dataclass(frozen=True)
class Experiment:
    """A definition with its levels loaded; ``content_hash`` identifies this exact version."""

    definition: ExperimentDef
    levels: dict[str, Level]
    content_hash: str
    source: str

    @property
    def id(self) -> str:
        return self.definition.id

    @property
    def settings(self) -> WorldSettings:
        """The engine settings every placement of this experiment is simulated with."""
        return ENGINES[self.definition.engine]

    @cached_property
    def level_json(self) -> dict[str, bytes]:
        """Each level as a participant's browser receives it (``Level.public_dict``), encoded once: a state answer
        carries its current level, and dumping the level model again for each one cost more CPU than the rest of
        the answer."""
        return {level_id: orjson.dumps(level.public_dict()) for level_id, level in self.levels.items()}


def parse_definition(data: Any, source: str) -> ExperimentDef:
    """Validate decoded experiment data; raise ExperimentError listing every problem."""
    if not isinstance(data, dict):
        raise ExperimentError(f"{source}: an experiment must be a mapping, got {type(data).__name__}")
    try:
        return ExperimentDef.model_validate(data)
    except ValidationError as exc:
        lines = []
        for e in exc.errors():
            where = ".".join(str(p) for p in e["loc"])
            msg = e["msg"].removeprefix("Value error, ")
            lines.append(f"{source}: {where}: {msg}" if where else f"{source}: {msg}")
        raise ExperimentError("\n".join(lines)) from None


def _hashed_json(definition: ExperimentDef) -> str:
    """The definition as its hash reads it. Chipmunk 7's contacts are left out, as when they were the
    default and the option did not exist yet, and the original engine is named as before the rename: an
    experiment keeps the hash its sessions were recorded under, whichever name its file uses. (A file that
    names no engine ran Chipmunk 7's contacts then and runs the original engine now: its hash changes.)"""
    if definition.engine == "chipmunk7_contacts":
        return definition.model_dump_json(exclude={"engine"})
    # model_copy does not validate, so the former name can stand in for the hash
    return definition.model_copy(update={"engine": _HASHED_ENGINE[definition.engine]}).model_dump_json()


def load_experiment(path: str | Path, levels_dir: str | Path) -> Experiment:
    """Read an experiment file (``.yaml``/``.yml``/``.json``) and load its levels from ``levels_dir``."""
    p, ldir = Path(path), Path(levels_dir)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ExperimentError(f"{p}: cannot read: {exc.strerror}") from None
    try:
        data = json.loads(text) if p.suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise ExperimentError(f"{p}: not valid {'JSON' if p.suffix == '.json' else 'YAML'}: {exc}") from None
    definition = parse_definition(data, str(p))
    levels: dict[str, Level] = {}
    problems: list[str] = []
    for lid in definition.level_ids():
        file = ldir / f"{lid}.json"
        if not file.exists():
            problems.append(f"{p}: level {lid!r}: {file} does not exist (levels are loaded by id from {ldir})")
            continue
        try:
            levels[lid] = load_level(file)
        except LevelError as exc:
            problems.append(str(exc))
    if problems:
        raise ExperimentError("\n".join(problems))
    digest = hashlib.sha256(_hashed_json(definition).encode())
    for lid in sorted(levels):
        digest.update(levels[lid].content_hash.encode())
    return Experiment(definition, levels, digest.hexdigest(), str(p))
