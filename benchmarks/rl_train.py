"""Benchmark: PPO on each template's generated levels; reward curves' start and end, and a random baseline.

    python benchmarks/rl_train.py --steps 20000 --n-levels 100 --out runs/bench-rl [--templates Basic Catapult]

For each template: generates ``--n-levels`` levels (seed ``--seed``), measures a uniformly random
policy's mean reward on them, trains PPO for ``--steps`` placements, and prints the mean reward of
the first and the last 10 updates (1280 placements each with the paper's batch of 128) with the
shares solved and illegal. Curves land in OUT/TEMPLATE/training.{csv,png}; the summary in
OUT/summary.json. This is a measurement, not a test: it says honestly whether anything was learnt.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from analysis.generators import TEMPLATES
from analysis.rl.env import VirtualToolsEnv
from analysis.rl.runner import run
from game.level import load_levels


def random_baseline(levels_dir: Path, n: int, seed: int) -> dict[str, float]:
    """Mean reward and shares of a policy placing a uniformly random tool at a uniform position."""
    env = VirtualToolsEnv(list(load_levels(levels_dir).values()), scene_size=36, tool_size=16)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    rewards = []
    for _ in range(n):
        env.reset()
        action = {"tool": int(rng.integers(3)), "position": rng.uniform(0, 1, 2).astype(np.float32)}
        rewards.append(env.step(action)[1])
    r = np.asarray(rewards)
    return {"mean_reward": float(r.mean()), "solved": float(np.mean(r == 0)), "illegal": float(np.mean(r == -10))}


def window(rows: list, first: bool, k: int = 10) -> dict[str, float]:
    part = rows[:k] if first else rows[-k:]
    return {
        "mean_reward": float(np.mean([r.mean_reward for r in part])),
        "solved": float(np.mean([r.success_rate for r in part])),
        "illegal": float(np.mean([r.illegal_rate for r in part])),
        "updates": len(part),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--templates", nargs="+", default=list(TEMPLATES))
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--n-levels", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scene-size", type=int, default=84)
    ap.add_argument("--tool-size", type=int, default=32)
    ap.add_argument("--out", type=Path, default=Path("runs/bench-rl"))
    args = ap.parse_args()
    summary_path = args.out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    for name in args.templates:
        out = args.out / name
        t0 = time.perf_counter()
        rows = run(name, args.steps, out, seed=args.seed, n_levels=args.n_levels, scene_size=args.scene_size,
                   tool_size=args.tool_size, log=lambda s, n=name: print(f"[{n}] {s}", flush=True))  # fmt: skip
        rand = random_baseline(out / "levels", 1024, args.seed)
        summary[name] = {
            "steps": rows[-1].steps,
            "seconds": round(time.perf_counter() - t0, 1),
            "random_policy": rand,
            "first_10_updates": window(rows, True),
            "last_10_updates": window(rows, False),
        }
        args.out.mkdir(parents=True, exist_ok=True)
        summary_path.write_text(json.dumps(summary, indent=1) + "\n")
        s = summary[name]
        print(f"[{name}] random {rand['mean_reward']:.2f} (solved {rand['solved']:.3f}); PPO first 10 updates "
              f"{s['first_10_updates']['mean_reward']:.2f} (solved {s['first_10_updates']['solved']:.3f}) -> last 10 "
              f"{s['last_10_updates']['mean_reward']:.2f} (solved {s['last_10_updates']['solved']:.3f}); {s['seconds']} s",
              flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
