"""A small headless renderer: a level's scene and its tools as RGB arrays (Pillow, no display).

The agent sees what the paper's agent saw, a coarse picture with one colour per role:
red the target(s), green the goal region, blue movable objects, black static objects, grey the
forbidden regions, on white. Shapes are drawn at ``SUPERSAMPLE`` times the size and averaged
down, so thin parts (a 2-unit wall at 84 pixels for 600 units) still leave a trace.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from PIL import Image, ImageDraw

from game import geometry
from game.level import Ball, Compound, Container, Goal, Level, Poly, Segment

RED = (230, 0, 0)
GREEN = (0, 190, 0)
BLUE = (0, 60, 255)
BLACK = (0, 0, 0)
GREY = (150, 150, 150)
WHITE = (255, 255, 255)
SUPERSAMPLE = 2
# Tools are drawn at one fixed scale, centred on the click point, so their images compare sizes.
TOOL_EXTENT = 160.0

Pose = tuple[float, float, float]


class _Canvas:
    """World (y up) to pixel (y down) mapping over a Pillow drawing."""

    def __init__(self, size: int, x0: float, y0: float, width: float, height: float):
        self.px = size * SUPERSAMPLE
        self.image = Image.new("RGB", (self.px, self.px), WHITE)
        self.draw = ImageDraw.Draw(self.image)
        self.x0, self.y0 = x0, y0
        self.sx = self.px / width
        self.sy = self.px / height

    def pt(self, x: float, y: float) -> tuple[float, float]:
        return ((x - self.x0) * self.sx, self.px - (y - self.y0) * self.sy)

    def polygon(self, vertices: Sequence[Sequence[float]], colour: tuple[int, int, int]) -> None:
        self.draw.polygon([self.pt(v[0], v[1]) for v in vertices], fill=colour)

    def circle(self, x: float, y: float, r: float, colour: tuple[int, int, int]) -> None:
        cx, cy = self.pt(x, y)
        rx, ry = max(r * self.sx, 0.5), max(r * self.sy, 0.5)
        self.draw.ellipse([cx - rx, cy - ry, cx + rx, cy + ry], fill=colour)

    def segment(self, p1: Sequence[float], p2: Sequence[float], width: float, colour: tuple[int, int, int]) -> None:
        self.draw.line([self.pt(*p1), self.pt(*p2)], fill=colour, width=max(1, round(width * self.sx)))

    def array(self, size: int) -> np.ndarray:
        return np.asarray(self.image.resize((size, size), Image.Resampling.BOX), dtype=np.uint8)


def _moved(points: Sequence[Sequence[float]], origin: Sequence[float], pose: Pose | None) -> list[tuple[float, float]]:
    """Points authored in the world, moved so that ``origin`` goes to the pose (x, y, angle)."""
    if pose is None:
        return [(float(p[0]), float(p[1])) for p in points]
    x, y, a = pose
    c, s = math.cos(a), math.sin(a)
    out = []
    for p in points:
        dx, dy = p[0] - origin[0], p[1] - origin[1]
        out.append((x + c * dx - s * dy, y + s * dx + c * dy))
    return out


def _body_origin(obj: Poly | Compound | Container) -> tuple[float, float]:
    """Where the engine puts a body's position: the area centroid (a cup: of its points polygon)."""
    if isinstance(obj, Container):
        return geometry.centroid(obj.points)
    polys = [obj.vertices] if isinstance(obj, Poly) else obj.polys
    areas = [geometry.area(p) for p in polys]
    cents = [geometry.centroid(p) for p in polys]
    total = sum(areas)
    return (
        sum(a * c[0] for a, c in zip(areas, cents, strict=True)) / total,
        sum(a * c[1] for a, c in zip(areas, cents, strict=True)) / total,
    )


def render_scene(level: Level, size: int = 84, poses: dict[str, Pose] | None = None) -> np.ndarray:
    """The level's scene as a (size, size, 3) uint8 image; ``poses`` moves dynamic bodies (x, y, angle)."""
    w, h = level.world.width, level.world.height
    cv = _Canvas(size, 0.0, 0.0, w, h)
    poses = poses or {}
    targets = set(level.target_names())
    goal_name = getattr(level.goal, "goal", None)
    for region in level.forbidden.values():
        cv.polygon(region.vertices, GREY)
    for name, obj in level.objects.items():
        if name == goal_name or isinstance(obj, Goal):
            colour = GREEN if name == goal_name else GREY
            if isinstance(obj, Goal):
                cv.polygon(obj.vertices, colour)
            elif isinstance(obj, Container):
                pose = poses.get(name)
                cv.polygon(_moved(obj.points, _body_origin(obj), pose), colour)
    for name, obj in level.objects.items():
        if isinstance(obj, Goal):
            continue
        colour = RED if name in targets else (BLUE if level.is_dynamic(name) else BLACK)
        pose = poses.get(name)
        if isinstance(obj, Ball):
            x, y = (pose[0], pose[1]) if pose else obj.position
            cv.circle(x, y, obj.radius, colour)
        elif isinstance(obj, Poly):
            cv.polygon(_moved(obj.vertices, _body_origin(obj), pose), colour)
        elif isinstance(obj, Compound):
            origin = _body_origin(obj)
            for p in obj.polys:
                cv.polygon(_moved(p, origin, pose), colour)
        elif isinstance(obj, Segment):
            c = ((obj.p1[0] + obj.p2[0]) / 2.0, (obj.p1[1] + obj.p2[1]) / 2.0)
            p1, p2 = _moved([obj.p1, obj.p2], c, pose)
            cv.segment(p1, p2, obj.width, colour)
        elif isinstance(obj, Container):
            origin = _body_origin(obj)
            for wall in geometry.container_walls(obj.points, obj.width):
                cv.polygon(_moved(wall, origin, pose), colour)
    return cv.array(size)


def render_tool(
    polygons: Sequence[Sequence[Sequence[float]]], size: int = 32, extent: float = TOOL_EXTENT
) -> np.ndarray:
    """One tool as a (size, size, 3) uint8 image: blue on white, click point at the centre.

    Every tool is drawn at the same scale (``extent`` world units across the image), so that a
    bigger tool looks bigger; a tool wider than ``extent`` is cut at the border.
    """
    cv = _Canvas(size, -extent / 2.0, -extent / 2.0, extent, extent)
    for p in polygons:
        cv.polygon(p, BLUE)
    return cv.array(size)


def render_tools(level: Level, size: int = 32) -> np.ndarray:
    """The level's three tools, in their file order, as a (3, size, size, 3) uint8 array."""
    return np.stack([render_tool(polys, size) for polys in level.tools.values()])
