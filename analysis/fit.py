"""Fit the full model's tuned parameters to the published human data (``vtlab model fit``).

Two stages, each a maximum-likelihood fit to what people did on the levels:

1. **The prior** (``sigma_x``, ``sigma_y``, ``prior_uniform``, ``prior_contact``, ``sigma_contact``,
   ``prior_edge``, ``prior_top``, ``sigma_top``, ``prior_support``, ``sigma_support``, ``tool_size``):
   the log-likelihood of every participant's first placement under the object prior, in closed form
   on a legality grid (``analysis.model.likelihood``): a grid over the spreads and the uniform share
   over ranges wide enough to hold the optimum (spreads from 5 to 1,600 units, uniform shares from 0
   to 0.6) without the contact share, then a grid over the contact share (0-0.4) and its spread
   (3-60 units) at the best of those, then over the share of clicks at an object's ends (0-1)
   together with sigma_x (their spread), then over the share of drops from the top of the scene
   (0-0.6) and their spread (2-60 units), then over the share of tools resting under an object
   (0-0.45) and their spread (1-50 units), then over how much the objects' chances of drawing a
   click follow the areas of their boxes (``object_size``, -1 to 3), then over how much the tools'
   chances follow their areas (``tool_size``, -1 to 2: area ** tool_size), then L-BFGS-B over all
   twelve from the best grid point.
   No simulation: on the 20 original levels about 4 minutes on the idle machine (the legality grids
   and where each tool rests under each object, then the search). The density over the grid is
   each cell's exact mean, so a spread narrower than a cell cannot win by falling between cell
   centres (at the centres' values a planted prior lost to a spurious 1-unit support spread).
   The newest shares and what they bought, in mean log-likelihood per first placement (uniform
   -12.983): drops from the top (43 % of people's first placements lie in the top 100 units of the
   scene) -12.403 -> -12.186; tools resting under an object (people put a tool within 5 units of a
   surface in 32 % of first placements; a prop in Bridge's pit, a strut under Table_A's end, a bar
   across Prevention_A's gap) -12.186 -> -11.908, with 0.43 of the clicks, most of the contact
   share's 0.18 going to it (0.04 left). The full-model objective at the shipped stage-2 point
   (act threshold 1.0, the same noise; 20 runs, seed 1) went -20,837 -> -20,896 -> -20,675: the
   support share's gain is far beyond the up to 35 nats of unpaired ties (see below), the top
   share's was not.
2. **The simulation and the act rule** (``act_threshold``, ``collision_direction``,
   ``collision_elasticity``), the prior held at stage 1's values; with ``--grid prior_contact=...``
   and ``--grid sigma_contact=...`` the contact share and its spread are searched here too, under
   the full model (imagination decides which of the prior's clicks become first placements, so
   the share that explains first placements best under the prior alone need not be the one that
   does once the model simulates). Not by default: at the affordable budget (6 runs and 10 more
   first placements per level) two points that differ only in ``sigma_contact`` 15.0 against
   15.09 scored 390 nats apart -- a tiny change of parameters sends the chaotic rollouts elsewhere,
   so common random numbers do not cancel the noise -- while the contact shares 0.05-0.6 spanned
   700 nats, not separable from it (2026-12-18). The act threshold is separable at 20 runs per
   level (about 3 minutes a point on 2 cores): 0.6 scored -21,132, 0.8 -21,220, 0.9 -20,927, 0.95
   -20,874 and 1.0 -20,837, both terms (first placements and attempts) preferring the high values.
   The collision noise is not separable beyond its low end (2026-12-22, same budget, threshold 1.0):
   direction 0.02 scored -21,169, 0.05 -20,837, 0.1 -20,856 and 0.2 -20,824; elasticity (at
   direction 0.2) 0.1 -20,963, 0.2 -20,824 and 0.4 -20,810. Within 0.05-0.2 and 0.2-0.4 the
   differences are at most 35 nats and not monotone (0.1 below both its neighbours), against the
   390 nats that a change of 0.09 units in sigma_contact made at 6 runs: ties, so the shipped 0.05
   and 0.2 stay; too little noise (direction 0.02, elasticity 0.1) is clearly worse.
   Fitted again at 40 runs per level under today's model (2026-12-24; threshold 0.9, explore_share
   0.75, real_failure_discount 0.8, the prior kept), at two seeds, because one seed's stream noise is
   as large as the differences. Seed 1: (direction, elasticity) (0.2, 0.4) -20,280, (0.3, 0.4)
   -20,287, (0.05, 0.2) -20,294 (then shipped), (0.05, 0.4) -20,345, (0.3, 0.2) -20,380, (0.2, 0.2)
   -20,400. Seed 2: (0.05, 0.4) -20,288, (0.05, 0.6) -20,314, (0.2, 0.6) -20,345, (0.2, 0.4) -20,442,
   (0.05, 0.2) -20,560, (0.2, 0.2) -20,643. Elasticity 0.2 is never the best; summed over both seeds
   (0.05, 0.4) scores -40,633, (0.2, 0.4) -40,722 and (0.05, 0.2) -40,854, and 0.4 beats 0.6 at
   seed 2 at both directions. So elasticity 0.4 ships, direction stays 0.05; the first-placement term
   carries the gain (seed 2: -17,650 against -17,943), the attempts term hardly moves (-2,638
   against -2,616).
   With the imagined rollouts on the original engine, as the real attempts (2026-12-23; the support
   share's prior, same budget and seed), the shipped point scored -20,582 against -20,675 on
   Chipmunk 7's contacts, and the threshold again preferred 1.0 (0.9 -20,618, 0.95 -20,667).
   The same fit after the original engine's broad phase moved to Chipmunk 7's tree (which changes the
   collision noise's random stream, not the physics) gave 0.9 -20,667, 0.95 -21,027 and 1.0 -20,749:
   a new stream moves the same points by 85-360 nats at 20 runs, more than the thresholds differ, so
   the threshold was fitted again at 40 runs per level (25 minutes on 2 cores): 0.8 -20,478,
   0.85 -20,362, 0.9 -20,357 (shipped) and 1.0 -20,422; the first-placement term decides (-17,735 at
   0.85 to -17,887 at 0.8), the attempts term is nearly flat (-2,592 to -2,627).
   The memory's share of fresh proposals (``explore_share``, until then a fixed 0.5) is fitted here
   too since 2026-12-23, after Expected Improvement began to work on what the memory knows
   (``GPMemory.known_values``); same budget, threshold 0.9, the prior kept (``--keep-prior``):
   0.25 -20,381, 0.5 -20,428, 0.75 -20,358 (shipped) and 1.0 -20,421. The two terms disagree: first
   placements prefer 0.75 and 0.25 (-17,731, -17,739; 1.0 -17,858), attempts prefer 1.0 (-2,563;
   0.75 -2,627), and the spread (70 nats) is within a stream's noise, so 0.75 is the likeliest
   value, not a sharply identified one.
   The memory's tool weights (``tool_lr``, 2026-12-24; the other values as shipped, same budget):
   0 -20,358 (shipped: the same value as before the weights existed, as common random numbers
   promise), 0.5 -20,440, 1 -20,459, 2 -20,426. First placements prefer 0 (-17,731 against
   -17,801 to -17,878); attempts are flat except at 1 (-2,581 against -2,625). So the tools stay
   uniform. Not in the default grid (``--grid tool_lr=...`` searches it): four more points of
   stage 2 for a value the data do not want.
   How much a real failure counts in the memory (``real_failure_discount``, until then a fixed 0.5;
   2026-12-24, same budget, tool_lr 0): 0.3 -20,374, 0.5 -20,358, 0.8 -20,317 (best, shipped) and
   1.0 -20,334. The attempts term prefers every value above 0.5 (-2,571 to -2,578 against -2,627),
   the first placements 0.5 and 0.8 (-17,731, -17,740; 0.3 -17,802). The margin (41 nats) is
   within a stream's noise, as for explore_share, but agrees with 250 runs of both values (RMSE 2.13
   against 2.16, repeats 9.7 % against 5.2 %, people 12.2 %). Searched with ``--grid``, not by
   default. The shipping fit (the same command with ``--grid real_failure_discount=0.5,0.8,1.0``,
   on another machine the same day) gave 0.5 -20,335, 0.8 -20,294 (shipped) and 1.0 -20,404: the
   same order, values moved by up to 70 nats. That machine's CPU differed (it ran the model twice
   as fast), and the BLAS kernels OpenBLAS picks for a CPU change the runs
   (``analysis.model.numerics``; the provenance now names the stack). Twice on one machine the fit
   gives the same figures to the decimal.
   Gravity noise (``gravity_noise``, the factor on gravity of the original model's noise; 2026-12-24,
   same budget, the other values as shipped), at two seeds: 0 -20,288 / -20,346 (seed 2 / seed 1),
   0.1 -20,340 / -20,480, 0.2 -20,385 / -20,382 (the seed-1 value of 0 is the elasticity fit's, same
   code and stream). At seed 2 the first-placement term decides (-17,650 against -17,741 and
   -17,749); the attempts term prefers 0.1 there (-2,599 against -2,638). So it stays 0, fitted
   rather than assumed; searched with ``--grid``, not by default.
   Acting on an earlier attempt's proposal when none of this attempt's reaches the threshold
   (``fallback_recall``, 2026-12-24, same budget, one stream per run as described next): 0 -20,512 /
   -20,412 (seed 2 / seed 1), 1 -20,519 / -20,428. The first-placement term is the same at both
   values (-17,882 / -17,789), so the attempts term decides, and it prefers 0 at both seeds
   (-2,630 against -2,637; -2,623 against -2,639). So 0 ships; ``--grid fallback_recall=...``.
   Where an imagined rollout puts the tool (``placement_noise``, a normal shift of the click per
   rollout; 2026-12-24, same budget, recall 0): 0 -20,512 / -20,412 (seed 2 / seed 1), 5 -20,467 /
   -20,385, 10 -20,403 / -20,289, 15 -20,422 / -20,348. Summed over the seeds 0 -40,924, 5 -40,852,
   10 -40,691 and 15 -40,770: 10 is the best value at both seeds, by 232 nats over 0, and the
   first-placement term carries it (-17,764 against -17,882 at seed 2, -17,679 against -17,789 at
   seed 1; the attempts term moves by -9 and +13). Yet at 10 the model plays less like people at
   250 runs per level (RMSE of attempts 2.09 against 2.01, attempts r 0.69 against 0.72;
   ``ModelParams``' doc), so the default stays 0: a case where the first placements' likelihood
   and the per-level behaviour disagree, and the behaviour decides. ``--grid placement_noise=...``.
   How large the noise is, on the new streams at the shipped point (placement noise 0): seeds 1-4
   score -20,412, -20,512, -20,437 and -20,530, the first-placement term -17,789, -17,882, -17,775
   and -17,864 (SD 53), the attempts term -2,623, -2,630, -2,662 and -2,666 (SD 22). With 100 extra first
   placements per level instead of 10 (``--samples 100``, 232 s a point instead of about 150) the
   first-placement term rises by 387 nats on average (-17,346, -17,475, -17,464, -17,474: the
   density's small-sample bias shrinks), but its SD across seeds does not fall (63), so more draws
   do not make values easier to tell apart. A difference between two
   points is paired and smaller, but not small: ``real_failure_discount`` 0.5 / 0.8 / 1.0 scored
   -2,661 / -2,630 / -2,636 in the attempts term at seed 2 and -2,613 / -2,623 / -2,616 at seed 1,
   0.8 best at one seed and worst at the other. So the recall's margins (7 and 16 nats, the same
   sign at both seeds) say "not better", not "worse", and the discount stays at 0.8 (summed over
   the two seeds 0.8 -5,253, 1.0 -5,252, 0.5 -5,274: a tie with 1.0).
   A real outcome's correction of the imagined values nearby was taken against the posterior mean,
   which with a tool's amplitude fitted to its lower bound shrinks a 0.94 near miss to about 0.3,
   so a failure could raise its neighbourhood. Taken against what imagination said of the action,
   and at most 0 for a failure (2026-12-24, same budget, seed 2): the shipped point scores -20,541
   against -20,512, all of it in the attempts term (-2,659 against -2,630; first placements
   -17,882 at both, as they must be), and the discount's order is unchanged: 0.5 -20,557, 0.8
   -20,541, 1.0 -20,558. The attempts term prefers the old correction by 29 nats, yet 250 runs of
   the fixed model play more like people (RMSE 1.985 against 2.01, attempts r 0.733 against 0.72,
   accuracy r 0.726 against 0.70; ``docs/model.md``): the fix ships, the issue's measure being the
   behaviour, and the shipping fit's objective is the fixed model's.
   With the objects' chances by size (``object_size``, 2026-12-25) stage 1 moves to -11.821 nats
   per first placement (object_size 1.92, tool_size 0.33; -11.908 before), the old stage-2 point
   then scores -20,256, and a search of stage 2 around it (same budget, seed 2; threshold 0.9, 1 x
   direction 0.05, 0.1, 0.2, then elasticity 0.4, 0.8, 1.2 at 1 and 0.1) ships 1 / 0.1 / 0.8 at
   -20,246 (1.2: -20,336). Its threshold 1 acts only on what imagination says solves; the noisier
   elasticity makes fewer placements look sure, so the model tries more before it solves, as
   people do (see ``ModelParams``' ``object_size`` entry for the screens).
   Per level, ``runs`` full-model runs and ``samples`` more draws of its first placement, with the
   same random numbers for every parameter set (common random numbers, so differences between sets
   are not seed noise): each run and the extra draws have a stream of their own (since 2026-12-24;
   the figures above up to the gravity noise's are from one stream per level, which every run drew
   from in turn). So a parameter that acts only after a run's first attempt
   (``real_failure_discount``, ``fallback_recall``) leaves the first-placement term exactly as it
   was, and only the attempts term tells its values apart. With one stream, what such a parameter
   changed in a run's later attempts moved every later run's first placement, and with it the
   first-placement term, by 150 nats and more. The shipped point itself scores -17,882 on the new
   streams at seed 2 against -17,650 on the old, so the figures above are each one draw of a noise
   of that size. The objective is the log-likelihood of the people's data under the model:

   - *first placements* (the paper's target): each person's first placement under a density
     estimated from the model's first placements (``analysis.sessions.density``);
   - *attempts* (``objective="both"``, the default): each person's number of placements to solve
     the level (1-10, or "not within 10") under the model runs' distribution of it (add-0.5
     smoothing). First placements alone hardly identify the act threshold -- it mostly decides how
     many attempts a run takes -- so the default adds this term; ``objective="first"`` is the
     paper's fit.

   Search: coordinate search over a grid per parameter (each round sweeps every parameter in turn,
   the others at the best values so far), or the full grid. Evaluations are cached and run over a
   process pool with a progress bar.

Output: the fitted values, the likelihood surface (every evaluated point) as CSV, a picture of the
sweeps, the prior's per-level table, and with ``ship=True`` ``analysis/model/fitted_params.json``:
the model's defaults from then on, with their provenance (data file hash, command, seed, objective).
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize

from analysis.attempts import HumanAttempt
from analysis.compare.outcomes import human_outcomes
from analysis.model.agent import ModelState, run_model
from analysis.model.likelihood import LegalGrid, Placement, legal_grid, score_prior, total
from analysis.model.numerics import numeric_stack
from analysis.model.params import (
    DEFAULT_PARAMS,
    FITTED_FILE,
    FITTED_NAMES,
    PRIOR_NAMES,
    STAGE2_NAMES,
    ModelParams,
    PriorShape,
    fitted_file,
)
from analysis.parallel import progress_bar, run_tasks
from analysis.sessions.density import DEFAULT_DENSITY, DensitySettings, PlacementDensity
from game.level import Level
from game.settings import ENGINE_VERSION, contacts_name

PRIOR_PARAMS = PRIOR_NAMES  # stage 1
# stage 2, under the full model: the act rule, the noise, the memory's share of fresh proposals, (given a
# --grid) its tool weights' rate and how much a real failure counts, and the prior's contact share
FIT_PARAMS = (*STAGE2_NAMES, "prior_contact", "sigma_contact")
PRIOR_GRID: dict[str, tuple[float, ...]] = {
    "sigma_x": (5.0, 10.0, 20.0, 40.0, 80.0, 160.0, 320.0),
    "sigma_y": (10.0, 25.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1600.0),
    "prior_uniform": (0.001, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6),
    "prior_contact": (0.0, 0.05, 0.1, 0.2, 0.4),
    "sigma_contact": (3.0, 8.0, 15.0, 30.0, 60.0),
    "prior_edge": (0.0, 0.25, 0.5, 0.75, 1.0),
    "prior_top": (0.0, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6),
    "sigma_top": (2.0, 5.0, 10.0, 20.0, 40.0, 60.0),
    "prior_support": (0.0, 0.05, 0.1, 0.2, 0.3, 0.45),
    "sigma_support": (1.0, 3.0, 6.0, 12.0, 25.0, 50.0),
    "tool_size": (-1.0, -0.5, 0.0, 0.25, 0.5, 1.0, 2.0),
    "object_size": (-1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0),
}
DEFAULT_GRID: dict[str, tuple[float, ...]] = {
    "act_threshold": (0.6, 0.8, 0.9, 0.95, 1.0),
    "collision_direction": (0.02, 0.05, 0.1, 0.2, 0.4),
    "collision_elasticity": (0.02, 0.1, 0.2, 0.4),
    "explore_share": (0.25, 0.5, 0.75, 1.0),
}  # tool_lr, real_failure_discount, gravity_noise, fallback_recall, placement_noise, prior_contact and
# sigma_contact: as shipped unless given a --grid (module doc)
OBJECTIVES = ("both", "first")
UNSOLVED = 11  # the attempts category of "not solved within 10"
Point = tuple[float, ...]  # values of FIT_PARAMS, in that order


def first_placements(rows: Sequence[HumanAttempt]) -> dict[str, list[Placement]]:
    """Per level: each participant's first placement (tool, x, y), participants in name order."""
    first: dict[tuple[str, str], HumanAttempt] = {}
    for r in rows:
        key = (r.Trial, r.ID)
        if key not in first or r.AttemptNum < first[key].AttemptNum:
            first[key] = r
    out: dict[str, list[Placement]] = {}
    for (level, _), r in sorted(first.items()):
        out.setdefault(level, []).append((r.Tool, r.PosX, r.PosY))
    return out


