"""``vtlab analysis replay``: agreement of re-simulated placements with recorded outcomes."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pytest

from analysis.replay import read_attempts, replay
from game import Placement, parse_level, simulate
from game.level import Level, load_levels, write_level
from game.original import is_original_format, to_original
from vtlab.cli import main

HEADER = ["ID", "Trial", "AttemptNum", "Tool", "PosX", "PosY", "Time", "SuccessTrial", "TrialOrder", "SuccessPlace"]
WALLS = {
    "_LeftWall": {"type": "Poly", "density": 0, "vertices": [[-1, -1], [-1, 601], [1, 601], [1, -1]]},
    "_BottomWall": {"type": "Poly", "density": 0, "vertices": [[-1, -1], [-1, 1], [601, 1], [601, -1]]},
    "_RightWall": {"type": "Poly", "density": 0, "vertices": [[599, -1], [599, 601], [601, 601], [601, -1]]},
}


def make_level(level_id: str) -> Level:
    """A ball on a table: knock it off the left edge into a cup."""
    return parse_level({
        "id": level_id,
        "objects": {
            **WALLS,
            "Table": {"type": "Poly", "density": 0, "vertices": [[200, 1], [200, 200], [580, 200], [580, 1]]},
            "Ball": {"type": "Ball", "density": 1, "position": [230, 216], "radius": 15},
            "Cup": {"type": "Container", "density": 0, "points": [[40, 120], [50, 5], [150, 5], [160, 120]],
                    "width": 8},
        },
        "tools": {"obj1": [[[-20, -20], [-20, 20], [20, 20], [20, -20]]],
                  "obj2": [[[-40, -5], [-40, 5], [40, 5], [40, -5]]],
                  "obj3": [[[-20, 10], [20, 10], [0, -10]]]},
        "goal": {"type": "SpecificInGoal", "goal": "Cup", "object": "Ball", "duration": 1},
    })


PLACEMENTS = [("obj1", 254, 400), ("obj1", 262, 400), ("obj2", 278, 400), ("obj3", 500, 500), ("obj1", 450, 300)]


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("replay")
    vt_dir, orig_dir = root / "vtlab", root / "original"
    vt_dir.mkdir()
    orig_dir.mkdir()
    a, b = make_level("LevelA"), make_level("LevelB")
    write_level(a, vt_dir / "LevelA.json")
    (orig_dir / "LevelB.json").write_text(json.dumps(to_original(b)), encoding="utf-8")
    outcomes = {p: simulate(a, Placement(*p), record_every=0).solved for p in PLACEMENTS}
    assert any(outcomes.values()) and not all(outcomes.values())  # the sample has both kinds
    rows: list[list[Any]] = []
    for lv in ("LevelA", "LevelB"):
        for i, (tool, x, y) in enumerate(PLACEMENTS):
            rows.append(["S1", lv, i, tool, x, y, 1000, True, 1, outcomes[(tool, x, y)]])
    rows[0][-1] = not rows[0][-1]  # one recorded outcome the engine disagrees with
    bad = [
        ["S2", "LevelA", 9, "obj1", "abc", 300, 1, True, 1, False],  # PosX not a number
        ["S2", "LevelA", 9, "obj1", 300, 300, 1, True, 1, "maybe"],  # SuccessPlace unreadable
        ["S2", "", 9, "obj1", 300, 300, 1, True, 1, False],  # no level
        ["S2", "LevelA", 9, "obj1", "nan", 300, 1, True, 1, False],  # not finite
    ]
    unknown = [["S3", "Elsewhere", 0, "obj1", 300, 300, 1, True, 1, True]]
    path = root / "attempts.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(HEADER)
        w.writerows(rows[:3] + bad + rows[3:] + unknown)
    return {"csv": path, "vt": vt_dir, "orig": orig_dir, "n": len(rows)}


def test_reads_rows_and_reports_malformed_ones(data: dict[str, Any]) -> None:
    attempts, malformed = read_attempts(data["csv"])
    assert len(attempts) == data["n"] + 1  # + the unknown-level row
    assert [m.line for m in malformed] == [5, 6, 7, 8]
    assert "PosX" in malformed[0].problem and "SuccessPlace" in malformed[1].problem


def test_levels_in_both_formats_are_detected_by_content(data: dict[str, Any]) -> None:
    assert is_original_format(json.loads((data["orig"] / "LevelB.json").read_text()))
    assert not is_original_format(json.loads((data["vt"] / "LevelA.json").read_text()))
    problems: list[str] = []
    levels = load_levels(data["vt"], data["orig"], data["csv"].parent / "missing", problems=problems)
    assert set(levels) == {"LevelA", "LevelB"}
    assert problems and "not a folder" in problems[0]


@pytest.mark.parametrize("workers", [1, 2])
def test_agreement_per_level_and_in_total(data: dict[str, Any], workers: int) -> None:
    attempts, _ = read_attempts(data["csv"])
    levels = load_levels(data["vt"], data["orig"])
    report = replay(attempts, levels, workers=workers)
    n = len(PLACEMENTS)
    assert (report.levels["LevelA"].n, report.levels["LevelA"].agree) == (n, n - 1)
    assert (report.levels["LevelB"].n, report.levels["LevelB"].agree) == (n, n)
    assert (report.total.n, report.total.agree) == (2 * n, 2 * n - 1)
    assert report.unknown_levels == {"Elsewhere": 1}
    assert len(report.disagreements) == 1 and report.disagreements[0]["level"] == "LevelA"


def test_command_prints_json(data: dict[str, Any], capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["analysis", "replay", "--attempts", str(data["csv"]), "--levels", str(data["vt"]),
                 "--levels", str(data["orig"]), "--json", "--workers", "1"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    n = len(PLACEMENTS)
    assert out["levels"]["LevelA"] == {"n": n, "agree": n - 1, "rate": (n - 1) / n}
    assert out["total"] == {"n": 2 * n, "agree": 2 * n - 1, "rate": (2 * n - 1) / (2 * n)}
    assert out["unknown_levels"] == {"Elsewhere": 1}
    assert len(out["malformed"]) == 4


def test_command_prints_a_table(data: dict[str, Any], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analysis", "replay", "--attempts", str(data["csv"]), "--levels", str(data["vt"]),
                 "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "LevelA" in out and "TOTAL" in out and "Elsewhere" in out and "malformed rows: 4" in out


def test_bad_inputs_are_one_line_errors(tmp_path: Path, data: dict[str, Any], capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    assert main(["analysis", "replay", "--attempts", str(bad), "--levels", str(data["vt"])]) == 2
    assert "missing column" in capsys.readouterr().err
    assert main(["analysis", "replay", "--attempts", str(tmp_path / "none.csv"), "--levels", str(data["vt"])]) == 2
    assert main(["analysis", "replay", "--attempts", str(data["csv"]), "--levels", str(tmp_path)]) == 2
    assert "no usable level" in capsys.readouterr().err


def test_engine_settings_can_be_changed(data: dict[str, Any], capsys: pytest.CaptureFixture[str]) -> None:
    args = ["analysis", "replay", "--attempts", str(data["csv"]), "--levels", str(data["vt"]), "--workers", "1", "--json"]
    assert main(args + ["--set", "original_narrow_phase=false", "--set", "max_time=20"]) == 0
    assert json.loads(capsys.readouterr().out)["total"]["n"] == len(PLACEMENTS)
    assert main(args + ["--set", "no_such_setting=1"]) == 2
    assert "settings are" in capsys.readouterr().err
    assert main(args + ["--set", "frame"]) == 2


def test_a_refused_placement_counts_as_the_failure_the_original_game_recorded(tmp_path: Path) -> None:
    """A placement vtlab's legality check refuses counts as refused (a failure), as the original game counted
    the published ones; --simulate-illegal simulates it anyway (here it would solve)."""
    level = make_level("LevelA")
    place = Placement("obj1", 220, 205)  # overlaps the table; simulated anyway it knocks the ball into the cup
    assert simulate(level, place).outcome.value == "illegal"
    assert simulate(level, place, check_legality=False).solved
    path = tmp_path / "attempts.csv"
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(HEADER)
        w.writerow(["S1", "LevelA", 0, "obj1", 220, 205, 0, False, 0, False])
    attempts, _ = read_attempts(path)
    refused = replay(attempts, {"LevelA": level})
    assert (refused.total.agree, refused.total.illegal, refused.total.false_success) == (1, 1, 0)
    simulated = replay(attempts, {"LevelA": level}, simulate_illegal=True)
    assert (simulated.total.agree, simulated.total.illegal, simulated.total.false_success) == (0, 1, 1)
