"""vtlab's level format: pydantic models, loading with clear errors, JSON Schema, content hash.

A level file is JSON. Objects, tools and forbidden regions are keyed by name; the order of
``objects`` is the order in which bodies are added to the physics space (the tool comes last),
which matters for the simulation exactly as it did in the original game.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal, get_args

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from game import geometry

FORMAT = "vtlab-level/1"
LEVEL_ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$"

Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-1e4, le=1e4)]
Vec = tuple[Coordinate, Coordinate]
PolygonIn = Annotated[list[Vec], Field(min_length=3, max_length=64)]
Color = str | tuple[int, int, int, int] | tuple[int, int, int]
Material = Annotated[float, Field(allow_inf_nan=False, ge=0, le=1e6)]


class LevelError(ValueError):
    """A level file that cannot be used; the message names the file, the field and the problem."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _convex_clockwise(poly: list[tuple[float, float]]) -> list[tuple[float, float]]:
    if not geometry.is_convex(poly):
        raise ValueError("polygon must be convex (and not self-intersecting or degenerate)")
    return geometry.clockwise(poly)


# A convex polygon of either winding, stored clockwise (the original game's convention).
ConvexPolygon = Annotated[PolygonIn, AfterValidator(_convex_clockwise)]


class _Body(_Strict):
    """Fields every physical object has. ``None`` means "take the level's default"."""

    color: Color | None = None
    density: Material | None = None
    friction: Material | None = None
    elasticity: Material | None = None
    velocity: Vec = (0.0, 0.0)


class Ball(_Body):
    type: Literal["Ball"]
    position: Vec
    radius: Annotated[float, Field(gt=0, le=1e4, allow_inf_nan=False)]


class Poly(_Body):
    type: Literal["Poly"]
    vertices: ConvexPolygon



class Compound(_Body):
    type: Literal["Compound"]
    polys: Annotated[list[ConvexPolygon], Field(min_length=1, max_length=32)]


class Segment(_Body):
    type: Literal["Segment"]
    p1: Vec
    p2: Vec
    width: Annotated[float, Field(gt=0, le=1e4, allow_inf_nan=False)]