def attempt_categories(rows: Sequence[HumanAttempt], max_attempts: int = 10) -> dict[str, tuple[int, ...]]:
    """Per level: each participant's placements to the first success, ``UNSOLVED`` if not within 10.

    A participant solved by SuccessTrial alone (the solving placement is not in the log) is taken to
    have solved with the placement after the last logged one, as when the shipped fit was made.
    """
    out: dict[str, tuple[int, ...]] = {}
    for level, o in human_outcomes(rows).items():
        at = np.where(o.solved_reported & ~o.solved, o.attempts + 1, o.solved_at)
        out[level] = tuple(int(k) if k <= max_attempts else UNSOLVED for k in at)
    return out


@dataclass(frozen=True)
class EvalTask:
    level: Level
    params: ModelParams
    placements: tuple[Placement, ...]
    categories: tuple[int, ...]
    runs: int
    samples: int
    seed: int
    density: DensitySettings


@dataclass(frozen=True)
class LevelFit:
    """What one parameter set gives on one level: the two log-likelihoods and the run statistics."""

    first: float  # sum of log-densities of people's first placements
    attempts: float  # sum of log-probabilities of people's attempt categories
    mean_attempts: float
    accuracy: float

    def objective(self, objective: str) -> float:
        return self.first + (self.attempts if objective == "both" else 0.0)


