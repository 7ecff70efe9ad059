"""Pictures of levels with Pillow: a drawing adapter kept out of ``game`` (the engine never imports a renderer).

The world is y-up; images are y-down, so every point goes through ``_Canvas.point``. Colours follow
the game's code: red target, green goal, blue movable, black static, grey forbidden. An object's own
``color`` wins when the file sets one, because that is what a participant sees.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pymunk
from PIL import Image, ImageColor, ImageDraw, ImageFont

from game.level import Color, Container, Goal, Level
from game.settings import DEFAULT
from game.simulate import Placement, Result, simulate
from game.world import TOOL_NAME, World, add_tool, build_world

RGB = tuple[int, int, int]
TARGET, GOAL, MOVABLE, STATIC, FORBIDDEN, TOOL = "red", "green", "blue", "black", "grey", "blue"
# trajectory lines are drawn lighter than the bodies so the scene stays readable
PATH_COLOURS: dict[str, RGB] = {"target": (235, 120, 120), "tool": (120, 150, 235), "other": (150, 150, 150)}


def rgb(color: Color | None, fallback: str) -> RGB:
    """A level colour (a CSS name or an RGB(A) list) as an RGB triple; unknown names use ``fallback``."""
    if isinstance(color, (tuple, list)):
        return (int(color[0]), int(color[1]), int(color[2]))
    try:
        c = ImageColor.getrgb(color if isinstance(color, str) else fallback)
    except ValueError:
        c = ImageColor.getrgb(fallback)
    return (c[0], c[1], c[2])


class _Canvas:
    """World-to-image mapping: scale, and y flipped so that up in the world is up in the picture."""

    def __init__(self, level: Level, size: int) -> None:
        self.scale = size / max(level.world.width, level.world.height)
        self.width = round(level.world.width * self.scale)
        self.height = round(level.world.height * self.scale)
        self.image = Image.new("RGB", (self.width, self.height), rgb(level.world.background, "white"))
        self.draw = ImageDraw.Draw(self.image)

    def point(self, p: Sequence[float]) -> tuple[float, float]:
        return (p[0] * self.scale, self.height - p[1] * self.scale)

    def polygon(self, pts: Sequence[Sequence[float]], fill: RGB | None, outline: RGB | None = None) -> None:
        self.draw.polygon([self.point(p) for p in pts], fill=fill, outline=outline)

    def circle(self, centre: Sequence[float], r: float, fill: RGB | None, outline: RGB | None = None) -> None:
        x, y = self.point(centre)
        rr = r * self.scale
        self.draw.ellipse([x - rr, y - rr, x + rr, y + rr], fill=fill, outline=outline)


def _role_colour(level: Level, name: str) -> str:
    if name in level.target_names() and name != TOOL_NAME:
        return TARGET
    return MOVABLE if level.is_dynamic(name) else STATIC


def _draw_shape(canvas: _Canvas, shape: pymunk.Shape, fill: RGB | None, outline: RGB | None = None) -> None:
    body = shape.body
    if body is None:
        return
    if isinstance(shape, pymunk.Circle):
        canvas.circle(body.local_to_world(shape.offset), shape.radius, fill, outline)
    elif isinstance(shape, pymunk.Poly):
        canvas.polygon([body.local_to_world(v) for v in shape.get_vertices()], fill, outline)
    elif isinstance(shape, pymunk.Segment):
        a, b = body.local_to_world(shape.a), body.local_to_world(shape.b)
        width = max(1, round(2 * shape.radius * canvas.scale))
        canvas.draw.line([canvas.point(a), canvas.point(b)], fill=fill or outline, width=width)


def _draw_regions(canvas: _Canvas, level: Level, world: World) -> None:
    """Forbidden areas (a light tint, so that what lies inside stays visible), goals and cup interiors."""
    background = rgb(level.world.background, "white")
    for region in level.forbidden.values():
        colour = rgb(region.color, FORBIDDEN)
        canvas.polygon(
            region.vertices,
            ((colour[0] + background[0]) // 2, (colour[1] + background[1]) // 2, (colour[2] + background[2]) // 2),
        )
    for name, obj in level.objects.items():
        if isinstance(obj, Goal):
            canvas.polygon(obj.vertices, rgb(obj.color, GOAL))
        elif isinstance(obj, Container) and obj.inner_color is not None:
            _draw_shape(canvas, world.regions[name], rgb(obj.inner_color, GOAL))


def _solid_colour(level: Level, name: str) -> RGB:
    if name == TOOL_NAME:
        return rgb(TOOL, TOOL)
    obj = level.objects[name]
    own = obj.outer_color if isinstance(obj, Container) and obj.outer_color else obj.color
    return rgb(own, _role_colour(level, name))


def _draw_solids(canvas: _Canvas, level: Level, world: World, outline_only: bool = False) -> None:
    """Every solid shape in the order the bodies were added; ``outline_only`` draws the dynamic ones hollow."""
    for name, shapes in world.shapes.items():
        if name != TOOL_NAME and (name not in level.objects or isinstance(level.objects[name], Goal)):
            continue  # forbidden regions and goal regions are drawn by _draw_regions
        if outline_only and name not in world.bodies:
            continue
        colour = _solid_colour(level, name)
        for s in shapes:
            if not s.sensor:
                _draw_shape(canvas, s, None if outline_only else colour, colour if outline_only else None)


def _draw_paths(canvas: _Canvas, level: Level, result: Result) -> None:
    traj = result.trajectory
    if traj is None:
        return
    for name, frames in traj.poses.items():
        if len(frames) < 2:
            continue
        role = "target" if name in level.target_names() else "tool" if name == TOOL_NAME else "other"
        colour = PATH_COLOURS[role]
        canvas.draw.line([canvas.point(f) for f in frames], fill=colour, width=max(1, round(2 * canvas.scale)))


def render_level(
    level: Level, placement: Placement | None = None, *, size: int = 600
) -> tuple[Image.Image, Result | None]:
    """The level's initial scene; with a placement, the tool, every body's path and final pose (outlined).

    Returns the picture and the simulation result (None without a placement). An illegal placement
    is drawn where it was asked for, without a simulation, and its result says why.
    """
    canvas = _Canvas(level, size)
    world = build_world(level, DEFAULT)
    result: Result | None = None
    if placement is None:
        _draw_regions(canvas, level, world)
        _draw_solids(canvas, level, world)
        return canvas.image, None
    result = simulate(level, placement, record_every=1)
    if placement.tool in level.tools:
        add_tool(world, level, placement.tool, placement.x, placement.y)
    _draw_regions(canvas, level, world)
    _draw_solids(canvas, level, world)
    if result.legal and result.trajectory is not None:
        _draw_paths(canvas, level, result)
        for name, frames in result.trajectory.poses.items():
            body = world.bodies[name]
            x, y, angle = frames[-1]
            body.position = (x, y)
            body.angle = angle
        _draw_solids(canvas, level, world, outline_only=True)
    return canvas.image, result


def contact_sheet(levels: Sequence[Level], *, tile: int = 200, columns: int = 5) -> Image.Image:
    """All levels as labelled thumbnails in a grid, in the order given."""
    label_h = 16
    rows = max(1, -(-len(levels) // columns))
    sheet = Image.new("RGB", (columns * tile, rows * (tile + label_h)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    font = ImageFont.load_default()
    for i, level in enumerate(levels):
        image, _ = render_level(level, size=tile - 4)
        x = (i % columns) * tile
        y = (i // columns) * (tile + label_h)
        sheet.paste(image, (x + 2, y + label_h))
        draw.text((x + 4, y + 2), level.id, fill=(0, 0, 0), font=font)
    return sheet


def save(image: Image.Image, path: str | Path) -> None:
    """Write a PNG, creating the folder when needed."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    image.save(p, format="PNG")
