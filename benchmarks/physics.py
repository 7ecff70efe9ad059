"""Physics benchmarks: authoritative placement wall time, noisy rollouts per second, loop overhead.

    python benchmarks/physics.py [--levels DIR ...] [--reps N] [--json]

Levels: every original level imported from ../shared/vt-levels (Original and Validation) when that
folder is present, plus every level in levels/. Figures are per core: one process, timed with
``time.process_time`` (CPU time of this process), so other load on the machine does not count.

* placement: wall time of ``simulate(level, placement)`` for one legal, noise-free placement per
  level (the no-action baseline is cached first, as the server has it cached), median of --reps.
* noisy: 20-second rollouts (collision noise 0.2/0.2, record_every=0) of a placement that does not
  succeed, on the level with the most dynamic bodies (imported Unsupport has 13), per second.
* overhead: a full noise-free rollout over bare ``space.step`` calls for the same number of steps
  on the same freshly built space (world building included in neither).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from analysis.replay import load_level_dirs  # noqa: E402
from game import NoiseParams, Placement, simulate  # noqa: E402
from game.legality import check_placement  # noqa: E402
from game.level import Level  # noqa: E402
from game.settings import FAITHFUL, ORIGINAL, WorldSettings  # noqa: E402
from game.simulate import no_action_distance  # noqa: E402
from game.world import build_world  # noqa: E402

SHARED = ROOT.parent / "shared" / "vt-levels"
NOISE = NoiseParams(collision_direction=0.2, collision_elasticity=0.2)


def legal_placements(level: Level, limit: int = 50) -> list[Placement]:
    """Legal placements on a coarse grid, top rows first (they exercise a falling tool)."""
    found: list[Placement] = []
    for y in range(560, 20, -40):
        for x in range(40, 580, 40):
            for tool in level.tools:
                if check_placement(level, tool, x, y).legal:
                    found.append(Placement(tool, float(x), float(y)))
                    if len(found) >= limit:
                        return found
    return found


def placement_times(levels: dict[str, Level], reps: int, settings: WorldSettings = ORIGINAL) -> dict[str, float]:
    out: dict[str, float] = {}
    for lid, level in sorted(levels.items()):
        cands = legal_placements(level, limit=1)
        if not cands:
            continue
        no_action_distance(level, settings)
        ts = []
        for _ in range(reps):
            t0 = time.process_time()
            simulate(level, cands[0], record_every=1, settings=settings)
            ts.append(time.process_time() - t0)
        out[lid] = statistics.median(ts)
    return out


def failing_placement(level: Level) -> Placement:
    for p in legal_placements(level, limit=200):
        r = simulate(level, p, record_every=0)
        if not r.solved:
            return p
    raise SystemExit(f"{level.id}: no failing legal placement found on the grid")


def noisy_rate(level: Level, reps: int, stop_at_rest: float = 0.0) -> tuple[float, Placement]:
    """Noisy rollouts per CPU second; with stop_at_rest > 0 runs end once the scene is still."""
    p = failing_placement(level)
    rng = np.random.default_rng(0)
    simulate(level, p, noise=NOISE, rng=rng, record_every=0)
    n = 0
    t0 = time.process_time()
    for _ in range(reps):
        r = simulate(level, p, noise=NOISE, rng=rng, record_every=0, stop_at_rest=stop_at_rest)
        n += 1
        assert stop_at_rest > 0 or r.end_time >= ORIGINAL.max_time - 1e-6 or r.solved
    return n / (time.process_time() - t0), p


def overhead(level: Level, p: Placement, reps: int) -> tuple[float, float, float]:
    frames = round(ORIGINAL.max_time / ORIGINAL.frame)
    steps = frames * ORIGINAL.steps_per_frame
    bare, full = [], []
    for _ in range(reps):
        world = build_world(level, ORIGINAL, tool=(p.tool, p.x, p.y))
        step, dt = world.space.step, ORIGINAL.substep
        t0 = time.process_time()
        for _ in range(steps):
            step(dt)
        bare.append(time.process_time() - t0)
        t0 = time.process_time()
        simulate(level, p, record_every=1)
        full.append(time.process_time() - t0)
    b, f = statistics.median(bare), statistics.median(full)
    return b, f, f / b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--levels", type=Path, action="append", default=None)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--noisy-reps", type=int, default=60)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    dirs = args.levels or [d for d in (SHARED / "Original", SHARED / "Validation", ROOT / "levels") if d.is_dir()]
    levels: dict[str, Level] = {}
    for d in dirs:  # one folder at a time, so a vtlab level named like an original one is kept too
        found, problems = load_level_dirs([d])
        for p in problems:
            print(f"skipped: {p}", file=sys.stderr)
        for lid, lv in found.items():
            levels[lid if lid not in levels else f"{lid} ({d.name}/)"] = lv
    times = placement_times(levels, args.reps)
    faithful = placement_times(levels, args.reps, FAITHFUL)
    busiest = max(levels.values(), key=lambda lv: len(lv.dynamic_names()))  # first of the busiest
    rate, p = noisy_rate(busiest, args.noisy_reps)
    rate_rest, _ = noisy_rate(busiest, args.noisy_reps, stop_at_rest=1.0)
    bare, full, ratio = overhead(busiest, p, args.reps)
    result = {
        "placement_seconds": times,
        "placement_seconds_faithful": faithful,
        "placement_median": statistics.median(times.values()),
        "placement_max": max(times.values()),
        "noisy_level": busiest.id,
        "noisy_dynamic_bodies": len(busiest.dynamic_names()) + 1,
        "noisy_placement": [p.tool, p.x, p.y],
        "noisy_rollouts_per_second": rate,
        "noisy_rollouts_per_second_stop_at_rest_1s": rate_rest,
        "bare_step_seconds": bare,
        "full_rollout_seconds": full,
        "overhead_ratio": ratio,
    }
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print("authoritative placement time per level (CPU ms; ORIGINAL, FAITHFUL):")
    for lid, t in times.items():
        print(f"  {lid:<14} {t * 1000:7.1f} {faithful[lid] * 1000:7.1f}")
    print(f"  median {result['placement_median'] * 1000:.1f} ms, max {result['placement_max'] * 1000:.1f} ms "
          f"(FAITHFUL: median {statistics.median(faithful.values()) * 1000:.1f} ms, "
          f"max {max(faithful.values()) * 1000:.1f} ms)")
    print(f"noisy 20 s rollouts on {busiest.id} ({result['noisy_dynamic_bodies']} dynamic bodies incl. tool, "
          f"{p.tool} at ({p.x:g}, {p.y:g})): {rate:.1f} per second per core "
          f"({rate_rest:.1f} with stop_at_rest=1 s, which ends a run once the scene is still)")
    print(f"overhead: full rollout {full * 1000:.1f} ms / bare space.step {bare * 1000:.1f} ms = {ratio:.2f}x")


if __name__ == "__main__":
    main()