def level_seed(seed: int, level_id: str) -> np.random.SeedSequence:
    """The same stream for every parameter set on a level (common random numbers)."""
    return np.random.SeedSequence([seed, zlib.crc32(level_id.encode())])


def evaluate_level(task: EvalTask) -> LevelFit:
    """The full model's runs and first placements on one level, scored against the people's."""
    # a stream per run and one for the extra first placements, so that what a parameter changes
    # after a run's first attempt leaves every first placement as it was
    streams = [np.random.default_rng(s) for s in level_seed(task.seed, task.level.id).spawn(task.runs + 1)]
    p = task.params
    firsts, cats = [], []
    state = ModelState(task.level, "full", p)
    for rng in streams[: task.runs]:
        attempts = run_model(task.level, "full", p, rng)
        firsts.append((state.tool_index(attempts[0].tool), attempts[0].x, attempts[0].y))
        cats.append(len(attempts) if attempts[-1].success else UNSOLVED)
    samples = np.array(firsts, dtype=float).reshape(-1, 3)
    if task.samples:
        samples = np.vstack([samples, state.sample_next(task.samples, streams[-1])])
    world = (task.level.world.width, task.level.world.height)
    density = PlacementDensity(samples, len(state.tools), world, task.density)
    first = float(sum(density.log_density(state.tool_index(t), x, y) for t, x, y in task.placements))
    counts = np.bincount(np.asarray(cats, dtype=int), minlength=UNSOLVED + 1)[1:] + 0.5
    log_p = np.log(counts / counts.sum())
    attempts_ll = float(sum(log_p[c - 1] for c in task.categories))
    used = [c if c != UNSOLVED else p.max_attempts for c in cats]
    accuracy = float(np.mean(np.array(cats) != UNSOLVED))
    return LevelFit(first, attempts_ll, float(np.mean(used)) if used else math.nan, accuracy)


