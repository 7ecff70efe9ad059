"""What ``vtlab analysis sessions`` costs on the whole published table, measured on a few participants.

    python benchmarks/sessions_speed.py                     # 5 participants, full + guess + prior
    python benchmarks/sessions_speed.py --participants 3 --samples 20 --variant full

Runs the replay in this process (CPU time of this process: insensitive to other work on the
machine) on a subset of participants chosen to resemble the whole table: ``--participants`` of them
taken every ``ceil(N / participants)``-th in name order, at the offset whose placements and mean memory size
are closest to the whole table's. Then it extrapolates to every participant, round by round:

- shared pools (one per level and variant, ``pool_factor x samples`` draws whatever the selection,
  and for Full and S+M ``looks_factor x samples`` imagined fresh proposals): the same on the subset
  as on the whole table;
- sessions: CPU per placement that gets fresh draws (every placement after the first, for a variant
  with memory; every placement for one without, which costs only the density) x those placements in
  the whole table.

The total over 2 workers is CPU / 2 (the sessions are independent). ``--out DIR`` keeps the scores.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.attempts import HumanAttempt, read_human
from analysis.parallel import single_thread
from analysis.sessions.run import DEFAULT_LOOKS_FACTOR, DEFAULT_POOL_FACTOR, DEFAULT_SAMPLES, replay_sessions
from analysis.sessions.session import history_matters, session_placements
from analysis.sessions.summary import participants_markdown, write_outputs
from game.level import load_levels

SHARED = Path(__file__).resolve().parents[2] / "shared"
HUMANS = SHARED / "vt-data" / "original" / "humans" / "FullGameSuccessData.csv"
LEVELS = SHARED / "vt-levels" / "Original"

Sessions = dict[str, dict[str, list[HumanAttempt]]]  # level -> participant -> rows


def _placements(sessions: Sessions, pids: set[str] | None = None) -> tuple[int, int]:
    """(placements, placements after the first of their session) of the given participants."""
    n = later = 0
    for by_pid in sessions.values():
        for pid, rows in by_pid.items():
            if pids is None or pid in pids:
                k = len(session_placements(rows))
                n, later = n + k, later + k - 1
    return n, later


def representative(sessions: Sessions, count: int) -> list[str]:
    """``count`` participants, every N/count-th by name, at the offset closest to the whole table."""
    pids = sorted({pid for by_pid in sessions.values() for pid in by_pid})
    step = max(1, -(-len(pids) // count))  # ceil: the chosen ones spread over the whole list
    n_all, later_all = _placements(sessions)

    def distance(offset: int) -> float:
        chosen = set(pids[offset::step][:count])
        n, later = _placements(sessions, chosen)
        return abs(n / len(chosen) - n_all / len(pids)) / (n_all / len(pids)) + abs(later / n - later_all / n_all)

    best = min(range(step), key=distance)
    return pids[best::step][:count]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--attempts", type=Path, default=HUMANS)
    ap.add_argument("--levels", type=Path, default=LEVELS)
    ap.add_argument("--participants", type=int, default=5, help="how many to choose (default 5)")
    ap.add_argument("--participant", action="append", default=None, metavar="ID", help="these instead")
    ap.add_argument("--variant", action="append", default=None, help="default: full, guess, prior")
    ap.add_argument("--samples", type=int, default=DEFAULT_SAMPLES)
    ap.add_argument("--pool-factor", type=int, default=DEFAULT_POOL_FACTOR)
    ap.add_argument("--looks-factor", type=int, default=DEFAULT_LOOKS_FACTOR, help="0 = no shared looks")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2, help="for the estimate only (default 2)")
    ap.add_argument("--out", type=Path, help="folder for the scores (attempts.csv, ...) and participants.md")
    args = ap.parse_args(argv)
    variants = args.variant or ["full", "guess", "prior"]
    single_thread()
    levels = load_levels(args.levels)
    rows = read_human(args.attempts)
    sessions: Sessions = {}
    for r in rows:
        if r.Trial in levels:
            sessions.setdefault(r.Trial, {}).setdefault(r.ID, []).append(r)
    chosen = args.participant or representative(sessions, args.participants)
    n_all, later_all = _placements(sessions)
    n_sub, later_sub = _placements(sessions, set(chosen))
    print(f"participants {', '.join(chosen)}: {n_sub} placements ({later_sub} after a first one); "
          f"whole table {n_all} ({later_all})", file=sys.stderr)
    result = replay_sessions(rows, levels, variants, participants=chosen, n_samples=args.samples,
                             pool_factor=args.pool_factor, looks_factor=args.looks_factor, seed=args.seed,
                             progress=True)  # fmt: skip
    total = 0.0
    print(f"{'variant':8s} {'pool draws':>10s} {'pool cpu':>9s} {'session cpu':>11s} {'whole table cpu':>15s}")
    for v in variants:
        pools = result.cpu_pools[v]
        fresh_sub, fresh_all = (later_sub, later_all) if history_matters(v) else (n_sub, n_all)
        scored = result.cpu_sessions[v] / max(1, fresh_sub) * fresh_all
        total += pools + scored
        print(f"{v:8s} {result.pool_draws[v]:>10d} {result.cpu_pools[v]:>8.1f}s {result.cpu_sessions[v]:>10.1f}s "
              f"{(pools + scored) / 3600:>14.2f}h")  # fmt: skip
    print(f"subset CPU {sum(result.cpu_pools.values()) + sum(result.cpu_sessions.values()):.0f} s; whole table "
          f"{total / 3600:.2f} CPU-hours = {total / 3600 / args.workers:.2f} h on {args.workers} workers")
    if args.out:
        write_outputs(result.scores, variants, args.out)
        (args.out / "participants.md").write_text(participants_markdown(result.scores, variants), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
