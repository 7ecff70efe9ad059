"""How many model draws a predicted placement needs: the density estimate's error against draw count.

    python benchmarks/sessions_density.py                       # prior and full, 5 participants
    python benchmarks/sessions_density.py --variant prior --placements 0

``vtlab analysis sessions`` scores a person's placement by a kernel density of ``n`` model draws.
Here each placement of a few participants (the same subset as benchmarks/sessions_speed.py) is
scored with ``n`` in ``--n`` (several independent sets each) against a reference density of
``--reference`` draws, and the error is reported per placement (bias and spread of the
log-likelihood) and per participant (of the total over their placements, which decides the best
variant). Prior draws are cheap, so every placement is used; full-model draws cost the whole
proposal loop, so ``--placements`` of them (after a first one, at random) are used. (For a variant
without memory the reference and the draws are one pool per level, as in the replay itself.)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from analysis.attempts import HumanAttempt, read_human
from analysis.model.agent import ModelState
from analysis.model.params import ModelParams
from analysis.parallel import single_thread
from analysis.sessions.density import DEFAULT_DENSITY, DensitySettings, PlacementDensity
from analysis.sessions.session import history_matters, real_outcome, session_placements, subset
from game.level import Level, load_levels

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sessions_speed import HUMANS, LEVELS, Sessions, representative  # noqa: E402


def _log_lik(
    samples: np.ndarray, level: Level, state: ModelState, p: HumanAttempt, settings: DensitySettings
) -> float:
    world = (level.world.width, level.world.height)
    density = PlacementDensity(samples, len(state.tools), world, settings)
    return density.log_density(state.tool_index(p.Tool), p.PosX, p.PosY)


def errors(
    cases: list[tuple[Level, list[HumanAttempt], int]],
    variant: str,
    ns: list[int],
    reference: int,
    sets: int,
    settings: DensitySettings = DEFAULT_DENSITY,
) -> dict[int, list[tuple[str, int, float]]]:
    """Per n: (participant, set, log-lik error against the reference) of every case and set."""
    params = ModelParams()
    rng = np.random.default_rng(0)
    out: dict[int, list[tuple[str, int, float]]] = {n: [] for n in ns}
    pools: dict[str, np.ndarray] = {}  # a variant without memory predicts every placement of a level alike
    for level, rows, k in cases:
        state = ModelState(level, variant, params)
        for p in rows[:k]:
            state.observe_real(p.Tool, p.PosX, p.PosY, real_outcome(level, p, params)[0])
        person = rows[k]
        if history_matters(variant) or level.id not in pools:
            pools[level.id] = state.sample_next(reference + sets * max(ns), rng)
        pool = pools[level.id]
        truth = _log_lik(pool[:reference], level, state, person, settings)
        rest = pool[reference:]
        for n in ns:
            for j in range(sets):
                out[n].append((person.ID, j, _log_lik(subset(rest, n, rng), level, state, person, settings) - truth))
    return out


def report(variant: str, errs: dict[int, list[tuple[str, int, float]]]) -> None:
    for n, rows in errs.items():
        e = np.array([v for _, _, v in rows])
        totals: dict[tuple[str, int], float] = {}
        for pid, j, v in rows:
            totals[(pid, j)] = totals.get((pid, j), 0.0) + v
        t = np.array(list(totals.values()))
        print(f"{variant:6s} n={n:<4d} cases {len(e):4d}: log-lik error per placement mean {e.mean():+.3f}, "
              f"sd {e.std(ddof=1):.3f}, median |e| {np.median(np.abs(e)):.3f}; per participant total "
              f"mean {t.mean():+.1f}, sd {t.std(ddof=1):.1f}")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--variant", action="append", default=None, help="default: prior and full")
    ap.add_argument("--n", type=int, action="append", default=None, help="draw counts (default 10, 20, 50)")
    ap.add_argument("--reference", type=int, default=400, help="draws of the reference density (default 400)")
    ap.add_argument("--sets", type=int, default=2, help="independent sets per n (default 2)")
    ap.add_argument("--placements", type=int, default=12, help="full-model placements to use (default 12)")
    ap.add_argument("--participants", type=int, default=5)
    ap.add_argument("--bandwidth", type=float, default=None, help="a fixed KDE bandwidth (default: Scott's rule)")
    args = ap.parse_args(argv)
    settings = DensitySettings(bandwidth=args.bandwidth)
    single_thread()
    levels = load_levels(LEVELS)
    sessions: Sessions = {}
    for r in read_human(HUMANS):
        if r.Trial in levels:
            sessions.setdefault(r.Trial, {}).setdefault(r.ID, []).append(r)
    chosen = set(representative(sessions, args.participants))
    ns = args.n or [10, 20, 50]
    for variant in args.variant or ["prior", "full"]:
        cases = [
            (levels[lv], placements, k)
            for lv, by_pid in sorted(sessions.items())
            for pid, rows in sorted(by_pid.items())
            if pid in chosen
            for placements in [session_placements(rows)]
            for k in range(len(placements))
        ]
        if history_matters(variant):
            later = [c for c in cases if c[2] > 0]
            pick = np.random.default_rng(1).choice(len(later), size=min(args.placements, len(later)), replace=False)
            cases = [later[i] for i in sorted(pick)]
        print(f"{variant}: {len(cases)} placements of {', '.join(sorted(chosen))}", file=sys.stderr)
        report(variant, errors(cases, variant, ns, args.reference, args.sets, settings))
    return 0


if __name__ == "__main__":
    sys.exit(main())