# -- stage 1: the prior -------------------------------------------------------------------------


@dataclass
class PriorFit:
    best: dict[str, float]
    log_lik: float  # mean per first placement
    uniform_log_lik: float
    surface: list[dict[str, float]] = field(default_factory=list)


def fit_prior(
    grids: Mapping[str, LegalGrid],
    firsts: Mapping[str, Sequence[Placement]],
    grid: Mapping[str, Sequence[float]] = PRIOR_GRID,
) -> PriorFit:
    """The prior's spreads and shares of highest first-placement likelihood (two grids, then L-BFGS-B)."""

    def mean_ll(point: Mapping[str, float]) -> float:
        try:  # the prior's own check: shares that sum to 1 or more leave nothing around the objects
            shape = PriorShape(*(point[n] for n in PRIOR_PARAMS))
        except ValueError:
            return -1e9
        value = total(score_prior(grids, firsts, shape))
        return value if np.isfinite(value) else -1e9  # a spread too narrow to reach some placement

    surface: list[dict[str, float]] = []

    def sweep(names: Sequence[str], fixed: Mapping[str, float]) -> dict[str, float]:
        """Every grid combination of ``names`` with the others ``fixed``; returns the best row."""
        rows = []
        for values in itertools.product(*(grid[n] for n in names)):
            point = {**fixed, **dict(zip(names, values, strict=True))}
            rows.append({**point, "mean_log_lik": mean_ll(point)})
        surface.extend(rows)
        return max(rows, key=lambda r: r["mean_log_lik"])

    def held(names: Sequence[str]) -> dict[str, float]:
        """The best point so far without ``names`` (the values a sweep of them holds fixed)."""
        return {n: start[n] for n in PRIOR_PARAMS if n not in names}

    # the ends' clicks have the spread sigma_x: swept together, since spreads fitted without them can be
    # wider than theirs (a planted 0.7 at 10 units was lost to 0 at 20 when sigma_x was held)
    contact, edge, top = ("prior_contact", "sigma_contact"), ("sigma_x", "prior_edge"), ("prior_top", "sigma_top")
    support = ("prior_support", "sigma_support")
    off = {"prior_contact": 0.0, "sigma_contact": grid["sigma_contact"][0], "prior_edge": 0.0, "prior_top": 0.0}
    off |= {"sigma_top": grid["sigma_top"][0], "prior_support": 0.0, "sigma_support": grid["sigma_support"][0]}
    off |= {"tool_size": 0.0, "object_size": 0.0}
    start = sweep(PRIOR_PARAMS[:3], off)
    start = sweep(contact, held(contact))
    start = sweep(edge, held(edge))
    start = sweep(top, held(top))
    start = sweep(support, held(support))
    start = sweep(("object_size",), held(("object_size",)))  # which object, around which the others spread
    start = sweep(("tool_size",), held(("tool_size",)))  # which tool: apart from where, so last
    lo = [min(grid[n]) for n in PRIOR_PARAMS]
    hi = [max(grid[n]) for n in PRIOR_PARAMS]
    for i, name in enumerate(PRIOR_PARAMS):
        if name.startswith("sigma"):  # a spread stays positive whatever the grid
            lo[i] = max(lo[i], 1.0)
    res = minimize(  # numerical gradients; the objective is smooth in the spreads and the shares
        lambda v: -mean_ll(dict(zip(PRIOR_PARAMS, (float(x) for x in v), strict=True))),
        [start[n] for n in PRIOR_PARAMS],
        method="L-BFGS-B",
        bounds=list(zip(lo, hi, strict=True)),
        options={"eps": 1e-3, "maxiter": 60},
    )
    best = dict(zip(PRIOR_PARAMS, (float(v) for v in res.x), strict=True))
    if not np.all(np.isfinite(res.x)) or -float(res.fun) < start["mean_log_lik"]:  # keep the grid's best
        best = {n: start[n] for n in PRIOR_PARAMS}
    best = {n: round(v, 3) for n, v in best.items()}
    ll = mean_ll(best)
    uniform = total(score_prior(grids, firsts, PriorShape(1.0, 1.0)), "uniform")
    return PriorFit(best, ll, uniform, surface)


