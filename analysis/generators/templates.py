"""The five level templates of the paper's RL study: Basic, Catapult, Shafts, Table_A, Table_B.

A template is a base level from ``levels/`` (read at generation time, so a generator follows the
level when its designer changes it), hand-designed ranges over which a draw varies the scene's
sizes, positions and shapes, and the prototypical strategy that must solve every kept draw.
Variations are applied by role (see ``roles``), never by object name:

* the target's static support (a table): length and height;
* the plank (the widest movable object: a lever, a table top): length about where it rests, and
  the position of its movable legs along it;
* the target: radius (its bottom stays where it rested; a grown ball is lifted clear) and, alone
  or with everything it touches, position;
* the goal: width, depth and, with what it stands on, position;
* the whole scene: mirrored left-right with probability ``mirror_p``;
* the tools: each resized per axis and mirrored left-right at random.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analysis.generators import transform as tf
from analysis.generators.roles import Scene
from analysis.generators.strategy import Region, Strategy
from game.level import Level, LevelError, load_level, parse_level
from game.settings import DEFAULT
from game.world import build_world

Range = tuple[float, float]


@dataclass(frozen=True)
class Ranges:
    """Hand-designed ranges of one template's variations (scale factors are multiplicative).

    Shifts are horizontal, in world units; ``target_shift`` is positive towards the world's centre.
    """

    mirror_p: float = 0.5
    target_radius: Range = (0.85, 1.2)
    target_shift: Range = (0.0, 0.0)  # each target alone
    cluster_shift: Range = (-30.0, 30.0)  # the target with everything it touches
    support_length: Range = (1.0, 1.0)  # a static support of the target (a table)
    support_height: Range = (1.0, 1.0)  # ... what rests on it moves along
    plank_length: Range = (1.0, 1.0)  # the widest movable object, about where it rests
    leg_shift: Range = (0.0, 0.0)  # movable objects the plank rests on, along the plank
    goal_shift: Range = (-50.0, 50.0)  # the goal with what it stands on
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
        found = [
            load_level(Path(levels_dir) / f"{b}.json") for b in self.bases if (Path(levels_dir) / f"{b}.json").exists()
        ]
        if not found:
            names = ", ".join(f"{b}.json" for b in self.bases)
            raise LevelError(f"{levels_dir}: template {self.name} needs a base level ({names}); none exists there")
        return found


def _u(rng: np.random.Generator, r: Range) -> float:
    return float(r[0]) if r[0] == r[1] else float(rng.uniform(r[0], r[1]))


def _shift_within(
    rng: np.random.Generator, r: Range, boxes: list[tuple[float, float, float, float]], width: float
) -> float:
    """A horizontal shift from ``r``, narrowed so that the boxes stay inside the walls (x in 1..width-1)."""
    lo = max(r[0], 1.0 - min(b[0] for b in boxes))
    hi = min(r[1], width - 1.0 - max(b[2] for b in boxes))
    if lo >= hi:
        return 0.0
    return float(rng.uniform(lo, hi))


def _move_x(obj: dict[str, Any], f: Callable[[float], float], box: tuple[float, float, float, float]) -> None:
    """Move ``obj`` horizontally so that its box centre goes where ``f`` maps it (no resizing)."""
    cx = (box[0] + box[2]) / 2.0
    tf.translate(obj, f(cx) - cx, 0.0)


def _edit_support(data: dict[str, Any], base: Level, scene: Scene, ranges: Ranges, rng: np.random.Generator) -> None:
    """Resize the target's static support (a table): height (lifting what rests on it) and length."""
    objs = data["objects"]
    target = scene.target
    supports = [s for s in scene.supports(target) if s not in scene.dynamic]
    if not supports:
        return
    sup = supports[0]
    x0, y0, x1, y1 = scene.boxes[sup]
    tx = scene.centre(target)[0]
    sy = _u(rng, ranges.support_height)
    if sy != 1.0:
        lift = (sy - 1.0) * (y1 - y0)
        tf.scale_about(objs[sup], tx, y0, 1.0, sy)
        for name in scene.above(sup) | {target}:
            tf.translate(objs[name], 0.0, lift)
    sx = _u(rng, ranges.support_length)
    if sx != 1.0:
        # about the end that meets a side wall (the support stays against it), else about the
        # target (which then stays supported)
        w = base.world.width
        anchor = x1 if x1 >= w - 2.0 else x0 if x0 <= 2.0 else tx
        tf.scale_about(objs[sup], anchor, 0.0, sx, 1.0)


