"""The original engine's contacts (game.original_contacts): chipmunk-js's collision functions, compiled, inside
Chipmunk 7."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pymunk
import pytest
from pymunk._chipmunk import ffi

from game import NoiseParams, Outcome, Placement, load_level, no_action_distance, parse_level, simulate
from game.noise import perturb_positions
from game.original_contacts import OriginalContacts, _native, run, shapes
from game.original_contacts.shapes import CIRCLE, POLY, SEGMENT, clockwise_polygon, segment_normal
from game.settings import CHIPMUNK7_CONTACTS, ORIGINAL_ENGINE
from game.world import World, build_world
from tests.game.helpers import table_level

Vec = tuple[float, float]
ZERO = (0.0, 0.0)


def poly(verts: list[Vec], hashid: int = 1) -> tuple[Any, ...]:
    cw, planes = clockwise_polygon([(float(x), float(y)) for x, y in verts])
    return (POLY, hashid, None, None, False, 0.0, ZERO, ZERO, ZERO, ZERO, cw, planes)


def circle(x: float, y: float, r: float, hashid: int = 1) -> tuple[Any, ...]:
    return (CIRCLE, hashid, None, None, False, float(r), (float(x), float(y)), ZERO, ZERO, ZERO, [], [])


def segment(a: Vec, b: Vec, r: float, hashid: int = 1) -> tuple[Any, ...]:
    a, b = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    return (SEGMENT, hashid, None, None, False, float(r), ZERO, a, b, segment_normal(a, b), [], [])


def test_stacked_boxes_get_a_contact_per_penetrating_vertex() -> None:
    """Chipmunk 7 gives two equal stacked boxes 2 contacts; chipmunk-js gives all 4 vertices, in
    the first box's vertex order, then the second's, all at the pair's depth."""
    lower = poly([(0, 0), (0, 10), (10, 10), (10, 0)], hashid=1)
    upper = poly([(0, 9.5), (0, 19.5), (10, 19.5), (10, 9.5)], hashid=2)
    contacts = _native.collide(lower, upper)
    assert [(x, y) for x, y, *_ in contacts] == [(0, 10), (10, 10), (0, 9.5), (10, 9.5)]
    assert {(nx, ny) for _, _, nx, ny, _, _ in contacts} == {(0.0, 1.0)}  # from the first to the second
    assert all(c[4] == -0.5 for c in contacts)
    # each vertex its own hash: (shape hash id, vertex index), order-free as chipmunk-js's "a b" key
    assert [c[5] for c in contacts] == [(1, 1), (1, 2), (0, 2), (2, 3)]


def test_separated_and_counter_clockwise_polygons() -> None:
    a = poly([(0, 0), (10, 0), (10, 10), (0, 10)])  # counter-clockwise: stored clockwise
    assert all(nx * 5 + ny * 5 - d < 0 for nx, ny, d in a[11])  # planes face outwards
    b = poly([(10.5, 0), (10.5, 10), (20, 10), (20, 0)], hashid=2)
    assert _native.collide(a, b) == []


def test_ball_on_a_face_touches_at_the_middle_of_the_overlap() -> None:
    box = poly([(0, 0), (0, 10), (10, 10), (10, 0)], hashid=2)
    ball = circle(5, 12.5, 3)  # 0.5 deep into the top face
    [(x, y, nx, ny, dist, h)] = _native.collide(ball, box)
    assert (nx, ny) == (-0.0, -1.0) and dist == pytest.approx(-0.5) and h == 0
    assert (x, y) == pytest.approx((5, 9.75))
    corner = circle(11, 11, 1.5)  # beyond the corner: a circle-point contact with the vertex
    [(x, y, nx, ny, dist, _)] = _native.collide(corner, box)
    assert nx == pytest.approx(-(0.5**0.5)) and dist == pytest.approx(2**0.5 - 1.5)


