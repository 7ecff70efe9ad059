"""The browser tests' own levels still behave as the end-to-end test assumes."""

from __future__ import annotations

from game.legality import check_placement
from game.simulate import Placement, simulate
from tests.browser import levels


def test_reference_solutions_solve_and_the_failing_placement_fails() -> None:
    for level in (levels.drop_level(), levels.practice_level()):
        assert level.solutions, level.id
        sol = level.solutions[0]
        assert simulate(level, Placement(sol.tool, sol.x, sol.y), record_every=0).solved, level.id
        assert not simulate(level, None, record_every=0).solved, f"{level.id} solves itself"
        tool, x, y = levels.FAILING_PLACEMENT
        assert check_placement(level, tool, x, y).legal
        assert not simulate(level, Placement(tool, x, y), record_every=0).solved, level.id
