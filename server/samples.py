"""Synthetic levels and experiments for tests, benchmarks and smoke runs.

These are deliberately trivial (a ball resting on the floor, a goal region beside it, the goal met by *any*
object), so that a tool dropped above the goal solves the level and one dropped elsewhere does not, whatever
vtlab's designed levels look like. They are never part of a real experiment.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from game.level import Level, parse_level, write_level

SOLVING = (450.0, 300.0)  # above the goal: the tool falls in
MISSING = (100.0, 300.0)  # left of the ball: nothing reaches the goal
ILLEGAL = (450.0, 60.0)  # inside the goal region


def sample_level(level_id: str, ball_x: float = 250.0) -> Level:
    """A level solved by dropping any tool above x=450, y>130."""
    data: dict[str, Any] = {
        "id": level_id,
        "objects": {
            "Floor": {"type": "Poly", "vertices": [[0, 0], [600, 0], [600, 20], [0, 20]], "density": 0},
            "Ball": {"type": "Ball", "position": [ball_x, 40], "radius": 20, "color": "red"},
            "Goal": {"type": "Goal", "vertices": [[400, 21], [500, 21], [500, 120], [400, 120]], "color": "green"},
        },
        "tools": {
            "obj1": [[[-10, -10], [10, -10], [10, 10], [-10, 10]]],
            "obj2": [[[-20, -5], [20, -5], [20, 5], [-20, 5]]],
            "obj3": [[[-12, -10], [12, -10], [0, 12]]],
        },
        "goal": {"type": "AnyInGoal", "goal": "Goal", "exclude": [], "duration": 1.0},
        "solutions": [{"tool": "obj1", "x": SOLVING[0], "y": SOLVING[1], "note": "drop it in"}],
    }
    return parse_level(data, f"<sample {level_id}>")


def write_sample_experiment(
    directory: Path,
    *,
    experiment_id: str = "sample",
    practice: str | None = "P",
    levels: tuple[str, ...] = ("U1", "U2"),
    pairs: dict[str, tuple[str, str]] | None = None,
    time_limit_s: float = 120.0,
) -> Path:
    """Write sample levels and an experiment file naming them into ``directory``; return the file's path."""
    pairs = {"Pair1": ("Pair1_A", "Pair1_B")} if pairs is None else pairs
    ids = list(levels) + [m for pair in pairs.values() for m in pair] + ([practice] if practice else [])
    directory.mkdir(parents=True, exist_ok=True)
    for i, level_id in enumerate(ids):
        write_level(sample_level(level_id, ball_x=200.0 + 10 * i), directory / f"{level_id}.json")
    experiment = {
        "id": experiment_id,
        "title": "Sample experiment",
        "consent": "You agree to take part.",
        "instructions": "Get any object into the green goal.",
        "practice": practice,
        "levels": list(levels),
        "pairs": {k: list(v) for k, v in pairs.items()},
        "time_limit_s": time_limit_s,
        "completion_codes": {"completed": "SAMPLE-DONE", "declined": "SAMPLE-NOCONSENT"},
        "redirect_url": "https://app.prolific.com/submissions/complete?cc={code}",
    }
    path = directory / "experiments" / f"{experiment_id}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(experiment, sort_keys=False), encoding="utf-8")
    return path
