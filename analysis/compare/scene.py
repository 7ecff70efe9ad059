"""A level's initial scene drawn with matplotlib in world coordinates, to draw under heat maps.

The analysis draws the level's polygons itself: the Pillow renderer belongs to the command line
(``vtlab.render``), which analysis never imports.
"""

from __future__ import annotations

from typing import Any

from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon

from game.level import Ball, Compound, Container, Goal, Level, Poly, Segment


def draw_scene(ax: Axes, level: Level) -> None:
    """Draw ``level`` into ``ax`` with world coordinates (y up) and fix the axes to the world."""
    w, h = level.world.width, level.world.height
    _draw_polygons(ax, level)
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")


def _colour(color: object, fallback: str) -> object:
    if isinstance(color, (tuple, list)):
        return tuple(c / 255 for c in color[:3])
    return color if isinstance(color, str) else fallback


def _draw_polygons(ax: Axes, level: Level) -> None:
    targets = set(level.target_names())
    kw: dict[str, Any] = {"alpha": 0.5, "zorder": 0}
    for region in level.forbidden.values():
        ax.add_patch(Polygon(region.vertices, closed=True, color="lightgrey", **kw))
    for name, obj in level.objects.items():
        role = "red" if name in targets else ("blue" if level.is_dynamic(name) else "black")
        colour = _colour(obj.color, role)
        if isinstance(obj, Goal):
            ax.add_patch(Polygon(obj.vertices, closed=True, color=_colour(obj.color, "green"), **kw))
        elif isinstance(obj, Poly):
            ax.add_patch(Polygon(obj.vertices, closed=True, color=colour, **kw))
        elif isinstance(obj, Compound):
            for poly in obj.polys:
                ax.add_patch(Polygon(poly, closed=True, color=colour, **kw))
        elif isinstance(obj, Ball):
            ax.add_patch(Circle(obj.position, obj.radius, color=colour, **kw))
        elif isinstance(obj, Segment):
            ax.plot([obj.p1[0], obj.p2[0]], [obj.p1[1], obj.p2[1]], color=colour, linewidth=2, **kw)
        elif isinstance(obj, Container):
            ax.add_patch(Polygon(obj.points, closed=True, color=_colour(obj.inner_color, "green"), alpha=0.3, zorder=0))
            xs, ys = zip(*obj.points, strict=True)
            ax.plot(xs, ys, color=_colour(obj.outer_color, "black"), linewidth=2, **kw)