# -- stage 2: simulation and act rule ---------------------------------------------------------


@dataclass
class FitResult:
    """The best point, every evaluated point with its per-level results, and the sweeps."""

    best: dict[str, float]
    best_log_lik: float
    n_placements: int
    objective: str = "both"
    surface: dict[Point, dict[str, LevelFit]] = field(default_factory=dict)
    sweeps: list[tuple[int, str, list[float], list[float]]] = field(default_factory=list)  # round, name, xs, lls
    prior: PriorFit | None = None

    def total(self, point: Point) -> float:
        return float(sum(f.objective(self.objective) for f in self.surface[point].values()))


class Fitter:
    """Evaluates parameter points on levels (cached, in parallel) for the search strategies."""

    def __init__(
        self,
        levels: Mapping[str, Level],
        firsts: Mapping[str, list[Placement]],
        categories: Mapping[str, tuple[int, ...]] | None = None,
        *,
        base: ModelParams = DEFAULT_PARAMS,
        runs: int = 20,
        n_samples: int = 40,
        seed: int = 0,
        workers: int = 1,
        objective: str = "both",
        density: DensitySettings = DEFAULT_DENSITY,
        progress: bool = False,
    ):
        if objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
        if runs < 1 or runs + n_samples < 2:
            raise ValueError("need runs >= 1 and runs + samples >= 2 model first placements per level")
        self.levels = {lv: levels[lv] for lv in sorted(firsts) if lv in levels}
        if not self.levels:
            raise ValueError("no level with both a level file and people's first placements")
        for lv in self.levels:
            tools = set(self.levels[lv].tools)
            bad = sorted({t for t, _, _ in firsts[lv] if t not in tools})
            if bad:
                raise ValueError(f"level {lv}: people used tool(s) {', '.join(bad)} that the level file does not have")
        self.firsts = {lv: tuple(firsts[lv]) for lv in self.levels}
        self.categories = {lv: tuple((categories or {}).get(lv, ())) for lv in self.levels}
        if objective == "both" and not any(self.categories.values()):
            raise ValueError("objective 'both' needs people's attempt counts (categories)")
        self.base, self.runs, self.n_samples, self.seed = base, runs, n_samples, seed
        self.workers, self.objective, self.density, self.progress = workers, objective, density, progress
        self.surface: dict[Point, dict[str, LevelFit]] = {}

    def params(self, point: Point) -> ModelParams:
        return self.base.with_(**dict(zip(FIT_PARAMS, point, strict=True)))

    def valid(self, point: Point) -> bool:
        """Whether a point is a parameter set at all (e.g. the prior's shares must sum below 1)."""
        try:
            self.params(point)
        except ValueError:
            return False
        return True

    def evaluate(self, points: Sequence[Point]) -> list[float]:
        """Total objective of each point (new points are computed, in parallel; an invalid one is -inf)."""
        todo = [p for p in dict.fromkeys(points) if p not in self.surface and self.valid(p)]
        tasks = [
            EvalTask(
                self.levels[lv],
                self.params(p),
                self.firsts[lv],
                self.categories[lv],
                self.runs,
                self.n_samples,
                self.seed,
                self.density,
            )
            for p in todo
            for lv in self.levels
        ]
        with progress_bar(len(tasks), "fit", enabled=self.progress) as update:
            values = iter(run_tasks(evaluate_level, tasks, workers=self.workers, progress=update))
        for p in todo:
            self.surface[p] = {lv: next(values) for lv in self.levels}
        return [self._total(p) if p in self.surface else -math.inf for p in points]

    def _total(self, point: Point) -> float:
        return float(sum(f.objective(self.objective) for f in self.surface[point].values()))

    def _result(self, best: Point, sweeps: list[tuple[int, str, list[float], list[float]]]) -> FitResult:
        return FitResult(
            dict(zip(FIT_PARAMS, best, strict=True)),
            self._total(best),
            sum(len(f) for f in self.firsts.values()),
            self.objective,
            dict(self.surface),
            sweeps,
        )

    def coordinate(self, grid: Mapping[str, Sequence[float]], rounds: int = 2) -> FitResult:
        """Sweep each parameter over its grid in turn, keeping the best; stop early when a round changes nothing."""
        current: Point = tuple(float(getattr(self.base, n)) for n in FIT_PARAMS)
        best_ll = self.evaluate([current])[0]
        sweeps: list[tuple[int, str, list[float], list[float]]] = []
        for rnd in range(rounds):
            moved = False
            for i, name in enumerate(FIT_PARAMS):
                xs = sorted(set(float(v) for v in grid.get(name, ())) | {current[i]})
                points = [current[:i] + (x,) + current[i + 1 :] for x in xs]
                lls = self.evaluate(points)
                sweeps.append((rnd, name, xs, lls))
                j = int(np.argmax(lls))
                if lls[j] > best_ll:
                    current, best_ll, moved = points[j], lls[j], True
            if not moved:
                break
        return self._result(current, sweeps)

    def full_grid(self, grid: Mapping[str, Sequence[float]]) -> FitResult:
        """Every combination of the grid values (parameters without a grid stay at the base value)."""
        axes = [sorted(set(float(v) for v in grid.get(n, ()))) or [float(getattr(self.base, n))] for n in FIT_PARAMS]
        points = list(itertools.product(*axes))
        lls = self.evaluate(points)
        return self._result(points[int(np.argmax(lls))], [])


