"""ORIGINAL_ENGINE against the original engine on the original game's own level files: the 20 original and the
10 validation levels of ../shared/vt-levels, a grid of placements on each and the validation placements whose
recorded outcome vtlab does not reproduce, recorded in chipmunk-js 6.1.2 by
``benchmarks/reference/make_reference_runs.py --shared``. Skipped where the (third-party) level files are absent.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from game.level import Level
from game.original import import_file
from tests.game.test_original_engine import FULL_RUN, TOLERANCE, differences

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "vt-levels"
RUNS: list[dict[str, Any]] = json.loads(
    (Path(__file__).parent / "data" / "original_engine_runs_shared.json").read_text())["runs"]
pytestmark = pytest.mark.skipif(not SHARED.is_dir(), reason="the original game's level files are not here")
_LEVELS: dict[str, Level] = {}
_DONE: dict[int, tuple[dict[int, float], float | None]] = {}


def shared_level(run: dict[str, Any]) -> Level:
    key = f"{run['folder']}/{run['level']}"
    if key not in _LEVELS:
        _LEVELS[key] = import_file(SHARED / run["folder"] / f"{run['level']}.json")
    level = _LEVELS[key]
    assert level.content_hash == run["content_hash"], (
        f"{key} (or its import) changed since its runs were recorded: re-run "
        "benchmarks/reference/make_reference_runs.py --shared")
    return level


def run_differences(index: int) -> tuple[dict[int, float], float | None]:
    if index not in _DONE:
        _DONE[index] = differences(RUNS[index], FULL_RUN, shared_level(RUNS[index]))
    return _DONE[index]


@pytest.mark.parametrize("index", range(len(RUNS)),
                         ids=[f"{r['folder']}-{r['level']}-{r['tool']}-{r['x']:g}-{r['y']:g}" for r in RUNS])
def test_the_original_engine_reaches_the_original_outcome_on_the_original_files(index: int) -> None:
    run = RUNS[index]
    worst, success_time = run_differences(index)
    assert max(d for frame, d in worst.items() if frame <= 30) < TOLERANCE
    if run["success_time"] is None:
        assert success_time is None
    else:
        assert success_time == pytest.approx(run["success_time"], abs=1e-9)


def test_the_original_engine_follows_the_original_files_for_the_whole_run_almost_always() -> None:
    whole = [max(run_differences(i)[0].values()) < TOLERANCE for i in range(len(RUNS))]
    assert sum(whole) >= 0.8 * len(RUNS)