def _edit_plank(data: dict[str, Any], scene: Scene, ranges: Ranges, rng: np.random.Generator) -> None:
    """Lengthen or shorten the plank (a lever, a table top) about where it rests; slide its legs."""
    plank = scene.plank()
    if plank is None:
        return
    objs = data["objects"]
    px0, _, px1, _ = scene.boxes[plank]
    static = [o for o in scene.supports(plank) if o not in scene.dynamic]
    legs = [o for o in scene.supports(plank) if o in scene.dynamic]
    anchor = scene.contact_x(plank, static[0]) if static else (px0 + px1) / 2.0
    s = _u(rng, ranges.plank_length)
    if s != 1.0:
        tf.scale_about(objs[plank], anchor, 0.0, s, 1.0)
        # what stands under or on the plank keeps its place along it
        for name in set(legs) | scene.above(plank):
            _move_x(objs[name], lambda x: anchor + (x - anchor) * s, scene.boxes[name])
        px0, px1 = anchor + (px0 - anchor) * s, anchor + (px1 - anchor) * s
    for leg in legs:
        lx0, _, lx1, _ = scene.boxes[leg]
        lo, hi = ranges.leg_shift
        if lo == hi == 0.0:
            continue
        lc = anchor + ((lx0 + lx1) / 2.0 - anchor) * s
        half = (lx1 - lx0) / 2.0
        # the leg stays under the plank
        lo, hi = max(lo, px0 + half - lc), min(hi, px1 - half - lc)
        if lo < hi:
            tf.translate(objs[leg], float(rng.uniform(lo, hi)), 0.0)


def _lift_clear(data: dict[str, Any], scene: Scene) -> None:
    """Raise each grown target ball until it no longer overlaps anything (it then settles)."""
    try:
        level = parse_level(data, "<draw>")
    except LevelError:
        return
    world = build_world(level, DEFAULT)
    for name in scene.targets:
        obj = data["objects"][name]
        if obj["type"] != "Ball" or name not in world.bodies:
            continue
        body, shape = world.bodies[name], world.shapes[name][0]
        x, y = obj["position"]
        for k in range(int(2 * obj["radius"])):
            body.position = (x, y + 0.5 * k)
            world.space.reindex_shapes_for_body(body)
            hits = [
                i for i in world.space.shape_query(shape)
                if not i.shape.sensor and i.contact_point_set.points
                and min(p.distance for p in i.contact_point_set.points) < -0.2
            ]  # fmt: skip
            if not hits:
                obj["position"] = [x, y + 0.5 * k]
                break


def vary(base: Level, scene: Scene, ranges: Ranges, rng: np.random.Generator) -> dict[str, Any]:
    """One random variation of ``base`` as level JSON (not yet validated).

    All geometry is read from the base scene. Every draw consumes the same random numbers
    whatever the scene, so draws stay comparable across versions of a base level.
    """
    data = copy.deepcopy(base.model_dump(mode="json"))
    objs = data["objects"]
    width = base.world.width
    _edit_support(data, base, scene, ranges, rng)
    _edit_plank(data, scene, ranges, rng)
    grown = False
    for name in scene.targets:
        obj = objs[name]
        if obj["type"] == "Ball":
            r = float(obj["radius"])
            r2 = r * _u(rng, ranges.target_radius)
            obj["radius"] = r2
            obj["position"][1] = float(obj["position"][1]) + (r2 - r)  # keep its bottom where it rested
            grown = grown or r2 > r
        inward = 1.0 if scene.centre(name)[0] < width / 2.0 else -1.0
        tf.translate(obj, inward * _u(rng, ranges.target_shift), 0.0)
    cluster = scene.cluster(scene.target)
    dx = _shift_within(rng, ranges.cluster_shift, [scene.boxes[n] for n in cluster], width)
    for name in cluster:
        tf.translate(objs[name], dx, 0.0)
    goal = scene.goal
    if goal is not None and goal in objs and goal not in scene.frame and goal not in cluster:
        gx0, gy0, gx1, _ = scene.boxes[goal]
        # a cup's depth grows from its floor (its lowest point, not the outside of its wall)
        floor = min(p[1] for p in objs[goal]["points"]) if objs[goal]["type"] == "Container" else gy0
        tf.scale_about(objs[goal], (gx0 + gx1) / 2.0, floor, _u(rng, ranges.goal_width), _u(rng, ranges.goal_depth))
        group = [goal] + [o for o in scene.supports(goal) if o not in cluster]
        gdx = _shift_within(rng, ranges.goal_shift, [scene.boxes[n] for n in group], width)
        for name in group:
            tf.translate(objs[name], gdx, 0.0)
    if rng.uniform() < ranges.mirror_p:
        tf.mirror_level(data)
    for tool, polys in list(data["tools"].items()):
        s = _u(rng, ranges.tool_scale)
        a = _u(rng, ranges.tool_aspect)
        data["tools"][tool] = tf.transform_tool(polys, s * a, s / a, bool(rng.uniform() < ranges.tool_mirror_p))
    data["solutions"] = []
    if grown:
        _lift_clear(data, scene)
    return data


