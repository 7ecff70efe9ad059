"""Draw random levels from a template, keep the ones its strategy solves, count the discards.

Draw ``k`` of a run with seed ``S`` uses its own generator, ``SeedSequence(S, spawn_key=(k,))``,
so the same seed gives the same levels, and a level does not depend on how many draws before it
were discarded or how long their search took.

A draw is kept when
1. it is a valid level (``parse_level``) and every object lies inside the world;
2. no two objects overlap by more than ``OVERLAP_TOLERANCE`` in the initial scene;
3. it is not solved without a tool;
4. the template's strategy finds a placement that solves it with one of its tools.
Otherwise it is discarded and counted under the first check it failed.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analysis.generators.roles import Scene, analyse
from analysis.generators.strategy import find_solution
from analysis.generators.templates import Template, vary
from game.level import Level, LevelError, parse_level, write_level
from game.settings import DEFAULT, ENGINE_VERSION
from game.simulate import simulate
from game.world import build_world

# Penetration (world units) tolerated between two objects of a generated scene: resting contacts
# sit within pymunk's collision slop (0.1); more than this means the draw built overlapping parts.
OVERLAP_TOLERANCE = 1.0
REASONS = ("invalid", "overlap", "solved_without_tool", "no_solution_found")


@dataclass
class GenerationReport:
    template: str
    seed: int
    kept: int = 0
    draws: int = 0
    discarded: Counter[str] = field(default_factory=Counter)
    simulations: int = 0

    def to_json(self) -> dict[str, Any]:
        return {
            "template": self.template,
            "seed": self.seed,
            "kept": self.kept,
            "draws": self.draws,
            "discarded": {r: self.discarded.get(r, 0) for r in REASONS},
            "discarded_total": sum(self.discarded.values()),
            "simulations": self.simulations,
            "engine_version": ENGINE_VERSION,
        }


def draw_rng(seed: int, k: int) -> np.random.Generator:
    """The generator of draw ``k`` of a run with ``seed``."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(k,))))


def overlaps(level: Level, tolerance: float = OVERLAP_TOLERANCE) -> set[tuple[str, str]]:
    """Pairs of objects whose solid shapes penetrate by more than ``tolerance``.

    A draw is compared with its base level: pairs that overlap in the base (walls meeting at a
    corner, a static structure built from overlapping pieces) are allowed, any new pair is not.
    """
    world = build_world(level, DEFAULT)
    found: set[tuple[str, str]] = set()
    for name, shapes in world.shapes.items():
        for s in shapes:
            if s.sensor:
                continue
            for info in world.space.shape_query(s):
                other = world.owner.get(info.shape)
                if other is None or other == name or info.shape.sensor:
                    continue
                pts = info.contact_point_set.points
                if pts and min(p.distance for p in pts) < -tolerance:
                    found.add((min(name, other), max(name, other)))
    return found


def _inside_world(level: Level, scene: Scene, margin: float = 10.0) -> bool:
    """Every object but the frame lies within the world (give or take a wall's thickness)."""
    w, h = level.world.width, level.world.height
    return all(
        x0 >= -margin and y0 >= -margin and x1 <= w + margin and y1 <= h + margin
        for name, (x0, y0, x1, y1) in scene.boxes.items()
        if name not in scene.frame
    )


def check_draw(
    data: dict[str, Any],
    template: Template,
    rng: np.random.Generator,
    report: GenerationReport,
    allowed_overlaps: AbstractSet[tuple[str, str]] = frozenset(),
) -> Level | None:
    """Validate one draw (see the module docstring); the level with its solution, or None."""
    try:
        level = parse_level(data, data["id"])
    except LevelError:
        report.discarded["invalid"] += 1
        return None
    scene = analyse(level)
    if not _inside_world(level, scene):
        report.discarded["invalid"] += 1
        return None
    if overlaps(level) - allowed_overlaps:
        report.discarded["overlap"] += 1
        return None
    report.simulations += 1
    if simulate(level, None, record_every=0).solved:
        report.discarded["solved_without_tool"] += 1
        return None
    result = find_solution(level, scene, template.strategy, rng)
    report.simulations += result.simulations
    if result.solution is None:
        report.discarded["no_solution_found"] += 1
        return None
    data = level.model_dump(mode="json")
    data["solutions"] = [result.solution.model_dump(mode="json")]
    return parse_level(data, data["id"])


def iter_levels(
    template: Template,
    bases: Sequence[Level],
    n: int,
    seed: int,
    max_draws: int | None = None,
    report: GenerationReport | None = None,
) -> Iterator[Level]:
    """Yield ``n`` kept levels (fewer when ``max_draws``, default 20 n, run out); counts go to ``report``."""
    if not bases:
        raise ValueError(f"template {template.name} has no base level")
    scenes = [analyse(b) for b in bases]
    base_overlaps = [overlaps(b) for b in bases]
    report = report if report is not None else GenerationReport(template.name, seed)
    limit = max_draws if max_draws is not None else 20 * n
    k = 0
    while report.kept < n and k < limit:
        rng = draw_rng(seed, k)
        k += 1
        report.draws = k
        i = int(rng.integers(len(bases)))
        data = vary(bases[i], scenes[i], template.ranges, rng)
        data["id"] = f"{template.name}_s{seed}_{report.kept:04d}"
        data["concept"] = f"generated from {bases[i].id} by the {template.name} template (seed {seed}, draw {k - 1})"
        data["intended_solutions"] = template.strategy.description
        level = check_draw(data, template, rng, report, base_overlaps[i])
        if level is not None:
            report.kept += 1
            yield level


def generate(
    template: Template,
    bases: Sequence[Level],
    n: int,
    seed: int,
    out: str | Path | None = None,
    max_draws: int | None = None,
    progress: Callable[[GenerationReport], None] | None = None,
) -> tuple[list[Level], GenerationReport]:
    """Generate ``n`` levels; with ``out``, write each as ``<id>.json`` plus ``_generation.json``.

    ``progress`` is called with the running report after every kept level.
    """
    levels: list[Level] = []
    report = GenerationReport(template.name, seed)
    outdir = Path(out) if out is not None else None
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
    for level in iter_levels(template, bases, n, seed, max_draws, report):
        levels.append(level)
        if outdir is not None:
            write_level(level, outdir / f"{level.id}.json")
        if progress is not None:
            progress(report)
    if outdir is not None:
        meta = report.to_json() | {"bases": {b.id: b.content_hash for b in bases}, "requested": n}
        # the leading underscore keeps load_levels from reading the manifest as a level
        (outdir / "_generation.json").write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
    return levels, report
