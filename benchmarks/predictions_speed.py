"""Time one predictions computation (``analysis.model.predict.predict_placements``) per level, as the
server's prediction worker runs it: one process, one BLAS thread, the endpoint's default n.

    python benchmarks/predictions_speed.py [--n 20] [--variant full] [--repeat 3] Basic Catapult
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from analysis.model.predict import predict_placements
from analysis.parallel import single_thread
from game.level import load_level

REPO = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("levels", nargs="*", default=["Basic", "Catapult"])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--variant", default="full")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    single_thread()
    print("| level | variant | n | wall s (median of runs) | CPU s (median) | mean p_success |")
    print("| --- | --- | --- | --- | --- | --- |")
    for lid in args.levels:
        level = load_level(REPO / "levels" / f"{lid}.json")
        walls, cpus, ps = [], [], []
        for seed in range(args.repeat):
            w, c = time.perf_counter(), time.process_time()
            out = predict_placements(level, args.variant, args.n, seed)
            walls.append(time.perf_counter() - w)
            cpus.append(time.process_time() - c)
            ps.append(statistics.mean(p["p_success"] for p in out))
        print(
            f"| {lid} | {args.variant} | {args.n} | {statistics.median(walls):.2f} | {statistics.median(cpus):.2f} "
            f"| {statistics.mean(ps):.2f} |"
        )


if __name__ == "__main__":
    main()