def test_box_on_a_thick_segment_and_two_balls() -> None:
    floor = segment((0, 0), (100, 0), 2, hashid=1)
    box = poly([(40, 1.5), (40, 11.5), (50, 11.5), (50, 1.5)], hashid=2)
    contacts = _native.collide(floor, box)
    assert len(contacts) == 2 and all(c[4] == pytest.approx(-0.5) for c in contacts)
    assert _native.collide(circle(0, 0, 1), circle(1.5, 0, 1))[0][4] == pytest.approx(-0.5)
    assert _native.collide(segment((0, 0), (1, 0), 1), segment((0, 0), (0, 1), 1)) == []  # never in chipmunk-js
    with pytest.raises(ValueError, match="a's kind <= b's"):
        _native.collide(box, floor)


def _resting_box(first_moves: bool) -> tuple[pymunk.Space, pymunk.Body, list[int]]:
    space = pymunk.Space()
    space.gravity = (0, -200)
    floor = pymunk.Poly(space.static_body, [(90, -10), (90, 0), (110, 0), (110, -10)])  # a pedestal as wide
    body = pymunk.Body(1, 100)
    body.position = (100, 10.0 if first_moves else 9.95)
    box = pymunk.Poly(body, [(-10, -10), (-10, 10), (10, 10), (10, -10)])
    for s in (floor, box):
        s.friction, s.elasticity = 0.5, 0.5
    world = World(space=space)
    world.add("Floor", None, [floor])
    world.add("Box", body, [box])
    contacts = OriginalContacts(world, substep=0.01)
    counts: list[int] = []

    def pre(arb: pymunk.Arbiter, s: pymunk.Space, data: Any) -> None:  # the compiled pre-solve, then a look
        contacts(arb, s, data)
        counts.append(ffi.cast("struct cpArbiter *", arb._arbiter).count)

    space.on_collision(pre_solve=pre)
    return space, body, counts


@pytest.mark.parametrize("first_moves", [True, False])
def test_a_box_settles_on_an_equal_pedestal_on_all_four_contacts(first_moves: bool) -> None:
    space, body, counts = _resting_box(first_moves)
    for _ in range(300):
        space.step(0.01)
    assert counts and max(counts) == 4  # Chipmunk 7 alone never has more than 2
    x, y = body.position
    assert x == pytest.approx(100, abs=0.01) and abs(body.angle) < 1e-3  # sequential impulses drift a little
    assert 9.85 < y < 10.0  # resting about the collision slop deep, neither sinking nor bouncing
    assert abs(body.velocity.y) < 1e-3


def test_original_engine_runs_are_deterministic_and_differ_from_chipmunk7_contacts() -> None:
    level = parse_level(table_level())
    knock = Placement("obj1", 254, 400)  # the box lands on the ball and sends it rolling
    a = simulate(level, knock, settings=ORIGINAL_ENGINE)
    b = simulate(level, knock)  # the default
    plain = simulate(level, knock, settings=CHIPMUNK7_CONTACTS)
    assert a.trajectory is not None and b.trajectory is not None and plain.trajectory is not None
    assert a.trajectory.poses == b.trajectory.poses
    assert a.trajectory.poses != plain.trajectory.poses
    ball = a.trajectory.poses["Ball"][-1]
    assert 0 < ball[0] < 600 and 0 < ball[1] < 600  # nothing tunnels out of the world


def test_the_original_contacts_take_collision_noise() -> None:
    level = parse_level(table_level())
    knock = Placement("obj1", 254, 400)
    noise = NoiseParams(collision_direction=0.3, collision_elasticity=0.2)
    runs = [simulate(level, knock, settings=ORIGINAL_ENGINE, noise=noise, rng=np.random.default_rng(s))
            for s in (1, 1, 2)]
    poses = [r.trajectory.poses["Ball"] for r in runs if r.trajectory is not None]
    assert poses[0] == poses[1] and poses[0] != poses[2]


