"""Timings of the model-human analysis on vtlab's own levels (a script, not a test).

    python benchmarks/analysis_compare.py [--levels levels] [--runs 8] [--workers 2] [--out /tmp/vtlab-bench]

1. model runs (full and guess) with ``analysis.model.runner.run_many``; a second set of full-model runs
   with another seed stands in for people (written in the human layout), so no human data is needed;
2. ``compare``: the whole report (1000 bootstrap repetitions, pictures) on those tables;
3. ``sessions``: seconds per predicted placement (full, 20 samples; guess, 20 samples);
4. ``fit``: seconds per (parameter point, level) evaluation with 50 samples.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from analysis.attempts import read_human
from analysis.compare.report import build_report
from analysis.fit import EvalTask, evaluate_level, first_placements
from analysis.model.params import DEFAULT_PARAMS
from analysis.model.records import write_records
from analysis.model.runner import run_many
from analysis.sessions.density import DensitySettings
from analysis.sessions.session import score_session
from game.level import load_levels

HUMAN = ["ID", "Trial", "AttemptNum", "Tool", "PosX", "PosY", "Time", "SuccessTrial", "TrialOrder", "SuccessPlace"]


def write_people(path: Path, records: list) -> None:
    solved = {(r.trial, r.idx) for r in records if r.success}
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(HUMAN)
        for r in records:
            w.writerow(
                [
                    f"s{r.idx}",
                    r.trial,
                    r.attempt_num,
                    r.tool,
                    r.pos_x,
                    r.pos_y,
                    1000 * (r.attempt_num + 1),
                    (r.trial, r.idx) in solved,
                    1,
                    r.success,
                ]
            )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--levels", type=Path, default=Path("levels"))
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("/tmp/vtlab-bench"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    levels = [lv for lid, lv in load_levels(args.levels).items() if lid != "Practice"]
    print(f"{len(levels)} levels: {', '.join(lv.id for lv in levels)}")

    t = time.perf_counter()
    people = run_many(levels, "full", DEFAULT_PARAMS, args.runs, 1000, workers=args.workers)
    full = run_many(levels, "full", DEFAULT_PARAMS, args.runs, 1, workers=args.workers)
    guess = run_many(levels, "guess", DEFAULT_PARAMS, 4 * args.runs, 1, workers=args.workers)
    print(f"model runs ({2 * args.runs} full + {4 * args.runs} guess per level): {time.perf_counter() - t:.1f} s")
    write_people(args.out / "people.csv", people)
    write_records(args.out / "full.csv", full)
    write_records(args.out / "guess.csv", guess)

    t = time.perf_counter()
    report = build_report(
        args.out / "people.csv",
        [args.out / "full.csv", args.out / "guess.csv"],
        args.out / "report",
        levels_dirs=[args.levels],
        reps=1000,
        seed=0,
    )
    print(f"compare (1000 reps, {len(report.files)} files): {time.perf_counter() - t:.1f} s")
    for c in report.comparisons:
        print(
            f"  {c.variant}: placements {c.mean_attempts.fmt() if c.mean_attempts else 'n/a'}, "
            f"RMSE {c.rmse['attempts'].fmt()}, r(accuracy) {c.r['accuracy'].fmt()}"
        )

    rows = read_human(args.out / "people.csv")
    by_level = {lv.id: lv for lv in levels}
    session = [r for r in rows if r.ID == "s0" and r.Trial == levels[0].id]
    for variant in ("guess", "full"):
        t = time.perf_counter()
        scores = score_session(by_level[levels[0].id], session, variant, n_samples=20, rng=np.random.default_rng(0))
        dt = (time.perf_counter() - t) / max(1, len(scores))
        print(
            f"sessions, {variant}, 20 samples: {dt:.2f} s per predicted placement "
            f"(mean log-lik {np.mean([s.log_lik for s in scores]):.2f})"
        )

    firsts = first_placements(rows)
    t = time.perf_counter()
    for lv in levels[:3]:
        evaluate_level(EvalTask(lv, DEFAULT_PARAMS, tuple(firsts[lv.id]), 50, 0, DensitySettings()))
    print(f"fit, 50 samples: {(time.perf_counter() - t) / 3:.1f} s per (point, level)")


if __name__ == "__main__":
    main()
