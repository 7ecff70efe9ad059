"""Small levels built in code for the model tests, so they never depend on the level library."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from threadpoolctl import threadpool_limits

from analysis.model.params import ModelParams
from game.level import Level, parse_level

_WALLS: dict[str, Any] = {
    "_Left": {"type": "Poly", "density": 0, "vertices": [[-1, -1], [-1, 601], [1, 601], [1, -1]]},
    "_Floor": {"type": "Poly", "density": 0, "vertices": [[-1, -1], [-1, 1], [601, 1], [601, -1]]},
    "_Right": {"type": "Poly", "density": 0, "vertices": [[599, -1], [599, 601], [601, 601], [601, -1]]},
    "_Top": {"type": "Poly", "density": 0, "vertices": [[-1, 599], [-1, 601], [601, 601], [601, 599]]},
}
_TOOLS = {
    "box": [[[-20, -20], [-20, 20], [20, 20], [20, -20]]],
    "bar": [[[-40, -6], [-40, 6], [40, 6], [40, -6]]],
    "wedge": [[[-20, 10], [20, 10], [0, -10]]],
}


def push_level_dict(ball_x: float = 240.0, level_id: str = "PushBall", block: bool = True) -> dict[str, Any]:
    """A ball on a table just right of its left edge; knock it off into the goal on the floor below.

    ``block`` adds a second movable object far from the ball, a distraction for the object prior.
    """
    data: dict[str, Any] = {
        "id": level_id,
        "objects": {
            **_WALLS,
            "Table": {"type": "Poly", "density": 0, "vertices": [[200, 1], [200, 250], [560, 250], [560, 1]]},
            "Ball": {"type": "Ball", "color": "red", "density": 1, "position": [ball_x, 266], "radius": 15},
            "Block": {"type": "Poly", "density": 1, "vertices": [[470, 250], [470, 290], [500, 290], [500, 250]]},
            "Goal": {"type": "Goal", "color": "green", "vertices": [[10, 2], [10, 60], [190, 60], [190, 2]]},
        },
        "tools": _TOOLS,
        "goal": {"type": "SpecificInGoal", "goal": "Goal", "object": "Ball", "duration": 0.5},
    }
    if not block:
        del data["objects"]["Block"]
    return data


def push_level(ball_x: float = 240.0, level_id: str = "PushBall", block: bool = True) -> Level:
    return parse_level(push_level_dict(ball_x, level_id, block), "<test>")


def boxed_level() -> Level:
    """The only movable object sits inside a thick static box: object-prior samples are all illegal."""
    data = push_level_dict()
    data["id"] = "Boxed"
    data["objects"]["Ball"]["position"] = [400, 500]
    data["objects"]["Block"] = {
        "type": "Poly",
        "density": 0,
        "vertices": [[250, 350], [250, 598], [550, 598], [550, 350]],
    }
    data["objects"]["Ball"]["density"] = 1
    # the ball overlaps the static box; it is never simulated in these tests, only used by the prior
    return parse_level(data, "<test>")


def full_level() -> Level:
    """A static slab over the whole scene: no placement is legal anywhere."""
    data = push_level_dict()
    data["id"] = "Full"
    data["objects"] = {
        "Slab": {"type": "Poly", "density": 0, "vertices": [[-5, -5], [-5, 605], [605, 605], [605, -5]]},
        "Ball": {"type": "Ball", "density": 1, "position": [300, 300], "radius": 10},
        "Goal": data["objects"]["Goal"],
    }
    return parse_level(data, "<test>")


def write_levels(folder: Path, *levels: dict[str, Any]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for data in levels:
        (folder / f"{data['id']}.json").write_text(json.dumps(data), encoding="utf-8")
    return folder


# Short runs keep the suite fast: the test level settles within a few seconds.
FAST = ModelParams().with_(settings=ModelParams().settings.with_(max_time=6.0))


@pytest.fixture(autouse=True, scope="module")
def one_blas_thread() -> Iterator[None]:
    """One BLAS thread, as in the model's workers: oversubscribed threads make small GP solves crawl."""
    with threadpool_limits(limits=1):
        yield


def bridge_level() -> Level:
    """A plank on two pillars over the floor, a low ledge under part of it, a ball on the plank."""
    data = push_level_dict(level_id="PlankBridge", block=False)
    data["objects"] = {
        **_WALLS,
        "PillarL": {"type": "Poly", "density": 0, "vertices": [[180, 1], [180, 150], [220, 150], [220, 1]]},
        "PillarR": {"type": "Poly", "density": 0, "vertices": [[380, 1], [380, 150], [420, 150], [420, 1]]},
        "Ledge": {"type": "Poly", "density": 0, "vertices": [[300, 1], [300, 60], [340, 60], [340, 1]]},
        "Plank": {"type": "Poly", "density": 1, "vertices": [[200, 150], [200, 160], [400, 160], [400, 150]]},
        "Ball": {"type": "Ball", "color": "red", "density": 1, "position": [300, 175], "radius": 15},
        "Goal": {"type": "Goal", "color": "green", "vertices": [[450, 2], [450, 60], [590, 60], [590, 2]]},
    }
    return parse_level(data, "<test>")
