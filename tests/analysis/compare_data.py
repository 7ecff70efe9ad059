"""A small synthetic data set for the comparison tests, with its level values worked out by hand.

People (3 participants x 3 levels), "S" = successful placement, "-" = failed placement:

    level A: p1 - - S (3, solved)   p2 S (1, solved)        p3 - - - - (4, never solved)
    level B: p1 12x- S (13, solved) p2 - S (2, solved)      p3 S (1, solved)
    level C: p1 - S (2, solved)     p2 10x- (10, unsolved)  p3 S (1, solved)

Model runs (TotalAttempts; 11 = unsolved, counted as 10 attempts):

    level A: 2, 11, 5          level B: 1, 3          level C: 4, 11, 11, 1
"""

from __future__ import annotations

import csv
from fractions import Fraction as F
from pathlib import Path

HUMAN = {
    "A": {"p1": "--S", "p2": "S", "p3": "----"},
    "B": {"p1": "-" * 12 + "S", "p2": "-S", "p3": "S"},
    "C": {"p1": "-S", "p2": "-" * 10, "p3": "S"},
}
MODEL = {"A": [2, 11, 5], "B": [1, 3], "C": [4, 11, 11, 1]}

# hand-computed level values
HUMAN_ATTEMPTS = {"A": F(3 + 1 + 4, 3), "B": F(13 + 2 + 1, 3), "C": F(2 + 10 + 1, 3)}
HUMAN_ACCURACY = {"A": F(2, 3), "B": F(1), "C": F(2, 3)}
HUMAN_WITHIN10 = {"A": F(2, 3), "B": F(2, 3), "C": F(2, 3)}  # p1 on B needed 13
MODEL_ATTEMPTS = {"A": F(2 + 10 + 5, 3), "B": F(1 + 3, 2), "C": F(4 + 10 + 10 + 1, 4)}
MODEL_ACCURACY = {"A": F(2, 3), "B": F(1), "C": F(2, 4)}

HUMAN_HEADER = [
    "ID",
    "Trial",
    "AttemptNum",
    "Tool",
    "PosX",
    "PosY",
    "Time",
    "SuccessTrial",
    "TrialOrder",
    "SuccessPlace",
]
MODEL_HEADER = ["Trial", "Idx", "AttemptNum", "TotalAttempts", "Tool", "PosX", "PosY"]


def human_rows(extra: bool = False) -> list[dict[str, object]]:
    """One dict per placement, written in a shuffled-looking order (last attempt first)."""
    rows: list[dict[str, object]] = []
    for order, (level, people) in enumerate(HUMAN.items()):
        for pid, seq in people.items():
            solved = "S" in seq
            for k in reversed(range(len(seq))):
                row: dict[str, object] = {
                    "ID": pid,
                    "Trial": level,
                    "AttemptNum": k,
                    "Tool": f"obj{k % 3 + 1}",
                    "PosX": 100.0 + 10 * k,
                    "PosY": 300.0 + order,
                    "Time": 1500 * (k + 1),
                    "SuccessTrial": solved,
                    "TrialOrder": order,
                    "SuccessPlace": seq[k] == "S",
                }
                if extra:  # vtlab's export: the same ten columns first, then its own
                    row.update({"level_hash": "abc", "engine": "1"})
                rows.append(row)
    return rows


def model_rows(variant: str | None = None) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    for level, totals in MODEL.items():
        for idx, total in enumerate(totals):
            for k in range(min(total, 10)):
                row: dict[str, object] = {
                    "Trial": level,
                    "Idx": idx,
                    "AttemptNum": k,
                    "TotalAttempts": total,
                    "Tool": f"obj{k % 3 + 1}",
                    "PosX": 200.0 + k,
                    "PosY": 250.0 - k,
                }
                if variant is not None:
                    row.update(
                        {"variant": variant, "seed": 7, "success": total <= 10 and k == total - 1, "reward": 0.5}
                    )
                rows.append(row)
    return rows


def write_csv(path: Path, rows: list[dict[str, object]], header: list[str] | None = None) -> Path:
    columns = header or list(rows[0])
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return path


def write_human(path: Path, extra: bool = False) -> Path:
    rows = human_rows(extra)
    return write_csv(path, rows, None if extra else HUMAN_HEADER)


def write_model(path: Path, variant: str | None = None) -> Path:
    return write_csv(path, model_rows(variant))


def ball_level(level_id: str) -> dict[str, object]:
    """A ball on a shelf above a goal on the floor, walls around (built here, no level library needed)."""
    wall = {"type": "Poly", "density": 0}
    return {
        "id": level_id,
        "objects": {
            "Floor": {**wall, "vertices": [[0, 0], [0, 10], [600, 10], [600, 0]]},
            "Left": {**wall, "vertices": [[0, 0], [0, 600], [10, 600], [10, 0]]},
            "Ball": {"type": "Ball", "color": "red", "position": [300, 400], "radius": 20},
            "Shelf": {**wall, "vertices": [[250, 360], [250, 370], [350, 370], [350, 360]]},
            "Goal": {"type": "Goal", "color": "green", "vertices": [[450, 10], [450, 60], [550, 60], [550, 10]]},
        },
        "tools": {
            "obj1": [[[-10, -10], [-10, 10], [10, 10], [10, -10]]],
            "obj2": [[[-30, -5], [-30, 5], [30, 5], [30, -5]]],
            "obj3": [[[-10, 0], [10, 0], [0, 15]]],
        },
        "goal": {"type": "SpecificInGoal", "goal": "Goal", "object": "Ball", "duration": 1},
    }
