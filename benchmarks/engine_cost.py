"""What each engine costs, on the same published placements: authoritative CPU time and noisy rollouts.

    python benchmarks/engine_cost.py --attempts FullGameSuccessData.csv --levels ../shared/vt-levels/Original
        [--successes 100] [--failures 100] [--seed 0] [--rollouts 200] [--json]

* placements: a fixed random sample of the published attempt table (``--successes`` recorded successes
  and ``--failures`` recorded failures, over all levels whose files are given), each run once per
  engine as the server runs it (``simulate`` with the trajectory, the no-action baseline cached
  first), the engines alternating placement by placement, so both see the same machine. Figures:
  CPU time (``time.process_time``) per placement, median and 90th percentile, and the balanced
  agreement with the recorded outcome (mean of the success and failure agreement rates).
* rollouts: noisy rollouts per CPU second on benchmarks/levels/TenBodies.json (nine dynamic objects
  and the tool) with the model's imagined settings (sleeping after ``ModelParams.sleep_time``,
  stopping ``rest_time`` after the scene comes to rest, collision noise) on each engine, for a
  placement that does not solve the level.

The attempt table is third-party data (not part of vtlab); this script is run by whoever has it.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from analysis.attempts import HumanAttempt  # noqa: E402
from analysis.model.params import ModelParams  # noqa: E402
from analysis.replay import read_attempts  # noqa: E402
from benchmarks.physics import failing_placement  # noqa: E402
from game import Placement, load_level, simulate  # noqa: E402
from game.level import Level, load_levels  # noqa: E402
from game.settings import CHIPMUNK7_CONTACTS, ORIGINAL_ENGINE, WorldSettings  # noqa: E402
from game.simulate import no_action_distance  # noqa: E402

ENGINES: dict[str, WorldSettings] = {"original_engine": ORIGINAL_ENGINE, "chipmunk7_contacts": CHIPMUNK7_CONTACTS}
TEN_BODIES = ROOT / "benchmarks" / "levels" / "TenBodies.json"


def sample(attempts: list[HumanAttempt], levels: dict[str, Level], successes: int, failures: int,
           seed: int) -> list[HumanAttempt]:
    known = [a for a in attempts if a.Trial in levels and a.Tool in levels[a.Trial].tools]
    rng = random.Random(seed)
    won = [a for a in known if a.SuccessPlace]
    lost = [a for a in known if not a.SuccessPlace]
    return rng.sample(won, min(successes, len(won))) + rng.sample(lost, min(failures, len(lost)))


def placement_costs(chosen: list[HumanAttempt], levels: dict[str, Level]) -> dict[str, dict[str, Any]]:
    for level in {a.Trial for a in chosen}:
        for settings in ENGINES.values():
            no_action_distance(levels[level], settings)  # cached, as each server worker has it
    times: dict[str, list[float]] = {name: [] for name in ENGINES}
    agree: dict[str, dict[bool, list[bool]]] = {name: {True: [], False: []} for name in ENGINES}
    for a in chosen:
        level, place = levels[a.Trial], Placement(a.Tool, a.PosX, a.PosY)
        for name, settings in ENGINES.items():
            t0 = time.process_time()
            # the browser accepted every recorded placement; a tie vtlab's check refuses is simulated anyway
            result = simulate(level, place, settings=settings, check_legality=False)
            times[name].append(time.process_time() - t0)
            agree[name][a.SuccessPlace].append(result.solved == a.SuccessPlace)
    out = {}
    for name in ENGINES:
        ts = sorted(times[name])
        rates = [sum(v) / len(v) for v in agree[name].values() if v]
        out[name] = {"median_ms": 1000 * statistics.median(ts), "p90_ms": 1000 * ts[int(0.9 * (len(ts) - 1))],
                     "mean_ms": 1000 * statistics.fmean(ts), "balanced_agreement": statistics.fmean(rates)}
    return out


def rollout_rates(n: int) -> dict[str, Any]:
    level = load_level(TEN_BODIES)
    model = ModelParams()
    place = failing_placement(level)
    out: dict[str, Any] = {"placement": [place.tool, place.x, place.y]}
    for name, engine in ENGINES.items():
        settings = engine.with_(sleep_time_threshold=model.sleep_time)  # as ModelParams.imagined_settings
        rng = np.random.default_rng(0)
        no_action_distance(level, settings)
        game_time = 0.0
        t0 = time.process_time()
        for _ in range(n):
            r = simulate(level, place, settings=settings, noise=model.noise, rng=rng, record_every=0,
                         stop_at_rest=model.rest_time)
            game_time += r.end_time
        out[name] = {"rollouts_per_second": n / (time.process_time() - t0), "mean_game_seconds": game_time / n}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--attempts", type=Path, required=True)
    ap.add_argument("--levels", type=Path, action="append", required=True)
    ap.add_argument("--successes", type=int, default=100)
    ap.add_argument("--failures", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rollouts", type=int, default=200)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    attempts, _ = read_attempts(args.attempts)
    problems: list[str] = []
    levels = load_levels(*args.levels, problems=problems)
    for p in problems:
        print(f"skipped level: {p}", file=sys.stderr)
    chosen = sample(attempts, levels, args.successes, args.failures, args.seed)
    result = {"placements": len(chosen), "recorded_successes": sum(a.SuccessPlace for a in chosen),
              "cost": placement_costs(chosen, levels), "rollouts": rollout_rates(args.rollouts)}
    if args.json:
        print(json.dumps(result, indent=1))
        return
    base = result["cost"]["chipmunk7_contacts"]
    print(f"{result['placements']} published placements ({result['recorded_successes']} recorded successes), "
          "CPU time per authoritative placement:")
    print("| engine | median | p90 | balanced agreement with the recorded outcome |")
    print("| --- | --- | --- | --- |")
    for name, c in result["cost"].items():
        print(f"| {name} | {c['median_ms']:.1f} ms ({c['median_ms'] / base['median_ms']:.2f}x) | "
              f"{c['p90_ms']:.1f} ms ({c['p90_ms'] / base['p90_ms']:.2f}x) | {c['balanced_agreement']:.3f} |")
    r = result["rollouts"]
    print(f"noisy imagined rollouts per CPU second on TenBodies ({r['placement'][0]} at "
          f"({r['placement'][1]:g}, {r['placement'][2]:g})):")
    for name in ENGINES:
        print(f"  {name}: {r[name]['rollouts_per_second']:.1f}/s ({r[name]['mean_game_seconds']:.1f} s of game time each)")


if __name__ == "__main__":
    main()
