"""Import and export of the original Virtual Tools level format ("ToolPicker" JSON files).

The conversion is faithful for every field the original files use. Fields the original loaders
ignore (``toolNames``, an object's ``name`` copy, empty ``constraints``) are dropped on import and
regenerated on export; numbers written as strings (as in one validation file) become numbers.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from game.level import Level, LevelError, parse_level

_RENAMED = {"innerColor": "inner_color", "outerColor": "outer_color"}
_ORIGINAL_NAMES = {v: k for k, v in _RENAMED.items()}
_NUMERIC = {"density", "friction", "elasticity", "radius", "width", "duration"}


def _number(value: Any) -> Any:
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def _object_from_original(obj: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in obj.items():
        if key == "name":
            continue  # a copy of the key in some files; the loaders never read it
        out[_RENAMED.get(key, key)] = _number(value) if key in _NUMERIC else value
    return out


def _goal_from_original(g: dict[str, Any]) -> dict[str, Any]:
    kind = g.get("type")
    duration = _number(g.get("duration", 0))
    if kind == "SpecificInGoal":
        return {"type": kind, "goal": g["goal"], "object": g["obj"], "duration": duration}
    if kind == "ManyInGoal":
        return {"type": kind, "goal": g["goal"], "objects": list(g["objlist"]), "duration": duration}
    if kind == "AnyInGoal":
        return {"type": kind, "goal": g["goal"], "exclude": list(g.get("exclusions", [])), "duration": duration}
    if kind == "SpecificTouch":
        return {"type": kind, "objects": [g["goal"], g["obj"]], "duration": duration}
    raise LevelError(f"gcond.type: {kind!r} is not supported (SpecificInGoal, ManyInGoal, AnyInGoal, SpecificTouch)")


def is_original_format(data: Any) -> bool:
    """The original game's files have a top-level ``world`` holding ``objects`` and ``gcond``."""
    return (
        isinstance(data, dict)
        and isinstance(data.get("world"), dict)
        and "objects" in data["world"]
        and "gcond" in data["world"]
    )


def from_original(data: dict[str, Any], level_id: str, source: str = "<original>") -> Level:
    """Convert a decoded original level file into a vtlab Level."""
    try:
        w = data["world"]
        defaults = w.get("defaults", {})
        converted: dict[str, Any] = {
            "id": level_id,
            "instruction": data.get("sucText", ""),
            "world": {
                "width": w.get("dims", [600, 600])[0],
                "height": w.get("dims", [600, 600])[1],
                "gravity": _number(w.get("gravity", 200)),
                "background": defaults.get("bk_color", "white"),
            },
            "defaults": {
                k: _number(defaults[k]) if k != "color" else defaults[k]
                for k in ("density", "friction", "elasticity", "color")
                if k in defaults
            },
            "objects": {name: _object_from_original(o) for name, o in w["objects"].items()},
            "forbidden": {name: dict(b) for name, b in (w.get("blocks") or {}).items()},
            "tools": data["tools"],
            "goal": _goal_from_original(w["gcond"]),
        }
    except (KeyError, TypeError, IndexError, AttributeError) as exc:
        raise LevelError(f"{source}: not a Virtual Tools level file (missing or malformed {exc})") from None
    return parse_level(converted, source)


def to_original(level: Level) -> dict[str, Any]:
    """The level in the original game's format (round trip of ``from_original``)."""
    data = level.model_dump(mode="json")
    objects: dict[str, Any] = {}
    for name, obj in data["objects"].items():
        out: dict[str, Any] = {}
        for key, value in obj.items():
            if value is None and key in ("density", "friction", "elasticity", "color"):
                continue
            if key == "velocity" and value == [0.0, 0.0]:
                continue
            out[_ORIGINAL_NAMES.get(key, key)] = value
        objects[name] = out
    g = data["goal"]
    if g["type"] == "SpecificInGoal":
        gcond = {"type": g["type"], "goal": g["goal"], "obj": g["object"], "duration": g["duration"]}
    elif g["type"] == "ManyInGoal":
        gcond = {"type": g["type"], "objlist": g["objects"], "goal": g["goal"], "duration": g["duration"]}
    elif g["type"] == "AnyInGoal":
        gcond = {"type": g["type"], "goal": g["goal"], "obj": "-", "exclusions": g["exclude"], "duration": g["duration"]}
    else:
        gcond = {"type": g["type"], "goal": g["objects"][0], "obj": g["objects"][1], "duration": g["duration"]}
    defaults = dict(data["defaults"])
    defaults["bk_color"] = data["world"]["background"]
    return {
        "world": {
            "dims": [data["world"]["width"], data["world"]["height"]],
            "bts": 0.01,
            "gravity": data["world"]["gravity"],
            "defaults": defaults,
            "objects": objects,
            "blocks": {name: {"color": b["color"], "vertices": b["vertices"]} for name, b in data["forbidden"].items()},
            "constraints": {},
            "gcond": gcond,
        },
        "tools": data["tools"],
        "toolNames": list(data["tools"]),
        "sucText": data["instruction"],
    }


def import_file(path: str | Path) -> Level:
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise LevelError(f"{p}: cannot read as JSON: {exc}") from None
    if not isinstance(data, dict):
        raise LevelError(f"{p}: not a Virtual Tools level file (top level is not an object)")
    return from_original(data, p.stem, str(p))
