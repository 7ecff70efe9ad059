"""Small levels built in the tests (vtlab's own geometry), for generator and environment tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from game.level import Level, load_level, parse_level

LEVELS_DIR = Path(__file__).resolve().parents[2] / "levels"


def _box(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[x0, y0], [x0, y1], [x1, y1], [x1, y0]]


def walls() -> dict[str, Any]:
    return {
        "_Floor": {"type": "Poly", "density": 0, "vertices": _box(-1, -1, 601, 1)},
        "_Left": {"type": "Poly", "density": 0, "vertices": _box(-1, -1, 1, 601)},
        "_Right": {"type": "Poly", "density": 0, "vertices": _box(599, -1, 601, 601)},
        "_Top": {"type": "Poly", "density": 0, "vertices": _box(-1, 599, 601, 601)},
    }


def push_level(level_id: str = "PushTest") -> Level:
    """A ball resting near the left end of a low table, a cup on the floor to its left."""
    objects = walls() | {
        "Bench": {"type": "Poly", "density": 0, "vertices": _box(300, 1, 520, 160)},
        "Cup": {"type": "Container", "density": 0, "width": 8, "points": [[170, 90], [170, 1], [260, 1], [260, 90]]},
        "Ball": {"type": "Ball", "density": 1, "color": "red", "position": [350, 175], "radius": 15},
    }
    data = {
        "id": level_id,
        "objects": objects,
        "tools": {
            "wedge": [[[-30, 15], [30, 15], [30, -15]]],
            "square": [[[-20, -20], [-20, 20], [20, 20], [20, -20]]],
            "bar": [[[-40, -5], [-40, 5], [40, 5], [40, -5]]],
        },
        "goal": {"type": "SpecificInGoal", "goal": "Cup", "object": "Ball", "duration": 1.0},
        "solutions": [{"tool": "square", "x": 370, "y": 260}],
    }
    return parse_level(data, f"<{level_id}>")


def real_level(name: str) -> Level:
    """vtlab's own level ``levels/<name>.json``; skips the test while that file does not exist."""
    path = LEVELS_DIR / f"{name}.json"
    if not path.exists():
        pytest.skip(f"{path} does not exist yet (vtlab's level library is designed separately)")
    return load_level(path)
