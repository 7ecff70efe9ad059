"""How long one SSR model run takes on one core, and what 250 runs x 20 levels would cost.

    python benchmarks/model_speed.py                        # the original 20 levels if present
    python benchmarks/model_speed.py --levels levels --runs 10 --variant full
    python benchmarks/model_speed.py --param imagine_original_contacts=false  # another parameter set

Per run it measures CPU time of this process (``time.process_time``: one core, insensitive to
other work on the machine) and wall time, plus attempts and imagined rollouts. What a process does
once per level and then keeps (the legality scene, where each tool rests under each object: up to
1.5 s on Unsupport) is measured before the runs, in the ``set-up`` column, and is not part of any
run's time: 250 runs on a level pay it once per worker. The estimate for
the full experiment is mean CPU per run x runs x levels / workers (the runs are independent, so
a pool of 2 processes on 2 cores divides the work by 2).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from analysis.model.agent import ModelState, run_model
from analysis.model.params import ModelParams
from analysis.model.runner import run_seed
from analysis.parallel import single_thread
from game.level import Level, load_levels

ORIGINAL_LEVELS = Path("/work/shared/vt-levels/Original")


def _levels(folder: Path | None) -> list[Level]:
    if folder is not None:
        return list(load_levels(folder).values())
    if ORIGINAL_LEVELS.is_dir():  # third-party files: read in place for measuring, never copied
        return list(load_levels(ORIGINAL_LEVELS).values())
    return list(load_levels("levels").values())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--levels", type=Path, help="folder of vtlab level files (default: the original 20)")
    ap.add_argument("--runs", type=int, default=5, help="runs per level (default 5)")
    ap.add_argument("--variant", default="full")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2, help="for the estimate only (default 2)")
    ap.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE",
        help="a model parameter other than the shipped default (e.g. imagine_original_contacts=false)",
    )
    args = ap.parse_args(argv)
    single_thread()
    try:
        params = ModelParams.from_strings(args.param)
    except ValueError as exc:
        ap.error(str(exc))
    levels = _levels(args.levels)
    cpu_all: list[float] = []
    print(
        f"{'level':14s} {'set-up':>6s} {'cpu mean':>8s} {'median':>7s} {'max':>6s} {'wall':>6s} {'attempts':>8s} {'solved':>6s} {'rollouts':>8s}"
    )
    setup_all: list[float] = []
    for level in levels:
        c0 = time.process_time()
        ModelState(level, args.variant, params)  # the per-level caches a worker fills once
        setup_all.append(time.process_time() - c0)
        cpu, wall, attempts, solved, rollouts = [], [], [], [], []
        for i in range(args.runs):
            rng = np.random.default_rng(run_seed(args.seed, level.id, i))
            c0, w0 = time.process_time(), time.perf_counter()
            run = run_model(level, args.variant, params, rng)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
            attempts.append(len(run))
            solved.append(run[-1].success)
            rollouts.append(sum(a.n_rollouts for a in run))
        cpu_all += cpu
        print(
            f"{level.id:14s} {setup_all[-1]:6.2f} {statistics.mean(cpu):8.2f} {statistics.median(cpu):7.2f} {max(cpu):6.2f} "
            f"{statistics.mean(wall):6.2f} {statistics.mean(attempts):8.1f} {statistics.mean(solved):6.2f} "
            f"{statistics.mean(rollouts):8.0f}",
            flush=True,
        )
    mean = statistics.mean(cpu_all)
    hours = (mean * 250 * 20 / args.workers + sum(setup_all)) / 3600  # every worker fills its own caches
    print(
        f"\nall {len(cpu_all)} runs: CPU per run median {statistics.median(cpu_all):.2f} s, mean {mean:.2f} s, "
        f"95th percentile {float(np.percentile(cpu_all, 95)):.2f} s, max {max(cpu_all):.2f} s"
    )
    print(f"per-level set-up (once per worker): total {sum(setup_all):.1f} s, max {max(setup_all):.2f} s")
    print(f"estimate for 250 runs x 20 levels on {args.workers} workers: {hours:.2f} h of wall time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