WAKE_A_SLEEPING_BOX = """
import pymunk
from game.original_contacts import OriginalContacts
from game.world import World, build_world
space = pymunk.Space()
space.gravity = (0, -200)
space.sleep_time_threshold = 0.3
floor = pymunk.Poly(space.static_body, [(90, -10), (90, 0), (110, 0), (110, -10)])  # a pedestal as wide
body = pymunk.Body(1, 100)
body.position = (100, 9.95)
box = pymunk.Poly(body, [(-10, -10), (-10, 10), (10, 10), (10, -10)])
world = World(space=space)
world.add("Floor", None, [floor])
world.add("Box", body, [box])
OriginalContacts(world, substep=0.01).install([(0, 0)])
woken = 0
for _ in range(400):
    space.step(0.01)
    if body.is_sleeping:
        body.activate()  # Chipmunk copies the sleeping arbiter's contacts back into its own buffers
        woken += 1
print(woken > 0, round(body.position.y, 2))
"""


def test_a_sleeping_body_on_four_contacts_can_be_woken() -> None:
    """Chipmunk keeps at most two contacts per arbiter in its own buffers and, when a sleeping body wakes,
    copies its arbiters' contacts back into them (aborting the process on more). The engine shows Chipmunk at
    most two after each solve; the next step's contacts come from its own records. (In a child process: a
    regression aborts it, not the test run.)"""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-c", WAKE_A_SLEEPING_BOX], cwd=root, capture_output=True, text=True,
                          env={"PYTHONPATH": str(root), "PATH": ""}, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "9.95"]  # woken, and still resting on the pedestal


def _poses(result: Any) -> Any:
    return (result.outcome, result.success_time, result.trajectory.times, result.trajectory.poses)


