"""Physics benchmarks: authoritative placement wall time, noisy rollouts per second, loop overhead.

    python benchmarks/physics.py [--levels DIR ...] [--reps N] [--json]

Levels: every original level imported from ../shared/vt-levels (Original and Validation) when that
folder is present, every level in levels/, and benchmarks/levels/TenBodies.json (nine dynamic
objects and the tool: a two-column tower of blocks under a plank with a ball, and a ball on a shelf). Figures are per core: one process, timed with
``time.process_time`` (CPU time of this process), so other load on the machine does not count.

* placement: wall time of ``simulate(level, placement)`` for one legal, noise-free placement per
  level (the no-action baseline is cached first, as the server has it cached), median of --reps.
* noisy: rollouts (collision noise 0.2/0.2, record_every=0) of a placement that does not succeed,
  per second, on the level with the most dynamic bodies (imported Unsupport has 13) and on the first
  level with exactly ten dynamic bodies including the tool, when one is loaded. Three configurations:
  ``authoritative`` (ORIGINAL: no sleeping, the full 20 s), ``stop_at_rest_1s`` (ORIGINAL, ending a
  run once the scene has been still for 1 s) and ``imagined`` (the model's imagined rollouts with
  ``ModelParams()``: ``imagined_settings``, which let bodies sleep, and ``rest_time``). What sleeping
  does to the imagined outcomes is measured by benchmarks/imagined_sleep.py.
* overhead: a full noise-free rollout (``simulate``: legality, world building, callbacks, goal and
  distance tracking, trajectory every frame) over the bare Chipmunk steps alone (``cpSpaceStep``,
  called as simulate calls it) for the same number of steps on the same scene.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from analysis.model.params import ModelParams  # noqa: E402
from game import NoiseParams, Placement, simulate  # noqa: E402
from game.legality import check_placement  # noqa: E402
from game.level import Level, load_levels  # noqa: E402
from game.settings import FAITHFUL, ORIGINAL, WorldSettings  # noqa: E402
from game.simulate import frame_stepper, no_action_distance  # noqa: E402
from game.world import build_world  # noqa: E402

MODEL = ModelParams()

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


# (settings, stop_at_rest) of each noisy configuration
NOISY_CONFIGS: dict[str, tuple[WorldSettings, float]] = {
    "authoritative": (ORIGINAL, 0.0),
    "stop_at_rest_1s": (ORIGINAL, 1.0),
    "imagined": (MODEL.imagined_settings, MODEL.rest_time),
}


def noisy_rate(level: Level, p: Placement, reps: int, settings: WorldSettings = ORIGINAL,
               stop_at_rest: float = 0.0) -> tuple[float, float]:
    """(noisy rollouts per CPU second, mean game time simulated per rollout) of placement ``p``."""
    rng = np.random.default_rng(0)
    simulate(level, p, settings=settings, noise=NOISE, rng=rng, record_every=0)  # baseline cached
    n, game_time = 0, 0.0
    t0 = time.process_time()
    for _ in range(reps):
        r = simulate(level, p, settings=settings, noise=NOISE, rng=rng, record_every=0, stop_at_rest=stop_at_rest)
        n += 1
        game_time += r.end_time
        assert stop_at_rest > 0 or r.end_time >= ORIGINAL.max_time - 1e-6 or r.solved
    return n / (time.process_time() - t0), game_time / n


def noisy_rates(level: Level, reps: int) -> dict[str, Any]:
    """Every noisy configuration on one level, with a placement that fails."""
    p = failing_placement(level)
    out: dict[str, Any] = {"dynamic_bodies": len(level.dynamic_names()) + 1, "placement": [p.tool, p.x, p.y]}
    for name, (settings, rest) in NOISY_CONFIGS.items():
        rate, seconds = noisy_rate(level, p, reps, settings, rest)
        out[name] = {"rollouts_per_second": rate, "mean_game_seconds": seconds}
    return out


def overhead(level: Level, p: Placement, reps: int) -> tuple[float, float, float]:
    frames = round(ORIGINAL.max_time / ORIGINAL.frame)
    bare, full = [], []
    for _ in range(reps):
        world = build_world(level, ORIGINAL, tool=(p.tool, p.x, p.y))
        t0 = time.process_time()
        step_frame = frame_stepper(world.space, ORIGINAL.substep, ORIGINAL.steps_per_frame)  # as simulate steps
        for _ in range(frames):
            step_frame()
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
    dirs = args.levels or [d for d in (SHARED / "Original", SHARED / "Validation", ROOT / "levels", ROOT / "benchmarks" / "levels")
                           if d.is_dir()]
    levels: dict[str, Level] = {}
    for d in dirs:  # one folder at a time, so a vtlab level named like an original one is kept too
        problems: list[str] = []
        found = load_levels(d, problems=problems)
        for p in problems:
            print(f"skipped: {p}", file=sys.stderr)
        for lid, lv in found.items():
            levels[lid if lid not in levels else f"{lid} ({d.name}/)"] = lv
    times = placement_times(levels, args.reps)
    faithful = placement_times(levels, args.reps, FAITHFUL)
    busiest = max(levels.values(), key=lambda lv: len(lv.dynamic_names()))  # first of the busiest
    ten = next((lv for lv in levels.values() if len(lv.dynamic_names()) + 1 == 10), None)
    noisy = {busiest.id: noisy_rates(busiest, args.noisy_reps)}
    if ten is not None and ten.id not in noisy:
        noisy[ten.id] = noisy_rates(ten, args.noisy_reps)
    p = Placement(*noisy[busiest.id]["placement"])
    bare, full, ratio = overhead(busiest, p, args.reps)
    result = {
        "placement_seconds": times,
        "placement_seconds_faithful": faithful,
        "placement_median": statistics.median(times.values()),
        "placement_max": max(times.values()),
        "noisy_level": busiest.id,
        "noisy_ten_body_level": ten.id if ten is not None else None,
        "noisy": noisy,
        "load_average": list(os.getloadavg()),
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
    print("noisy rollouts per second per core (mean game seconds per rollout):")
    for lid, r in noisy.items():
        figures = ", ".join(f"{name} {r[name]['rollouts_per_second']:.1f} ({r[name]['mean_game_seconds']:.1f} s)"
                            for name in NOISY_CONFIGS)
        print(f"  {lid} ({r['dynamic_bodies']} dynamic bodies incl. tool, {r['placement'][0]} at "
              f"({r['placement'][1]:g}, {r['placement'][2]:g})): {figures}")
    if ten is None:
        print("  (no loaded level has exactly ten dynamic bodies including the tool)")
    print(f"  load average while measuring: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"overhead: full rollout {full * 1000:.1f} ms / bare space.step {bare * 1000:.1f} ms = {ratio:.2f}x")


if __name__ == "__main__":
    main()
