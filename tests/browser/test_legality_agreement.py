"""The browser's legality check (static/js/geometry.js) agrees with the server's (game.legality).

For each level and tool, a grid of placements is judged by `game.legality.check_placement` (pymunk
shape queries) and by the JS module run under node. Exact ties — a tool that just touches a shape,
where pymunk's contact generation and floating point may go either way — are excluded: a placement
whose JS clearance is within TIE_BAND of zero is not compared. Everything else must agree, with one
documented exception: Chipmunk's GJK (inside pymunk's shape query) sometimes reports a contact between
shapes that are clearly apart when their edges are exactly collinear or a vertex lines up exactly
(e.g. a tool whose bottom edge lies on the line of a block's top edge, 17 units to its side). Such a
report is self-contradictory — the contact's two points are farther apart than its stated distance —
and `_false_contact` recognises it from pymunk's own numbers. Those cases are counted, not excused
silently: the test fails if there are more than a handful, and every other disagreement fails it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import pymunk
import pytest

from game.legality import _scene, check_placement
from game.level import Level
from game.world import tool_polygons
from tests.browser import levels as ui_levels

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(__file__).with_name("legality_verdicts.mjs")
VT_LEVELS = ROOT.parent / "shared" / "vt-levels"
TIE_BAND = 1e-6


def _grid(step: int, odd_step: int) -> list[tuple[float, float]]:
    """A lattice on round coordinates (they hit the round numbers of level files: many exact touches)
    plus an offset lattice of fractional points, as real clicks are."""
    grid: list[tuple[float, float]] = [(x, y) for x in range(5, 600, step) for y in range(5, 600, step)]
    grid += [(x + 0.37, y + 0.61) for x in range(0, 600, odd_step) for y in range(0, 600, odd_step)]
    return grid


# check_placement hashes the level on every call (~0.5 ms), so the 30 original levels get a coarser grid
FINE = _grid(15, 29)
COARSE = _grid(50, 61)


def _false_contact(level: Level, tool: str, x: float, y: float) -> bool:
    """True when every contact pymunk reports for this placement contradicts itself (see module doc)."""
    world = _scene(level)
    probe_body = pymunk.Body(body_type=pymunk.Body.STATIC)
    for poly in tool_polygons(level, tool, x, y):
        probe = pymunk.Poly(probe_body, poly)
        probe.sensor = True
        probe.cache_bb()
        for info in world.space.shape_query(probe):
            points = info.contact_point_set.points
            if not points or any(abs(math.dist(c.point_a, c.point_b) - abs(c.distance)) <= 1e-6 for c in points):
                return False
    return True


def _node() -> str:
    node = shutil.which("node")
    if node is None:
        if os.environ.get("CI") == "true":
            pytest.fail("node is not installed; the JS legality check cannot be tested")
        pytest.skip("node is not installed")
    return node


def _original_levels() -> list[Level]:
    from game.original import import_file

    found = sorted((VT_LEVELS / "Original").glob("*.json")) + sorted((VT_LEVELS / "Validation").glob("*.json"))
    return [import_file(p) for p in found]


def _agreement(
    levels: list[Level], grid: list[tuple[float, float]], tmp_path: Path
) -> tuple[int, int, list[str], list[str]]:
    """(compared, ties, disagreements, pymunk false contacts) over the grid for every level and tool."""
    cases = [{"level": lv.public_dict(), "tool": tool, "points": grid} for lv in levels for tool in lv.tools]
    path = tmp_path / "cases.json"
    path.write_text(json.dumps({"cases": cases}), encoding="utf-8")
    proc = subprocess.run([_node(), str(SCRIPT), str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    verdicts = json.loads(proc.stdout)
    compared = ties = 0
    disagreements: list[str] = []
    false_contacts: list[str] = []
    i = 0
    for lv in levels:
        for tool in lv.tools:
            for (x, y), (js_legal, clearance) in zip(grid, verdicts[i], strict=True):
                if abs(clearance) <= TIE_BAND:
                    ties += 1
                    continue
                compared += 1
                py = check_placement(lv, tool, x, y)
                if py.legal == js_legal:
                    continue
                where = f"{lv.id} {tool} ({x}, {y}): python {py.legal} ({py.reason}), js {js_legal} (clearance {clearance:.3g})"
                if js_legal and _false_contact(lv, tool, x, y):
                    false_contacts.append(where)
                else:
                    disagreements.append(where)
            i += 1
    return compared, ties, disagreements, false_contacts


def test_js_legality_agrees_on_vtlab_test_levels(tmp_path: Path) -> None:
    levels = ui_levels.all_levels()
    compared, ties, bad, false_contacts = _agreement(levels, FINE, tmp_path)
    assert not bad, f"{len(bad)} disagreements of {compared}:\n" + "\n".join(bad[:20])
    assert len(false_contacts) <= 5, "\n".join(false_contacts)
    assert compared > 0.9 * len(levels) * 3 * len(FINE)


@pytest.mark.slow
def test_js_legality_agrees_on_original_levels(tmp_path: Path) -> None:
    if not (VT_LEVELS / "Original").is_dir():
        pytest.skip(f"the original level files are not at {VT_LEVELS} (third-party data, not in the repository)")
    levels = _original_levels()
    compared, ties, bad, false_contacts = _agreement(levels, COARSE, tmp_path)
    assert not bad, f"{len(bad)} disagreements of {compared} (ties excluded: {ties}):\n" + "\n".join(bad[:20])
    # a known pymunk quirk, rare (25 of 425,000 placements on a finer grid); many would mean a new problem
    assert len(false_contacts) <= max(5, compared // 5000), "\n".join(false_contacts[:20])
