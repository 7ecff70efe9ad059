"""Small levels built in code for tests, so tests never depend on the level library's contents."""

from __future__ import annotations

from typing import Any

WALLS: dict[str, Any] = {
    "_LeftWall": {"type": "Poly", "density": 0, "vertices": [[-1, -1], [-1, 601], [1, 601], [1, -1]]},
    "_BottomWall": {"type": "Poly", "density": 0, "vertices": [[-1, -1], [-1, 1], [601, 1], [601, -1]]},
    "_RightWall": {"type": "Poly", "density": 0, "vertices": [[599, -1], [599, 601], [601, 601], [601, -1]]},
    "_TopWall": {"type": "Poly", "density": 0, "vertices": [[-1, 599], [-1, 601], [601, 601], [601, 599]]},
}

BOX = [[-20, -20], [-20, 20], [20, 20], [20, -20]]
BAR = [[-40, -5], [-40, 5], [40, 5], [40, -5]]
WEDGE = [[-20, 10], [20, 10], [0, -10]]


def table_level(**changes: Any) -> dict[str, Any]:
    """A ball resting on a table; knock it off the left edge into a cup on the floor."""
    level: dict[str, Any] = {
        "id": "TestTable",
        "instruction": "Get the red ball into the green cup",
        "objects": {
            **WALLS,
            "Table": {"type": "Poly", "density": 0, "vertices": [[200, 1], [200, 200], [580, 200], [580, 1]]},
            "Ball": {"type": "Ball", "color": "red", "density": 1, "position": [230, 216], "radius": 15},
            "Cup": {
                "type": "Container",
                "density": 0,
                "points": [[40, 120], [50, 5], [150, 5], [160, 120]],
                "width": 8,
                "inner_color": "green",
                "outer_color": "black",
            },
        },
        "tools": {"obj1": [BOX], "obj2": [BAR], "obj3": [WEDGE]},
        "goal": {"type": "SpecificInGoal", "goal": "Cup", "object": "Ball", "duration": 1},
    }
    level.update(changes)
    return level
