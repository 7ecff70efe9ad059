"""Small levels built for the browser tests: every object type, tools of several shapes.

They are vtlab's own (no coordinates of the original game). The reference solutions were found
by a grid search with `game.simulate`; `test_levels.py` checks that they still solve (and that
doing nothing, or FAILING_PLACEMENT, does not), so an engine change cannot silently turn a
"solved" step of the end-to-end test into a failed one.
"""

from __future__ import annotations

from typing import Any

from game.level import Level, parse_level

WALLS: dict[str, Any] = {
    "_LeftWall": {"type": "Poly", "vertices": [[0, 0], [0, 600], [10, 600], [10, 0]], "density": 0},
    "_RightWall": {"type": "Poly", "vertices": [[590, 0], [590, 600], [600, 600], [600, 0]], "density": 0},
    "_Ground": {"type": "Poly", "vertices": [[0, 0], [0, 10], [600, 10], [600, 0]], "density": 0},
}

TOOLS: dict[str, Any] = {
    "obj1": [[[-40, -10], [-40, 10], [40, 10], [40, -10]]],
    "obj2": [[[-25, -20], [0, 25], [25, -20]]],
    "obj3": [[[-30, -30], [-30, 0], [-10, 0], [-10, -30]], [[-10, -30], [-10, -10], [30, -10], [30, -30]]],
}


def drop_level(level_id: str = "ui_drop") -> Level:
    """A ball on a ledge next to a cup: pushing or dropping a tool on it knocks it in."""
    data = {
        "id": level_id,
        "instruction": "Get the red ball into the green cup",
        "objects": {
            **WALLS,
            "Ledge": {"type": "Poly", "vertices": [[10, 300], [10, 320], [260, 320], [260, 300]], "density": 0},
            "Goal": {
                "type": "Container",
                "points": [[250, 120], [250, 15], [420, 15], [420, 120]],
                "width": 8,
                "density": 0,
                "inner_color": "green",
                "color": "black",
            },
            "Ball": {"type": "Ball", "position": [240, 338], "radius": 18, "color": "red", "density": 1},
        },
        "tools": TOOLS,
        "goal": {"type": "SpecificInGoal", "goal": "Goal", "object": "Ball", "duration": 1},
        "solutions": [{"tool": "obj1", "x": 220, "y": 420, "note": "drop the bar on the ball's left side"}],
    }
    return parse_level(data, level_id)


# a legal placement that solves none of these levels (the tool lands on the floor, far from everything)
FAILING_PLACEMENT = ("obj2", 500.0, 200.0)


def mixed_level(level_id: str = "ui_mixed") -> Level:
    """Every object type: compound, segments (static and moving), a moving cup, a goal polygon, a forbidden region."""
    data = {
        "id": level_id,
        "objects": {
            **WALLS,
            "Ramp": {
                "type": "Compound",
                "density": 0,
                "polys": [[[60, 200], [60, 260], [200, 200]], [[200, 200], [60, 260], [200, 230]]],
            },
            "Rail": {"type": "Segment", "p1": [250, 400], "p2": [420, 460], "width": 12, "density": 0},
            "Stick": {"type": "Segment", "p1": [300, 150], "p2": [360, 210], "width": 6, "color": "blue"},
            "Cup": {
                "type": "Container",
                "points": [[440, 300], [450, 240], [540, 240], [550, 300]],
                "width": 10,
                "color": "blue",
                "density": 1,
            },
            "Block": {"type": "Poly", "vertices": [[120, 30], [120, 90], [170, 90], [170, 30]], "color": "blue"},
            "Ball": {"type": "Ball", "position": [130, 290], "radius": 15, "color": "red"},
            "Floor": {"type": "Goal", "vertices": [[400, 10], [400, 40], [590, 40], [590, 10]], "color": "green"},
        },
        "forbidden": {"Blocker": {"vertices": [[250, 500], [250, 590], [450, 590], [450, 500]]}},
        "tools": TOOLS,
        "goal": {"type": "SpecificInGoal", "goal": "Floor", "object": "Ball", "duration": 1},
    }
    return parse_level(data, level_id)


def practice_level(level_id: str = "ui_practice") -> Level:
    """The practice level of the end-to-end experiment: nudge the ball off a ledge onto the green floor."""
    data = {
        "id": level_id,
        "instruction": "Practice: get the red ball into the green goal",
        "objects": {
            **WALLS,
            "Ledge": {"type": "Poly", "vertices": [[10, 200], [10, 220], [200, 220], [200, 200]], "density": 0},
            "Ball": {"type": "Ball", "position": [185, 235], "radius": 15, "color": "red"},
            "Floor": {"type": "Goal", "vertices": [[200, 10], [200, 30], [590, 30], [590, 10]], "color": "green"},
        },
        "tools": TOOLS,
        "goal": {"type": "SpecificInGoal", "goal": "Floor", "object": "Ball", "duration": 0.5},
        "solutions": [{"tool": "obj1", "x": 140, "y": 420, "note": "drop the bar on the ball's left side"}],
    }
    return parse_level(data, level_id)


def pair_level() -> Level:
    """A second member for a pair with ui_mixed (the dashboard's pair balance)."""
    return drop_level("ui_drop_b")


def all_levels() -> list[Level]:
    return [drop_level(), mixed_level(), practice_level()]
