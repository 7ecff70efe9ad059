"""The level format: validation messages, normalisation, content hash, schema, public view."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from game import geometry
from game.level import Level, LevelError, json_schema, load_level, load_levels, parse_level, write_level
from tests.game.helpers import table_level


def errors_of(data: object, source: str = "levels/T.json") -> str:
    with pytest.raises(LevelError) as info:
        parse_level(data, source)
    return str(info.value)


def test_valid_level_parses() -> None:
    level = parse_level(table_level())
    assert list(level.objects)[-1] == "Cup"  # file order is kept: it is the order bodies are added
    assert level.dynamic_names() == ["Ball"]
    assert level.target_names() == ["Ball"]


def test_negative_radius_names_file_field_and_problem() -> None:
    data = table_level()
    data["objects"]["Ball"]["radius"] = -3
    assert errors_of(data, "levels/Basic.json") == "levels/Basic.json: objects.Ball.radius: must be > 0"


def test_concave_polygon_rejected_with_its_location() -> None:
    data = table_level()
    data["objects"]["Table"]["vertices"] = [[0, 0], [100, 0], [50, 20], [100, 100], [0, 100]]
    msg = errors_of(data)
    assert "objects.Table.vertices" in msg and "convex" in msg


def test_counter_clockwise_polygon_accepted_and_stored_clockwise() -> None:
    data = table_level()
    ccw = [[200, 1], [580, 1], [580, 200], [200, 200]]
    assert geometry.signed_area(ccw) > 0
    data["objects"]["Table"]["vertices"] = ccw
    level = parse_level(data)
    stored = level.objects["Table"].vertices  # type: ignore[union-attr]
    assert geometry.signed_area(stored) < 0
    assert sorted(map(tuple, stored)) == sorted(map(tuple, ccw))


def test_tools_must_be_exactly_three() -> None:
    data = table_level()
    del data["tools"]["obj3"]
    assert "exactly three tools" in errors_of(data)


def test_unknown_goal_reference_and_unknown_field() -> None:
    data = table_level()
    data["goal"]["goal"] = "Nowhere"
    assert "goal.goal: no object named 'Nowhere'" in errors_of(data)
    data = table_level()
    data["objects"]["Ball"]["radiu"] = 3
    assert "objects.Ball.radiu: is not a known field" in errors_of(data)


def test_non_finite_numbers_rejected() -> None:
    data = table_level()
    data["objects"]["Ball"]["position"] = [float("nan"), 3]
    assert "objects.Ball.position.0" in errors_of(data)


def test_solution_with_unknown_tool_rejected() -> None:
    assert "solutions.0.tool" in errors_of(table_level(solutions=[{"tool": "hammer", "x": 1, "y": 2}]))


def test_content_hash_is_stable_and_changes_with_content() -> None:
    a = parse_level(table_level())
    b = parse_level(copy.deepcopy(table_level()))
    assert a.content_hash == b.content_hash and len(a.content_hash) == 64
    changed = table_level()
    changed["objects"]["Ball"]["radius"] = 16
    assert parse_level(changed).content_hash != a.content_hash


def test_winding_does_not_change_the_hash() -> None:
    data = table_level()
    data["objects"]["Table"]["vertices"] = list(reversed(data["objects"]["Table"]["vertices"]))
    assert parse_level(data).content_hash == parse_level(table_level()).content_hash


def test_public_view_hides_solutions() -> None:
    level = parse_level(table_level(solutions=[{"tool": "obj1", "x": 300, "y": 300}], intended_solutions="push",
                                    concept="the left leg is missing"))
    public = level.public_dict()
    assert "solutions" not in public and "intended_solutions" not in public
    assert "concept" not in public and "left leg" not in json.dumps(public)  # a hint, not for participants
    assert public["content_hash"] == level.content_hash
    assert "300" not in json.dumps(public["tools"])


def test_file_round_trip_and_id_must_match_file_name(tmp_path: Path) -> None:
    level = parse_level(table_level())
    path = tmp_path / "TestTable.json"
    write_level(level, path)
    assert load_level(path) == level
    wrong = tmp_path / "Other.json"
    write_level(level, wrong)
    with pytest.raises(LevelError, match="does not match the file name"):
        load_level(wrong)
    wrong.unlink()
    assert list(load_levels(tmp_path)) == ["TestTable"]


def test_unreadable_and_invalid_json_files(tmp_path: Path) -> None:
    bad = tmp_path / "Bad.json"
    bad.write_text("{ not json")
    with pytest.raises(LevelError, match=r"Bad.json: not valid JSON.*line 1"):
        load_level(bad)
    with pytest.raises(LevelError, match="cannot read"):
        load_level(tmp_path / "Missing.json")


def test_json_schema_is_published_and_matches_a_level() -> None:
    schema = json_schema()
    assert schema["title"] == "Level"
    assert {"objects", "tools", "goal"} <= set(schema["required"])
    assert "Ball" in json.dumps(schema["$defs"])
    Level.model_validate(table_level())


json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=5),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=20,
)


@settings(max_examples=150, deadline=None)
@given(path=st.lists(st.sampled_from(["objects", "Ball", "Table", "Cup", "radius", "position", "vertices", "tools",
                                      "obj1", "goal", "duration", "points", "width", 0, 1]), min_size=1, max_size=4),
       value=json_values)
def test_malformed_levels_raise_level_error_only(path: list[object], value: object) -> None:
    """Replacing any part of a valid level with junk gives a LevelError or a valid level, nothing else."""
    data: object = table_level()
    node = data
    for key in path[:-1]:
        if isinstance(node, dict) and key in node:
            node = node[key]
        elif isinstance(node, list) and isinstance(key, int) and key < len(node):
            node = node[key]
        else:
            break
    last = path[-1]
    if isinstance(node, dict):
        node[str(last)] = value
    elif isinstance(node, list) and isinstance(last, int) and last < len(node):
        node[last] = value
    try:
        parse_level(data, "fuzz.json")
    except LevelError as exc:
        assert str(exc).startswith("fuzz.json: ")


def test_content_hash_follows_a_copy_with_changes() -> None:
    level = parse_level(table_level())
    original = level.content_hash
    moved = level.model_copy(update={"instruction": "Something else"})
    assert moved.content_hash != original
    assert level.model_copy().content_hash == original


def test_goal_errors_name_the_field_without_the_union_tag() -> None:
    data = table_level()
    data["goal"]["duration"] = -1
    assert errors_of(data, "levels/Basic.json") == "levels/Basic.json: goal.duration: must be >= 0"


def test_an_object_named_like_a_type_keeps_its_name_in_errors() -> None:
    data = table_level()
    data["objects"]["Poly"] = {"type": "Ball", "position": [300, 400], "radius": 0}
    assert errors_of(data) == "levels/T.json: objects.Poly.radius: must be > 0"