def at_edge(result: FitResult, grid: Mapping[str, Sequence[float]]) -> list[str]:
    """Fitted parameters that sit at the end of their grid (the optimum may lie beyond it)."""
    out = []
    for name, value in result.best.items():
        values = sorted(grid.get(name, ()))
        if len(values) > 1 and value in (values[0], values[-1]):
            out.append(f"{name} = {value:g} is at the edge of its grid {values[0]:g}..{values[-1]:g}")
    return out


def parse_grid(
    specs: Sequence[str], base: Mapping[str, Sequence[float]] = DEFAULT_GRID
) -> dict[str, tuple[float, ...]]:
    """``name=v1,v2,...`` options on top of ``base``; ValueError naming the bad one."""
    grid = {k: tuple(v) for k, v in base.items()}
    for spec in specs:
        name, sep, values = spec.partition("=")
        name = name.strip()
        if not sep or name not in FIT_PARAMS:
            raise ValueError(f"--grid {spec!r}: write NAME=v1,v2,... with NAME one of {', '.join(FIT_PARAMS)}")
        try:
            grid[name] = tuple(float(v) for v in values.split(",") if v.strip())
        except ValueError:
            raise ValueError(f"--grid {spec!r}: the values must be numbers separated by commas") from None
        if not grid[name]:
            raise ValueError(f"--grid {spec!r}: give at least one value")
    return grid


