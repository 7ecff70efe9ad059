"""The five level templates of the paper's RL study: Basic, Catapult, Shafts, Table_A, Table_B.

A template is a base level from ``levels/`` (read at generation time, so a generator follows the
level when its designer changes it), hand-designed ranges over which a draw varies the scene's
sizes, positions and shapes, and the prototypical strategy that must solve every kept draw.
Variations are applied by role (see ``roles``), never by object name:

* the target's support (a table, a lever, a table top): length, and for a static support height;
* the target: radius (its bottom stays where it rested) and, with everything it touches, position;
* the goal: position, width and depth;
* the whole scene: mirrored left-right with probability ``mirror_p``;
* the tools: each resized per axis and mirrored left-right at random.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from game.level import Level, LevelError, load_level

from analysis.generators import transform as tf
from analysis.generators.roles import Scene
from analysis.generators.strategy import Region, Strategy

Range = tuple[float, float]


@dataclass(frozen=True)
class Ranges:
    """Hand-designed ranges of one template's variations (scale factors are multiplicative)."""

    mirror_p: float = 0.5
    target_radius: Range = (0.85, 1.2)
    target_shift: Range = (0.0, 0.0)  # each target alone, horizontally (units)
    cluster_shift: Range = (-30.0, 30.0)  # the target with everything it touches (units)
    support_length: Range = (0.85, 1.2)
    support_height: Range = (1.0, 1.0)  # static supports only; what rests on them moves along
    goal_shift: Range = (-50.0, 50.0)
    goal_width: Range = (0.85, 1.2)
    goal_depth: Range = (0.85, 1.15)
    tool_scale: Range = (0.8, 1.2)
    tool_aspect: Range = (0.9, 1.1)
    tool_mirror_p: float = 0.5


@dataclass(frozen=True)
class Template:
    name: str
    bases: tuple[str, ...]
    ranges: Ranges
    strategy: Strategy
    concept: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def load_bases(self, levels_dir: str | Path) -> list[Level]:
        """The template's base levels found in ``levels_dir`` (at least one, else LevelError)."""
        found = [load_level(Path(levels_dir) / f"{b}.json") for b in self.bases if (Path(levels_dir) / f"{b}.json").exists()]
        if not found:
            names = ", ".join(f"{b}.json" for b in self.bases)
            raise LevelError(f"{levels_dir}: template {self.name} needs a base level ({names}); none exists there")
        return found


def _u(rng: np.random.Generator, r: Range) -> float:
    return float(r[0]) if r[0] == r[1] else float(rng.uniform(r[0], r[1]))


def _shift_within(rng: np.random.Generator, r: Range, boxes: list[tuple[float, float, float, float]], width: float) -> float:
    """A horizontal shift from ``r``, narrowed so that the boxes stay inside the walls (x in 1..width-1)."""
    lo = max(r[0], 1.0 - min(b[0] for b in boxes))
    hi = min(r[1], width - 1.0 - max(b[2] for b in boxes))
    if lo >= hi:
        return 0.0
    return float(rng.uniform(lo, hi))


def vary(base: Level, scene: Scene, ranges: Ranges, rng: np.random.Generator) -> dict[str, Any]:
    """One random variation of ``base`` as level JSON (not yet validated).

    All geometry is read from the base scene, so the edits do not depend on their order except
    where stated (what rests on a raised support is lifted with it).
    """
    data = copy.deepcopy(base.model_dump(mode="json"))
    objs = data["objects"]
    target = scene.target
    supports = scene.supports(target)
    tx = scene.centre(target)[0]
    if supports:
        sup = supports[0]
        x0, y0, x1, y1 = scene.boxes[sup]
        if sup not in scene.dynamic:
            sy = _u(rng, ranges.support_height)
            lift = (sy - 1.0) * (y1 - y0)
            tf.scale_about(objs[sup], tx, y0, 1.0, sy)
            for name in scene.above(sup) | {target}:
                tf.translate(objs[name], 0.0, lift)
        # scale about the end that meets a side wall (the support stays against it), else about
        # the target (which then stays supported)
        w = base.world.width
        anchor = x1 if x1 >= w - 2.0 else x0 if x0 <= 2.0 else tx
        tf.scale_about(objs[sup], anchor, 0.0, _u(rng, ranges.support_length), 1.0)
    for name in scene.targets:
        obj = objs[name]
        if obj["type"] == "Ball":
            r = float(obj["radius"])
            r2 = r * _u(rng, ranges.target_radius)
            obj["radius"] = r2
            obj["position"][1] = float(obj["position"][1]) + (r2 - r)  # keep its bottom where it rested
        tf.translate(obj, _u(rng, ranges.target_shift), 0.0)
    cluster = scene.cluster(target)
    dx = _shift_within(rng, ranges.cluster_shift, [scene.boxes[n] for n in cluster], base.world.width)
    for name in cluster:
        tf.translate(objs[name], dx, 0.0)
    goal = scene.goal
    if goal is not None and goal in objs and goal not in scene.frame and goal not in scene.cluster(target):
        gx0, gy0, gx1, gy1 = scene.boxes[goal]
        gcx = (gx0 + gx1) / 2.0
        # a cup's depth grows from its floor (its lowest point, not the outside of its wall)
        floor = min(p[1] for p in objs[goal]["points"]) if objs[goal]["type"] == "Container" else gy0
        tf.scale_about(objs[goal], gcx, floor, _u(rng, ranges.goal_width), _u(rng, ranges.goal_depth))
        gdx = _shift_within(rng, ranges.goal_shift, [scene.boxes[goal]], base.world.width)
        tf.translate(objs[goal], gdx, 0.0)
    if rng.uniform() < ranges.mirror_p:
        tf.mirror_level(data)
    for tool, polys in list(data["tools"].items()):
        s = _u(rng, ranges.tool_scale)
        a = _u(rng, ranges.tool_aspect)
        data["tools"][tool] = tf.transform_tool(polys, s * a, s / a, bool(rng.uniform() < ranges.tool_mirror_p))
    data["solutions"] = []
    return data


