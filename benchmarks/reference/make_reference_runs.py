"""Record runs of vtlab's own levels in the original engine (chipmunk-js 6.1.2) for the tests.

    (cd benchmarks/reference && npm ci)
    python benchmarks/reference/make_reference_runs.py [--out tests/game/data/original_engine_runs.json]
    python benchmarks/reference/make_reference_runs.py --shared   # the original game's own level files

Each of vtlab's levels is exported to the original game's format and run by original_engine.js
for its reference solutions and two legal placements of a coarse grid; the JSON keeps, per run,
the level's content hash, the success time and every dynamic body's pose at a few frames.
tests/game/test_original_engine.py checks that game.settings.ORIGINAL_ENGINE reproduces them. Re-run
this after changing a level (the test names the level whose hash no longer matches).

``--shared`` runs the original game's level files in ../shared/vt-levels (Original and Validation) as
they are: a grid of legal placements on each (``--grid`` of them, spread over the level) and the
validation placements in ``EXTRA``, into tests/game/data/original_engine_runs_shared.json (the level
files are third-party and stay where they are; the runs keep only the imported levels' content hashes,
and the test skips when the files are absent).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))

from game.legality import check_placement  # noqa: E402
from game.level import Level, level_files, load_level  # noqa: E402
from game.original import to_original  # noqa: E402

FRAMES = [0, 10, 30, 60, 100, 150, 200]  # 0.1 s frames of 11 sub-steps; 200 = the 20 s limit
OUT = ROOT / "tests" / "game" / "data" / "original_engine_runs.json"
SHARED_OUT = ROOT / "tests" / "game" / "data" / "original_engine_runs_shared.json"
SHARED = ROOT.parent / "shared" / "vt-levels"
# held-out validation placements recorded as failures that vtlab simulates as successes (issue 12)
EXTRA = {"Spiky": [("obj2", 208.0, 395.0)], "Remove": [("obj3", 337.0, 343.0), ("obj2", 328.0, 351.0),
                                                      ("obj2", 327.0, 350.0)], "Shove": [("obj2", 377.0, 99.0)]}


def placements(level: Level) -> list[tuple[str, float, float]]:
    cases = [(s.tool, s.x, s.y) for s in level.solutions]
    grid = [(tool, float(x), float(y)) for y in range(530, 60, -70) for x in range(50, 560, 70) for tool in level.tools
            if check_placement(level, tool, x, y).legal]
    return cases + grid[:: max(1, len(grid) // 2)][:2]


def grid_placements(level: Level, n: int) -> list[tuple[str, float, float]]:
    grid = [(tool, float(x), float(y)) for y in range(560, 40, -40) for x in range(40, 580, 40) for tool in level.tools
            if check_placement(level, tool, x, y).legal]
    return grid[:: max(1, len(grid) // n)][:n]


def record(level: Level, path: Path, tool: str, x: float, y: float, folder: str | None = None) -> dict[str, object]:
    ref = run(path, tool, x, y)
    poses = ref["poses"]
    assert isinstance(poses, dict)
    print(f"{level.id} {tool} ({x:g}, {y:g}): success {ref['success_time']}", file=sys.stderr)
    out: dict[str, object] = {"level": level.id, "content_hash": level.content_hash, "tool": tool, "x": x, "y": y,
                              "success_time": ref["success_time"], "frames": FRAMES,
                              "poses": {name: [poses[name][f] for f in FRAMES] for name in poses}}
    if folder is not None:
        out = {"folder": folder, **out}
    return out


def shared_runs(n: int) -> list[dict[str, object]]:
    from game.original import import_file

    runs = []
    for folder in ("Original", "Validation"):
        for path in level_files(SHARED / folder):
            level = import_file(path)
            for tool, x, y in grid_placements(level, n) + EXTRA.get(level.id, []):
                runs.append(record(level, path, tool, x, y, folder))
    return runs


def run(path: Path, tool: str, x: float, y: float) -> dict[str, object]:
    out = subprocess.run(["node", str(HERE / "original_engine.js"), str(path), tool, repr(x), repr(y), "--every", "11"],
                         check=True, capture_output=True, text=True, cwd=HERE).stdout
    return json.loads(out)  # type: ignore[no-any-return]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--shared", action="store_true", help="run the original game's level files in ../shared")
    ap.add_argument("--grid", type=int, default=6, help="grid placements per shared level")
    args = ap.parse_args()
    if args.shared:
        out = args.out or SHARED_OUT
        shared = shared_runs(args.grid)
        out.write_text(json.dumps({"engine": "chipmunk-js 6.1.2 (npm chipmunk)", "runs": shared}, indent=0) + "\n")
        print(f"{len(shared)} runs -> {out}", file=sys.stderr)
        return
    args.out = args.out or OUT
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in level_files(ROOT / "levels"):
            level = load_level(path)
            exported = Path(tmp) / f"{level.id}.json"
            exported.write_text(json.dumps(to_original(level)))
            for tool, x, y in placements(level):
                runs.append(record(level, exported, tool, x, y))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"engine": "chipmunk-js 6.1.2 (npm chipmunk)", "runs": runs}, indent=0) + "\n")
    print(f"{len(runs)} runs -> {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