def surface_rows(result: FitResult) -> list[dict[str, Any]]:
    """One row per evaluated point: the parameters, the objective, and per-level terms."""
    rows = []
    for point, per_level in sorted(result.surface.items(), key=lambda kv: -result.total(kv[0])):
        rows.append(
            {
                **dict(zip(FIT_PARAMS, point, strict=True)),
                "objective": result.total(point),
                "log_lik_first": float(sum(f.first for f in per_level.values())),
                "log_lik_attempts": float(sum(f.attempts for f in per_level.values())),
                **{f"attempts_{lv}": f.mean_attempts for lv, f in per_level.items()},
                **{f"accuracy_{lv}": f.accuracy for lv, f in per_level.items()},
            }
        )
    return rows


def plot_sweeps(result: FitResult, path: Path) -> Path:
    """One panel per parameter: the objective along each sweep of it, the fitted value marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.4 * len(FIT_PARAMS), 3.4), dpi=100)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.08, right=0.99, bottom=0.17, top=0.85, wspace=0.35)
    for ax, name in zip(fig.subplots(1, len(FIT_PARAMS)), FIT_PARAMS, strict=True):
        for rnd, swept, xs, lls in result.sweeps:
            if swept == name:
                ax.plot(xs, lls, marker="o", label=f"round {rnd + 1}")
        ax.axvline(result.best[name], color="grey", linestyle="--", linewidth=1)
        ax.set_xlabel(name)
        ax.set_title(f"fit {result.best[name]:g}", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.axes[0].set_ylabel(f"log-likelihood ({result.objective})")
    fig.suptitle(f"full model, {result.n_placements} participants' levels: best objective {result.best_log_lik:.1f}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")
    return path


def write_fit(result: FitResult, out: Path) -> list[Path]:
    """fitted.csv (the best values), surface.csv (every point), surface.png (the sweeps), prior.csv."""
    from analysis.sessions.summary import write_csv

    best = {**(result.prior.best if result.prior else {}), **result.best}
    fitted: list[dict[str, Any]] = [{"parameter": n, "value": v} for n, v in best.items()]
    fitted += [
        {"parameter": "objective", "value": result.best_log_lik},
        {"parameter": "first_placements", "value": result.n_placements},
    ]
    paths = [write_csv(out / "fitted.csv", fitted), write_csv(out / "surface.csv", surface_rows(result))]
    if result.sweeps:
        paths.append(plot_sweeps(result, out / "surface.png"))
    if result.prior is not None:
        paths.append(write_csv(out / "prior.csv", [dict(row) for row in result.prior.surface]))
    return paths


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _kept_prior(base: ModelParams) -> dict[str, Any] | None:
    """The shipped fit's provenance when ``base`` holds exactly its prior (what ``--keep-prior`` keeps), else None."""
    shipped = fitted_file()
    if base.prior_shape != ModelParams(**shipped["params"]).prior_shape:
        return None
    return dict(shipped["provenance"])