# -- the prototypical strategies ------------------------------------------------------------------


def _drop_above_target(scene: Scene) -> Region:
    x0, _, x1, y1 = scene.boxes[scene.target]
    w = x1 - x0
    return Region(x0 - 1.5 * w, x1 + 1.5 * w, y1 + 25.0, y1 + 160.0)


def _drop_on_far_arm(scene: Scene) -> Region:
    supports = scene.supports(scene.target)
    if not supports:
        return _drop_above_target(scene)
    x0, _, x1, y1 = scene.boxes[supports[0]]
    cx = (x0 + x1) / 2.0
    # the far arm is the half of the lever away from the ball
    lo, hi = (cx, x1 + 10.0) if scene.centre(scene.target)[0] < cx else (x0 - 10.0, cx)
    return Region(lo, hi, y1 + 20.0, y1 + 220.0)


def _drop_from_top(scene: Scene) -> Region:
    level = scene.level
    w, h = level.world.width, level.world.height
    tops = [max(v[1] for v in f.vertices) for f in level.forbidden.values()]
    floor = max(tops) if tops else 0.8 * h
    return Region(0.03 * w, 0.97 * w, floor + 20.0, h - 20.0)


def _prop_under_support(scene: Scene) -> Region:
    supports = scene.supports(scene.target)
    if not supports:
        return _drop_above_target(scene)
    x0, y0, x1, _ = scene.boxes[supports[0]]
    return Region(x0, x1, 10.0, y0 - 5.0)


def _redirect_support(scene: Scene) -> Region:
    supports = scene.supports(scene.target)
    if not supports:
        return _drop_above_target(scene)
    x0, _, x1, y1 = scene.boxes[supports[0]]
    return Region(x0 - 40.0, x1 + 40.0, 10.0, y1 + 150.0)


DROP_ABOVE = Strategy("drop above the target", "a tool dropped from above the ball or beside it", _drop_above_target)
FAR_ARM = Strategy("drop on the far arm", "a tool dropped on the lever's arm away from the ball", _drop_on_far_arm)
FROM_TOP = Strategy("drop down a shaft", "a tool dropped from the strip above the forbidden region", _drop_from_top, nx=16, ny=3)
PROP = Strategy("prop the support", "a tool placed under the ball's support, as a missing leg", _prop_under_support)
REDIRECT = Strategy("redirect the support", "a tool under or on the ball's support that tips it", _redirect_support, nx=8, ny=6)

TEMPLATES: dict[str, Template] = {
    t.name: t
    for t in (
        Template(
            "Basic", ("Basic",), Ranges(support_height=(0.8, 1.25), target_shift=(-40.0, 40.0)), DROP_ABOVE,
            "push a ball off a table",
        ),
        Template("Catapult", ("Catapult",), Ranges(cluster_shift=(-25.0, 25.0)), FAR_ARM, "catapult / lever"),
        Template(
            "Shafts",
            ("Shafts_A", "Shafts_B"),
            Ranges(cluster_shift=(0.0, 0.0), target_shift=(-15.0, 15.0), goal_shift=(-20.0, 20.0), goal_width=(0.9, 1.1)),
            FROM_TOP,
            "dropping a tool through shafts",
        ),
        Template("Table_A", ("Table_A",), Ranges(), PROP, "support: the missing table leg"),
        Template("Table_B", ("Table_B",), Ranges(), REDIRECT, "redirect a collapsing table"),
    )
}


def get_template(name: str) -> Template:
    """The template called ``name`` (case-insensitive); ValueError listing the known ones otherwise."""
    for key, t in TEMPLATES.items():
        if key.lower() == name.lower():
            return t
    raise ValueError(f"unknown template {name!r}; the templates are {', '.join(TEMPLATES)}")
