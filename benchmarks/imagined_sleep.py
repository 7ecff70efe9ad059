"""What sleeping costs the model's imagined rollouts in accuracy, and what it saves in time.

    python benchmarks/imagined_sleep.py [--level DIR/ID ...] [--placements 20] [--rollouts 40] [--json]

For each level, ``--placements`` legal placements are drawn from the model's object prior (where the
model actually imagines; half of them among the samples whose noiseless run solves the level, as
plain samples nearly all fail), and each is imagined ``--rollouts`` times (collision noise and
``rest_time`` of ``ModelParams()``) under three configurations:

* ``sleep``: the model's imagined settings (``ModelParams().imagined_settings``, bodies sleep);
* ``awake``: the same without sleeping (``sleep_time=inf``, the imagined rollouts before sleeping);
* ``awake_again``: ``awake`` with other random numbers, the noise floor: the difference two equally
  good estimates from ``--rollouts`` rollouts show by chance alone.

Per placement the share of imagined successes and the mean reward are the model's estimates; per
level the script reports the mean absolute difference of ``sleep`` and of ``awake_again`` from
``awake`` over the placements, and the rollouts per CPU second of each configuration (one process,
``time.process_time``). Levels are named by folder and id: ``Original/Unsupport`` is
../shared/vt-levels/Original/Unsupport.json, ``levels/Towers_A`` the vtlab level.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from analysis.model.params import ModelParams  # noqa: E402
from analysis.model.prior import model_prior  # noqa: E402
from game import Placement, simulate  # noqa: E402
from game.level import Level, load_level  # noqa: E402
from game.settings import WorldSettings  # noqa: E402

SHARED = ROOT.parent / "shared" / "vt-levels"
DEFAULT_LEVELS = ["Original/Unsupport", "Original/Chaining", "Validation/Collapse", "levels/Towers_A"]
MODEL = ModelParams()
AWAKE = MODEL.with_(sleep_time=float("inf"))


def find_level(name: str) -> Level:
    folder, _, lid = name.rpartition("/")
    for base in (SHARED / folder, ROOT / folder):
        path = base / f"{lid}.json"
        if path.is_file():
            return load_level(path)
    raise SystemExit(f"--level {name}: no {lid}.json in {SHARED / folder} or {ROOT / folder}")


def prior_placements(level: Level, n: int, seed: int, max_draws: int = 3000) -> tuple[list[Placement], int]:
    """``n`` legal placements from the model's object prior, and how many of them solve the level.

    Most prior samples fail on most levels, which would make every estimate 0 and hide what sleeping
    does to successes; so the first half are prior samples whose noiseless run solves the level
    (while any turn up in ``max_draws`` draws), the rest the next plain prior samples.
    """
    prior = model_prior(level, "object", MODEL)
    rng = np.random.default_rng(seed)

    def draw() -> Placement:
        tool, x, y = prior.sample(rng)
        return Placement(prior.tools[int(tool)], float(x), float(y))

    solving: list[Placement] = []
    for _ in range(max_draws):
        if len(solving) >= n // 2:
            break
        p = draw()
        # stop_at_rest never changes whether a run solves (a still scene with no timer cannot)
        if simulate(level, p, record_every=0, stop_at_rest=1.0, check_legality=False).solved:
            solving.append(p)
    return solving + [draw() for _ in range(n - len(solving))], len(solving)


def imagine(level: Level, p: Placement, settings: WorldSettings, rollouts: int, seed: int) -> tuple[float, float, float]:
    """(share of imagined successes, mean reward, CPU seconds) of ``rollouts`` imagined runs."""
    rng = np.random.default_rng(seed)
    solved, reward = 0, 0.0
    t0 = time.process_time()
    for _ in range(rollouts):
        r = simulate(level, p, settings=settings, noise=MODEL.noise, rng=rng, record_every=0,
                     stop_at_rest=MODEL.rest_time, check_legality=False)
        solved += int(r.solved)
        reward += r.reward if r.reward is not None else 0.0
    return solved / rollouts, reward / rollouts, time.process_time() - t0


def study(level: Level, n_placements: int, rollouts: int, seed: int) -> dict[str, Any]:
    configs = {
        "sleep": (MODEL.imagined_settings, seed),
        "awake": (AWAKE.imagined_settings, seed),
        "awake_again": (AWAKE.imagined_settings, seed + 10_000),
    }
    for settings, _ in configs.values():
        simulate(level, None, settings=settings, record_every=0)  # the no-action baseline, cached
    rows = []
    cpu = dict.fromkeys(configs, 0.0)
    placements, n_solving = prior_placements(level, n_placements, seed)
    for i, p in enumerate(placements):
        row: dict[str, Any] = {"placement": [p.tool, round(p.x, 2), round(p.y, 2)]}
        for name, (settings, s) in configs.items():
            share, reward, seconds = imagine(level, p, settings, rollouts, s + i)
            row[name] = {"success": share, "reward": reward}
            cpu[name] += seconds
        rows.append(row)

    def mad(name: str, key: str) -> float:
        return float(np.mean([abs(r[name][key] - r["awake"][key]) for r in rows]))

    n_runs = n_placements * rollouts
    return {
        "level": level.id,
        "dynamic_bodies": len(level.dynamic_names()) + 1,
        "solving_placements": n_solving,
        "mean_success": {name: float(np.mean([r[name]["success"] for r in rows])) for name in configs},
        "mean_reward": {name: float(np.mean([r[name]["reward"] for r in rows])) for name in configs},
        "mad_success": {"sleep": mad("sleep", "success"), "awake_again": mad("awake_again", "success")},
        "mad_reward": {"sleep": mad("sleep", "reward"), "awake_again": mad("awake_again", "reward")},
        "rollouts_per_second": {name: n_runs / cpu[name] for name in configs},
        "placements": rows,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--level", action="append", default=None, help="FOLDER/ID (repeatable); default: "
                    + ", ".join(DEFAULT_LEVELS))
    ap.add_argument("--placements", type=int, default=20)
    ap.add_argument("--rollouts", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    names = args.level or [n for n in DEFAULT_LEVELS if n.startswith("levels/") or SHARED.is_dir()]
    results = [study(find_level(n), args.placements, args.rollouts, args.seed) for n in names]
    load = list(os.getloadavg())
    if args.json:
        print(json.dumps({"levels": results, "load_average": load}, indent=1))
        return
    print(f"{args.placements} prior placements per level, {args.rollouts} imagined rollouts each "
          f"(sleep_time {MODEL.sleep_time:g} s vs never, rest_time {MODEL.rest_time:g} s):")
    print(f"  {'level':<12} {'bodies':>6} {'solving':>7}  {'success awake/sleep':>19}  {'|diff| sleep (floor)':>20}  "
          f"{'reward awake/sleep':>18}  {'|diff| sleep (floor)':>20}  {'rollouts/s awake/sleep':>22}")
    for r in results:
        ms, mr, ds, dr, rate = r["mean_success"], r["mean_reward"], r["mad_success"], r["mad_reward"], \
            r["rollouts_per_second"]
        print(f"  {r['level']:<12} {r['dynamic_bodies']:>6} {r['solving_placements']:>7}  {ms['awake']:>9.3f}/{ms['sleep']:<9.3f}  "
              f"{ds['sleep']:>10.3f} ({ds['awake_again']:.3f})  {mr['awake']:>8.3f}/{mr['sleep']:<9.3f}  "
              f"{dr['sleep']:>10.3f} ({dr['awake_again']:.3f})  {rate['awake']:>10.1f}/{rate['sleep']:<11.1f}")
    print("  |diff|: mean over placements of |estimate - awake estimate|; floor: the same for awake with other "
          "random numbers (chance alone)")
    print(f"  load average: {' '.join(f'{x:.2f}' for x in load)}")


if __name__ == "__main__":
    main()