# -- the prototypical strategies ------------------------------------------------------------------


def _drop_above_target(scene: Scene) -> Region:
    x0, _, x1, y1 = scene.boxes[scene.target]
    w = x1 - x0
    return Region(x0 - 1.5 * w, x1 + 1.5 * w, y1 + 25.0, y1 + 160.0)


def _drop_on_far_arm(scene: Scene) -> Region:
    plank = scene.plank()
    if plank is None:
        return _drop_above_target(scene)
    x0, _, x1, y1 = scene.boxes[plank]
    cx = (x0 + x1) / 2.0
    # the far arm is the half of the lever away from the ball; heavy tools dropped from high
    lo, hi = (cx, x1 + 10.0) if scene.centre(scene.target)[0] < cx else (x0 - 10.0, cx)
    return Region(lo, hi, y1 + 30.0, scene.level.world.height - 40.0)


def _drop_from_top(scene: Scene) -> Region:
    level = scene.level
    w, h = level.world.width, level.world.height
    tops = [max(v[1] for v in f.vertices) for f in level.forbidden.values()]
    floor = max(tops) if tops else 0.8 * h
    return Region(0.03 * w, 0.97 * w, floor + 20.0, h - 20.0)


def _prop_under_plank(scene: Scene) -> Region:
    plank = scene.plank()
    if plank is None:
        return _drop_above_target(scene)
    x0, y0, x1, _ = scene.boxes[plank]
    return Region(x0, x1, 10.0, y0 - 3.0)


DROP_ABOVE = Strategy("drop above the target", "a tool dropped from above the ball or beside it", _drop_above_target)
FAR_ARM = Strategy(
    "drop on the far arm", "a tool dropped on the lever's arm away from the ball", _drop_on_far_arm, nx=8, ny=6
)
FROM_TOP = Strategy(
    "drop down a shaft", "a tool dropped from the strip above the forbidden region", _drop_from_top, nx=24, ny=2
)
PROP = Strategy(
    "prop the plank", "a tool stood under the table top (or plank), as a missing leg", _prop_under_plank, nx=12, ny=4
)

TEMPLATES: dict[str, Template] = {
    t.name: t
    for t in (
        Template(
            "Basic",
            ("Basic",),
            Ranges(support_height=(0.8, 1.25), support_length=(0.85, 1.2), target_shift=(-40.0, 40.0)),
            DROP_ABOVE,
            "push a ball off a table",
        ),
        Template(
            "Catapult",
            ("Catapult",),
            Ranges(plank_length=(0.85, 1.15), cluster_shift=(-25.0, 25.0), goal_shift=(-40.0, 40.0)),
            FAR_ARM,
            "catapult / lever",
        ),
        Template(
            "Shafts",
            ("Shafts_A", "Shafts_B"),
            Ranges(
                target_radius=(0.85, 1.15),
                target_shift=(0.0, 20.0),
                cluster_shift=(0.0, 0.0),
                goal_shift=(-20.0, 20.0),
                goal_width=(0.9, 1.1),
            ),
            FROM_TOP,
            "dropping a tool through shafts",
        ),
        Template(
            "Table_A",
            ("Table_A",),
            Ranges(
                plank_length=(0.85, 1.15), leg_shift=(-30.0, 30.0), cluster_shift=(0.0, 30.0), goal_shift=(-40.0, 40.0)
            ),
            PROP,
            "support: the missing table leg",
        ),
        Template(
            "Table_B",
            ("Table_B",),
            Ranges(
                plank_length=(0.85, 1.15), leg_shift=(-30.0, 30.0), cluster_shift=(0.0, 30.0), goal_shift=(-40.0, 40.0)
            ),
            PROP,
            "support: the missing table leg, the other way round",
        ),
    )
}


def get_template(name: str) -> Template:
    """The template called ``name`` (case-insensitive); ValueError listing the known ones otherwise."""
    for key, t in TEMPLATES.items():
        if key.lower() == name.lower():
            return t
    raise ValueError(f"unknown template {name!r}; the templates are {', '.join(TEMPLATES)}")