class Container(_Body):
    """A cup: thick walls along an open poly-line, plus a sensor region closed across the rim."""

    type: Literal["Container"]
    points: Annotated[list[Vec], Field(min_length=3, max_length=32)]
    width: Annotated[float, Field(gt=0, le=1e3, allow_inf_nan=False)]
    inner_color: Color | None = None
    outer_color: Color | None = None

    @field_validator("points")
    @classmethod
    def _inner_convex(cls, pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
        if not geometry.is_convex(pts):
            raise ValueError("the points must outline a convex cup (the inner region is their polygon)")
        return pts


class Goal(_Body):
    """A static sensor region; never collides, whatever density is written."""

    type: Literal["Goal"]
    vertices: ConvexPolygon



LevelObject = Annotated[Ball | Poly | Compound | Segment | Container | Goal, Field(discriminator="type")]


class Forbidden(_Strict):
    """A region where tools may not be placed. It has no physical effect."""

    vertices: ConvexPolygon
    color: Color = "grey"



Duration = Annotated[float, Field(ge=0, le=1e3, allow_inf_nan=False)]


class SpecificInGoal(_Strict):
    """The named object is in the goal region for ``duration`` seconds."""

    type: Literal["SpecificInGoal"]
    goal: str
    object: str
    duration: Duration


class ManyInGoal(_Strict):
    """At least one of the listed objects is in the goal, occupancy uninterrupted for ``duration``."""

    type: Literal["ManyInGoal"]
    goal: str
    objects: Annotated[list[str], Field(min_length=1)]
    duration: Duration


class AnyInGoal(_Strict):
    """Any object not excluded (the placed tool included) is in the goal for ``duration``."""

    type: Literal["AnyInGoal"]
    goal: str
    exclude: list[str] = []
    duration: Duration


class SpecificTouch(_Strict):
    """The two named objects are in contact for ``duration`` seconds."""

    type: Literal["SpecificTouch"]
    objects: Annotated[tuple[str, str], Field()]
    duration: Duration


GoalCondition = Annotated[
    SpecificInGoal | ManyInGoal | AnyInGoal | SpecificTouch, Field(discriminator="type")
]


class Solution(_Strict):
    """A reference placement that solves the level. Never sent to participants."""

    tool: str
    x: Coordinate
    y: Coordinate
    note: str = ""


class WorldSpec(_Strict):
    width: Annotated[float, Field(gt=0, le=1e4)] = 600.0
    height: Annotated[float, Field(gt=0, le=1e4)] = 600.0
    gravity: Annotated[float, Field(ge=0, le=1e5, allow_inf_nan=False)] = 200.0
    background: Color = "white"


class Defaults(_Strict):
    density: Material = 1.0
    friction: Material = 0.5
    elasticity: Material = 0.5
    color: Color = "black"


ToolShape = Annotated[list[ConvexPolygon], Field(min_length=1, max_length=32)]


class Level(_Strict):
    """One level of the game. See ``docs/level-format.md`` and ``level.schema.json``."""

    format: Literal["vtlab-level/1"] = "vtlab-level/1"
    id: Annotated[str, Field(pattern=LEVEL_ID_PATTERN)]
    instruction: str = "Get the red object into the green goal"
    concept: str = ""
    intended_solutions: str = ""
    world: WorldSpec = WorldSpec()
    defaults: Defaults = Defaults()
    objects: dict[str, LevelObject]
    forbidden: dict[str, Forbidden] = {}
    tools: dict[str, ToolShape]
    goal: GoalCondition
    solutions: list[Solution] = []

    @field_validator("tools")
    @classmethod
    def _three_tools(cls, tools: dict[str, Any]) -> dict[str, Any]:
        if len(tools) != 3:
            raise ValueError(f"a level has exactly three tools, this one has {len(tools)}")
        return tools

    @field_validator("objects")
    @classmethod
    def _names(cls, objects: dict[str, Any]) -> dict[str, Any]:
        if not objects:
            raise ValueError("a level needs at least one object")
        for name in objects:
            if not name or name == "PLACED":
                raise ValueError(f"object name {name!r} is reserved or empty")
        return objects

    @model_validator(mode="after")
    def _references(self) -> Level:
        names = self.objects
        g = self.goal
        if isinstance(g, (SpecificInGoal, ManyInGoal, AnyInGoal)):
            region = names.get(g.goal)
            if region is None:
                raise ValueError(f"goal.goal: no object named {g.goal!r}")
            if not isinstance(region, (Goal, Container)):
                raise ValueError(f"goal.goal: {g.goal!r} is a {region.type}, not a Goal or Container")
        targets: list[str] = []
        if isinstance(g, SpecificInGoal):
            targets = [g.object]
        elif isinstance(g, ManyInGoal):
            targets = list(g.objects)
        elif isinstance(g, SpecificTouch):
            targets = list(g.objects)
        elif isinstance(g, AnyInGoal):
            for n in g.exclude:
                if n not in names:
                    raise ValueError(f"goal.exclude: no object named {n!r}")
        for n in targets:
            if n not in names:
                raise ValueError(f"goal: no object named {n!r}")
            if isinstance(names[n], Goal):
                raise ValueError(f"goal: {n!r} is a goal region and cannot be a target")
        for i, sol in enumerate(self.solutions):
            if sol.tool not in self.tools:
                raise ValueError(f"solutions.{i}.tool: unknown tool {sol.tool!r} (tools: {', '.join(self.tools)})")
        return self

    # -- derived views ---------------------------------------------------------------------------

    def density_of(self, obj: _Body) -> float:
        return self.defaults.density if obj.density is None else obj.density

    def is_dynamic(self, name: str) -> bool:
        obj = self.objects[name]
        return not isinstance(obj, Goal) and self.density_of(obj) > 0

    def dynamic_names(self) -> list[str]:
        return [n for n in self.objects if self.is_dynamic(n)]

    def target_names(self) -> list[str]:
        """Objects whose distance to the goal the reward measures."""
        g = self.goal
        if isinstance(g, SpecificInGoal):
            return [g.object]
        if isinstance(g, (ManyInGoal, SpecificTouch)):
            return list(g.objects)
        excluded = set(g.exclude)
        return [n for n in self.dynamic_names() if n not in excluded]

    def canonical_json(self) -> str:
        return json.dumps(self.model_dump(mode="json"), separators=(",", ":"), ensure_ascii=False)

    @cached_property
    def content_hash(self) -> str:
        """SHA-256 of the canonical form: identifies this version of the level (computed once)."""
        return hashlib.sha256(self.canonical_json().encode("utf-8")).hexdigest()

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False) -> Level:
        """A copy; the cached content hash is dropped because ``update`` may change the content."""
        copy = super().model_copy(update=update, deep=deep)
        copy.__dict__.pop("content_hash", None)
        return copy

    def public_dict(self) -> dict[str, Any]:
        """What a participant's browser may see: no reference solutions, no solution notes, no concept (a hint)."""
        data = self.model_dump(mode="json", exclude={"solutions", "intended_solutions", "concept"})
        data["content_hash"] = self.content_hash
        return data


