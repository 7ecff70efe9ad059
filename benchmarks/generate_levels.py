"""Benchmark: level generation per template: time per kept level, draws and discards by reason.

    python benchmarks/generate_levels.py --n 50 [--templates Basic Shafts] [--seed 0]

Prints one line per template and writes nothing (levels are generated in memory).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from analysis.generators import TEMPLATES, generate


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--templates", nargs="+", default=list(TEMPLATES))
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--levels", type=Path, default=Path("levels"))
    args = ap.parse_args()
    for name in args.templates:
        template = TEMPLATES[name]
        bases = template.load_bases(args.levels)
        t0 = time.perf_counter()
        _, report = generate(template, bases, args.n, args.seed)
        dt = time.perf_counter() - t0
        d = report.to_json()["discarded"]
        print(
            f"{name:9s} kept {report.kept:4d}/{report.draws:4d} draws  {dt / max(report.kept, 1):5.2f} s/level  "
            f"{report.simulations / max(report.kept, 1):5.1f} sims/level  discarded: "
            + ", ".join(f"{k} {v}" for k, v in d.items()),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