def ship(result: FitResult, base: ModelParams, provenance: dict[str, Any], path: Path) -> Path:
    """Write the fitted values as the model's defaults (``fitted_params.json``) with their provenance."""
    values = {n: float(getattr(base, n)) for n in FITTED_NAMES}
    values.update(result.prior.best if result.prior else {})
    values.update(result.best)
    data = {"params": {n: values[n] for n in FITTED_NAMES}, "provenance": provenance}
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return path


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``vtlab model fit`` (for the command module that registers it)."""
    p.add_argument("--human", type=Path, required=True, help="human attempts CSV (published layout or export)")
    p.add_argument(
        "--levels",
        type=Path,
        action="append",
        required=True,
        help="folder of level files, vtlab or original format (may be repeated)",
    )
    p.add_argument("--level", action="append", default=None, metavar="ID", help="only these levels")
    p.add_argument("--method", choices=("coordinate", "grid"), default="coordinate")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2,...",
        help=f"values to try for a parameter (defaults: {'; '.join(f'{k}={v}' for k, v in DEFAULT_GRID.items())})",
    )
    p.add_argument("--rounds", type=int, default=2, help="coordinate-search rounds (default 2)")
    p.add_argument("--runs", type=int, default=20, help="model runs per level and point (default 20)")
    p.add_argument("--samples", type=int, default=40, help="more model first placements per level and point")
    p.add_argument("--objective", choices=OBJECTIVES, default="both", help="both (default) or first placements only")
    p.add_argument("--keep-prior", action="store_true", help="do not fit the prior; keep its current values")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument(
        "--param",
        action="append",
        default=None,
        metavar="NAME=VALUE",
        help="fixed model parameter (the starting point for the fitted ones)",
    )
    p.add_argument("--out", type=Path, default=Path("model-fit"), help="folder for the results (default model-fit)")
    p.add_argument("--ship", action="store_true", help=f"write the result as the model's defaults ({FITTED_FILE.name})")
    p.add_argument("--no-progress", action="store_true")


def main(args: argparse.Namespace) -> int:
    """``vtlab model fit``: run the fit from parsed arguments and print the fitted values."""
    from analysis.attempts import read_human
    from analysis.parallel import default_workers
    from game.level import load_levels

    base = ModelParams.from_strings(args.param or [])
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1 or args.runs < 1 or args.samples < 0 or args.rounds < 1:
        raise ValueError("--workers, --runs and --rounds must be >= 1, --samples >= 0")
    grid = parse_grid(args.grid)
    table_notes: list[str] = []
    rows = read_human(args.human, notes=table_notes)
    problems: list[str] = []
    levels = load_levels(*args.levels, problems=problems)
    firsts = first_placements(rows)
    if args.level:
        firsts = {lv: f for lv, f in firsts.items() if lv in args.level}
    skipped = sorted(set(firsts) - set(levels))
    for note in table_notes + problems + ([f"no level file for {', '.join(skipped)}: left out"] if skipped else []):
        print(f"note: {note}")
    firsts = {lv: f for lv, f in firsts.items() if lv in levels}
    prior_fit = None
    if not args.keep_prior:
        grids = {lv: legal_grid(levels[lv]) for lv in firsts}
        prior_fit = fit_prior(grids, firsts)
        print(
            f"prior: {', '.join(f'{n} = {v:g}' for n, v in prior_fit.best.items())}: "
            f"{prior_fit.log_lik:.3f} nats per first placement (uniform over legal placements {prior_fit.uniform_log_lik:.3f})"
        )
        base = base.with_(**prior_fit.best)
    fitter = Fitter(
        levels,
        firsts,
        attempt_categories(rows),
        base=base,
        runs=args.runs,
        n_samples=args.samples,
        seed=args.seed,
        workers=workers,
        objective=args.objective,
        progress=not args.no_progress,
    )
    result = fitter.coordinate(grid, args.rounds) if args.method == "coordinate" else fitter.full_grid(grid)
    result.prior = prior_fit
    print(
        f"fitted on {result.n_placements} first placements, {len(fitter.levels)} level(s), "
        f"{len(result.surface)} points: objective ({args.objective}) {result.best_log_lik:.2f}"
    )
    for name, value in result.best.items():
        print(f"  {name} = {value:g}")
    for warning in at_edge(result, grid):
        print(f"warning: {warning}; widen it with --grid")
    for path in write_fit(result, args.out):
        print(f"wrote {path}")
    if args.ship:
        kept = _kept_prior(base) if prior_fit is None else None
        provenance = {
            "data": args.human.name,
            "data_sha256": file_sha256(args.human),
            "levels": sorted(fitter.levels),
            "command": getattr(args, "command_line", "vtlab model fit"),
            "seed": args.seed,
            "objective": args.objective,
            "objective_value": round(result.best_log_lik, 3),
            "prior_mean_log_lik": round(prior_fit.log_lik, 4) if prior_fit else (kept or {}).get("prior_mean_log_lik"),
            "uniform_mean_log_lik": (
                round(prior_fit.uniform_log_lik, 4) if prior_fit else (kept or {}).get("uniform_mean_log_lik")
            ),
            "runs": args.runs,
            "samples": args.samples,
            "engine": ENGINE_VERSION,
            "numerics": numeric_stack(),
            "real_attempts": contacts_name(base.settings),
            "imagined_rollouts": contacts_name(base.imagined_settings),
            "fitted_at": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        }
        if kept is not None:  # --keep-prior with the shipped prior: say which fit it came from
            provenance["prior_fitted_by"] = kept.get("prior_fitted_by", kept.get("command"))
        print(f"wrote {ship(result, base, provenance, FITTED_FILE)} (the model's defaults from now on)")
    return 0