@pytest.mark.parametrize("name", ["Shafts_A", "Unbox", "Chaining"])  # forbidden regions, a container, both
def test_a_levels_cached_shapes_run_as_the_shapes_made_afresh(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The level's shapes are parsed for the engine once per level and copied into every run
    (game.original_contacts.shapes.add_shapes): bit for bit what adding every shape's spec gives, also for
    runs with position noise, whose bodies are matched where build_world put them and share the cache."""
    level = load_level(Path(__file__).resolve().parents[2] / "levels" / f"{name}.json")
    tool = next(iter(level.tools))
    noise = NoiseParams(collision_direction=0.2, collision_elasticity=0.2)

    moved = NoiseParams(collision_direction=0.2, position=5.0)

    def runs() -> list[Any]:
        return [_poses(simulate(level, Placement(tool, x, 560), noise=n, rng=np.random.default_rng(7),
                                check_legality=False)) for x in (100, 300, 500) for n in (noise, moved)]

    no_action_distance(level)  # (its noiseless run would fill the cache)
    monkeypatch.setattr(shapes, "_LEVEL_SHAPES", {})
    simulate(level, Placement(tool, 300, 560), noise=moved, rng=np.random.default_rng(1), check_legality=False)
    assert list(shapes._LEVEL_SHAPES) == [level.content_hash]
    cached = runs()
    assert list(shapes._LEVEL_SHAPES) == [level.content_hash]

    def every_spec(engine: _native.Engine, level: Any, world: World) -> None:
        for spec, positioned in shapes.shape_specs(level, world):
            engine.add(spec, positioned)

    monkeypatch.setattr(run, "add_shapes", every_spec)
    assert runs() == cached


# Falling_A, on which most runs with position noise 5 crashed before the fix: (tool, x, y, seed)
MOVED_RUNS = [("obj3", 549.0, 462.5, 7930), ("obj2", 500.0, 126.7, 15849), ("obj1", 554.9, 294.9, 102958),
              ("obj1", 209.0, 139.0, 134634)]


def test_position_noise_keeps_each_polygons_vertex_order(monkeypatch: pytest.MonkeyPatch) -> None:
    """Position noise only translates bodies (game.noise.perturb_positions), so each polygon keeps the local
    vertices, in the original's order, of where build_world put its body. Matched where the noise had moved
    the body instead, one vertex could be taken for two corners, and setting the engine up divided by a
    zero-length edge."""
    level = load_level(Path(__file__).resolve().parents[2] / "levels" / "Falling_A.json")
    tool, x, y, seed = MOVED_RUNS[0]
    built = build_world(level, ORIGINAL_ENGINE, tool=(tool, x, y))
    moved = build_world(level, ORIGINAL_ENGINE, tool=(tool, x, y))
    perturb_positions(moved, 5.0, np.random.default_rng(seed))
    assert all(moved.bodies[n].position != built.bodies[n].position for n in moved.dynamic)
    assert all(moved.bodies[n].angle == 0 for n in moved.dynamic)

    def vertices(world: World) -> list[Any]:
        monkeypatch.setattr(shapes, "_POLYGONS", {})  # (matched afresh)
        return [spec[10] for spec, _ in shapes.shape_specs(level, world)]

    assert vertices(moved) == vertices(built)


def test_position_noise_runs_the_original_engine_where_it_crashed(monkeypatch: pytest.MonkeyPatch) -> None:
    level = load_level(Path(__file__).resolve().parents[2] / "levels" / "Falling_A.json")
    monkeypatch.setattr(shapes, "_LEVEL_SHAPES", {})
    monkeypatch.setattr(shapes, "_POLYGONS", {})
    for tool, x, y, seed in MOVED_RUNS:
        result = simulate(level, Placement(tool, x, y), settings=ORIGINAL_ENGINE, noise=NoiseParams(position=5.0),
                          rng=np.random.default_rng(seed), check_legality=False, record_every=0)
        assert result.outcome in (Outcome.SOLVED, Outcome.NOT_SOLVED)


def test_chipmunks_broad_phase_hands_over_every_pair_the_original_collides(monkeypatch: pytest.MonkeyPatch) -> None:
    """Chipmunk 7's tree finds the candidate pairs: in runs without sleeping, every pair the original collides
    in a step reaches the pre-solve. With sleeping the count rises (Chipmunk does not collide two sleeping
    bodies), which shows it counts."""
    import json

    root = Path(__file__).resolve().parents[2]
    runs = json.loads((Path(__file__).parent / "data" / "original_engine_runs.json").read_text())["runs"]
    made: list[OriginalContacts] = []
    real_init = OriginalContacts.__init__

    def spy(self: OriginalContacts, *args: Any, **kwargs: Any) -> None:
        real_init(self, *args, **kwargs)
        made.append(self)

    monkeypatch.setattr(OriginalContacts, "__init__", spy)
    levels = {name: load_level(root / "levels" / f"{name}.json") for name in {r["level"] for r in runs}}
    for ref in runs[::2]:
        made.clear()
        simulate(levels[ref["level"]], Placement(ref["tool"], ref["x"], ref["y"]), settings=ORIGINAL_ENGINE,
                 check_legality=False)
        assert made and sum(c.missed_pairs for c in made) == 0, ref
    made.clear()
    simulate(levels["Unsupport"], Placement("obj1", 90.0, 400.0), check_legality=False,
             settings=ORIGINAL_ENGINE.with_(sleep_time_threshold=0.2))
    assert sum(c.missed_pairs for c in made) > 0


def test_a_pair_chipmunk_does_not_collide_is_counted_as_missed() -> None:
    """The control for the test above: a box on a pedestal in one filter group, which Chipmunk 7 never collides
    and the original engine (which has no filters) does, is missed at every step it touches."""
    space, _, counts = _resting_box(first_moves=True)
    for shape in space.shapes:
        shape.filter = pymunk.ShapeFilter(group=1)
    contacts: OriginalContacts = space._vtlab_original_contacts  # type: ignore[attr-defined]
    for _ in range(50):
        space.step(0.01)
    assert not counts and contacts.missed_pairs > 0