_MESSAGES = {
    "greater_than": "must be > {gt:g}",
    "greater_than_equal": "must be >= {ge:g}",
    "less_than": "must be < {lt:g}",
    "less_than_equal": "must be <= {le:g}",
    "finite_number": "must be a finite number",
    "missing": "is required",
    "extra_forbidden": "is not a known field",
    "too_short": "needs at least {min_length} items",
    "too_long": "allows at most {max_length} items",
    "string_pattern_mismatch": "must match {pattern}",
}


def _is_union_tag(loc: list[Any], i: int) -> bool:
    """Whether loc[i] is the tag pydantic inserts into the location of a tagged-union error.

    The tag follows the value that holds the union: ``objects.<name>.<tag>`` and ``goal.<tag>``. The
    position decides, not the word alone, so an object may itself be named "Ball".
    """
    if not loc or not isinstance(loc[i], str):
        return False
    if loc[0] == "objects" and i == 2:
        return loc[i] in _OBJECT_TAGS
    if loc[0] == "goal" and i == 1:
        return loc[i] in _GOAL_TAGS
    return False


def _format_error(err: Any) -> str:
    raw = list(err["loc"])
    loc = [str(part) for i, part in enumerate(raw) if not _is_union_tag(raw, i)]
    template = _MESSAGES.get(err["type"])
    ctx = err.get("ctx") or {}
    if template is not None:
        try:
            msg = template.format(**ctx)
        except KeyError:
            msg = err["msg"]
    else:
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
    where = ".".join(loc)
    return f"{where}: {msg}" if where else msg


def _tags(union: Any) -> set[str]:
    """The ``type`` tags of a tagged union of models (each model's class name is its tag)."""
    return {member.__name__ for member in get_args(get_args(union)[0])}


_OBJECT_TAGS = _tags(LevelObject)
_GOAL_TAGS = _tags(GoalCondition)


def parse_level(data: Any, source: str = "<level>") -> Level:
    """Validate a decoded level; raise LevelError listing every problem as ``source: field: problem``."""
    if not isinstance(data, dict):
        raise LevelError(f"{source}: a level must be a JSON object, got {type(data).__name__}")
    try:
        return Level.model_validate(data)
    except ValidationError as exc:
        lines = [f"{source}: {_format_error(e)}" for e in exc.errors()]
        raise LevelError("\n".join(lines)) from None


def load_level(path: str | Path) -> Level:
    """Read and validate one level file, in vtlab's format or the original game's (told apart by content:
    the original files have a top-level ``world`` holding ``objects`` and ``gcond``; see ``game.original``).
    A vtlab level's id must match the file name; an original level takes its id from the file name."""
    from game import original  # the original format's converter stands on this module's models

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise LevelError(f"{p}: cannot read: {exc.strerror}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LevelError(f"{p}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    if original.is_original_format(data):
        return original.from_original(data, p.stem, str(p))
    level = parse_level(data, str(p))
    if level.id != p.stem:
        raise LevelError(f"{p}: id: {level.id!r} does not match the file name {p.stem!r}")
    return level


def level_files(directory: str | Path) -> list[Path]:
    """The level files of a folder, sorted: ``*.json`` except ``_*`` (metadata) and ``*.schema.json``."""
    return [
        path
        for path in sorted(Path(directory).glob("*.json"))
        if not (path.name.startswith("_") or path.name.endswith(".schema.json"))
    ]


def load_levels(*directories: str | Path, problems: list[str] | None = None) -> dict[str, Level]:
    """All levels of one or more folders by id, in either file format (see ``load_level``); a level of a
    later folder replaces one of the same id in an earlier folder.

    Without ``problems`` every unreadable file or missing folder is reported at once in one LevelError.
    With a list, each problem is appended to it and the usable levels are returned (callers that
    can work with what loads, e.g. a replay of recorded attempts, list the problems as notes).
    """
    levels: dict[str, Level] = {}
    errors: list[str] = []
    for directory in directories:
        folder = Path(directory)
        if not folder.is_dir():
            errors.append(f"{folder}: not a folder of level files")
            continue
        for path in level_files(folder):
            try:
                level = load_level(path)
            except LevelError as exc:
                errors.append(str(exc))
                continue
            levels[level.id] = level
    if problems is not None:
        problems.extend(errors)
    elif errors:
        raise LevelError("\n".join(errors))
    return levels


def json_schema() -> dict[str, Any]:
    """The published JSON Schema of the level format (generated from the models)."""
    schema = Level.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = "https://vtlab.example/schema/level-1.json"
    return schema


def write_level(level: Level, path: str | Path) -> None:
    """Write a level as pretty JSON (stable key order, one file per level)."""
    Path(path).write_text(json.dumps(level.model_dump(mode="json"), indent=1) + "\n", encoding="utf-8")

