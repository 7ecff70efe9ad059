"""ORIGINAL_ENGINE against the original engine: runs of vtlab's own levels recorded in chipmunk-js 6.1.2.

The runs were made by benchmarks/reference/make_reference_runs.py (node and the npm package
chipmunk 6.1.2); the test needs neither. CHIPMUNK7_CONTACTS is checked to differ, so the comparison
can tell the engines apart.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from game import Level, Placement, load_level, simulate
from game.settings import CHIPMUNK7_CONTACTS, ORIGINAL_ENGINE, WorldSettings

ROOT = Path(__file__).resolve().parents[2]
RUNS: list[dict[str, Any]] = json.loads((Path(__file__).parent / "data" / "original_engine_runs.json").read_text())["runs"]
FULL_RUN = ORIGINAL_ENGINE.with_(stop_on_success=False)
TOLERANCE = 1e-6  # world units / radians; the engines agree to about 1e-9 over a whole run


def differences(run: dict[str, Any], settings: WorldSettings,
                level: Level | None = None) -> tuple[dict[int, float], float | None]:
    """Largest pose difference per recorded frame, and vtlab's success time (on vtlab's level of the run's
    name unless ``level`` is given)."""
    if level is None:
        level = load_level(ROOT / "levels" / f"{run['level']}.json")
        assert level.content_hash == run["content_hash"], (
            f"levels/{run['level']}.json changed since its original-engine runs were recorded: "
            "re-run benchmarks/reference/make_reference_runs.py")
    result = simulate(level, Placement(run["tool"], run["x"], run["y"]), settings=settings, record_every=1,
                      check_legality=False)  # as the original engine runs whatever it is given
    assert result.trajectory is not None
    worst: dict[int, float] = {}
    for name, ref in run["poses"].items():
        mine = result.trajectory.poses[name]
        for frame, (rx, ry, ra) in zip(run["frames"], ref, strict=True):
            x, y, a = mine[frame]
            worst[frame] = max(worst.get(frame, 0.0), abs(x - rx), abs(y - ry), abs(a - ra))
    return worst, result.success_time


_RUNS_DONE: dict[int, tuple[dict[int, float], float | None]] = {}


def faithful(index: int) -> tuple[dict[int, float], float | None]:
    """ORIGINAL_ENGINE's differences on run ``index``, computed once for both tests."""
    if index not in _RUNS_DONE:
        _RUNS_DONE[index] = differences(RUNS[index], FULL_RUN)
    return _RUNS_DONE[index]


@pytest.mark.parametrize("index", range(len(RUNS)),
                         ids=[f"{r['level']}-{r['tool']}-{r['x']:g}-{r['y']:g}" for r in RUNS])
def test_the_original_engine_reaches_the_original_outcome_and_follows_it_for_three_seconds(index: int) -> None:
    run = RUNS[index]
    worst, success_time = faithful(index)
    assert max(d for frame, d in worst.items() if frame <= 30) < TOLERANCE
    if run["success_time"] is None:
        assert success_time is None
    else:
        assert success_time == pytest.approx(run["success_time"], abs=1e-9)


def test_the_original_engine_follows_the_original_for_the_whole_run_almost_always() -> None:
    """The engines agree to about 1e-12 (JavaScript's and C's rounding differ in the last bits), so
    over 20 s a run can part where the original's tree re-indexes a nearly still body on a
    last-bit difference; most runs never do."""
    whole = [max(faithful(i)[0].values()) < TOLERANCE for i in range(len(RUNS))]
    assert sum(whole) >= 0.8 * len(RUNS)


def test_the_fast_engine_is_told_apart() -> None:
    """CHIPMUNK7_CONTACTS (Chipmunk 7's own contacts) leaves the original's trajectories in most runs."""
    differs = sum(max(differences(run, CHIPMUNK7_CONTACTS.with_(stop_on_success=False))[0].values()) > TOLERANCE
                  for run in RUNS[::4])
    assert differs >= len(RUNS[::4]) // 2
