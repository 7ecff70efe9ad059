"""A run that fails inside the engine fails loudly, and the compiled contacts refuse a pymunk they were not
checked against (game.original_contacts.layout)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pymunk
import pytest

import game.contacts as run_contacts
import game.original_contacts.run as original_run
import game.original_contacts.shapes as original_shapes
from game import NoiseParams, Placement, parse_level, simulate
from game.errors import SimulationError
from game.goals import SpecificInGoalTracker
from game.original_contacts import _native
from game.original_contacts.layout import PYMUNK_VERSION, ChipmunkLayoutError, check, differences
from game.settings import CHIPMUNK7_CONTACTS, ORIGINAL_ENGINE, WorldSettings
from tests.game.helpers import table_level

KNOCK = Placement("obj1", 254, 400)  # the box lands on the ball, which rolls off the table into the cup


def test_the_c_structs_match_the_installed_pymunk() -> None:
    assert pymunk.version == PYMUNK_VERSION
    assert differences(_native.layout()) == []


def test_a_moved_field_or_another_pymunk_is_refused_naming_it() -> None:
    layout = [(name, size, dict(fields)) for name, size, fields in _native.layout()]
    name, size, fields = layout[0]
    fields["contacts"] += 8
    layout[0] = (name, size + 8, fields)
    problems = differences(layout, version="7.5.0")
    assert problems[0] == f"pymunk is 7.5.0, the original contacts were checked against {PYMUNK_VERSION}"
    assert any("sizeof(struct cpArbiter) is 184 in pymunk, 192 in the C code" in p for p in problems)
    assert any("struct cpArbiter.contacts is at offset 112 in pymunk, 120 in the C code" in p for p in problems)
    layout.append(("cpNoSuchStruct", 8, {}))
    with pytest.raises(ChipmunkLayoutError, match=r"do not match the installed pymunk: .*no complete struct cpNoSuch"):
        check(layout)


@pytest.mark.parametrize("settings", [CHIPMUNK7_CONTACTS, ORIGINAL_ENGINE], ids=["chipmunk7_contacts", "original_engine"])
def test_an_exception_in_a_collision_callback_fails_the_run(settings: WorldSettings,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    level = parse_level(table_level())
    assert simulate(level, KNOCK, settings=settings).solved

    def broken(self: SpecificInGoalTracker, obj: str, region: str, time: float) -> None:
        raise KeyError(region)

    monkeypatch.setattr(SpecificInGoalTracker, "entered", broken)
    with pytest.raises(SimulationError, match=r"a collision callback failed: KeyError\('Cup'\)"):
        simulate(level, KNOCK, settings=settings)


def test_an_error_inside_the_compiled_contacts_fails_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    level = parse_level(table_level())
    built = original_run.OriginalContacts.__init__

    def failing(self: original_run.OriginalContacts, *args: object, **kwargs: object) -> None:
        built(self, *args, **kwargs)  # type: ignore[arg-type]
        self.engine.fail("the contact buffer overflowed")  # as the C code does when it cannot go on

    monkeypatch.setattr(original_run.OriginalContacts, "__init__", failing)
    with pytest.raises(SimulationError, match="the original contacts failed: the contact buffer overflowed"):
        simulate(level, KNOCK, settings=ORIGINAL_ENGINE)


def test_an_error_in_a_late_contacts_begin_inside_the_compiled_pre_solve_fails_the_run(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled pre-solve calls Python when a late contact (game.late_contacts) begins; an error there
    (beyond the run's own guard) fails the run with it."""
    data = table_level()
    data["objects"]["Ball"]["position"] = [230, 215]  # on the table: a late contact, which begins after one step
    level = parse_level(data)
    noise = NoiseParams(collision_direction=0.1)
    assert simulate(level, KNOCK, noise=noise, rng=np.random.default_rng(0)).legal
    held = original_run.OriginalContacts.hold_late

    def broken(self: original_run.OriginalContacts, *args: Any, **kwargs: Any) -> None:
        held(self, *args, **kwargs)
        assert self.engine.late_begins is not None

        def begins(address: int) -> None:
            raise ZeroDivisionError("in the begin callback")
        self.engine.late_begins = begins

    monkeypatch.setattr(original_run.OriginalContacts, "hold_late", broken)
    with pytest.raises(SimulationError, match=r"the late contacts' begin callback raised ZeroDivisionError"):
        simulate(level, KNOCK, noise=noise, rng=np.random.default_rng(0))


@pytest.mark.parametrize(("settings", "module", "function", "error"), [
    (ORIGINAL_ENGINE, original_shapes, "clockwise_polygon", ZeroDivisionError("float division by zero")),
    (CHIPMUNK7_CONTACTS, run_contacts, "missing_static_pairs", IndexError("list index out of range")),
], ids=["original_engine_shapes", "chipmunk7_contacts_late_contacts"])
def test_an_exception_while_setting_a_run_up_fails_the_run(settings: WorldSettings, module: Any, function: str,
                                                           error: Exception, monkeypatch: pytest.MonkeyPatch) -> None:
    """An error setting up a run's engine (as position noise once made clockwise_polygon divide by zero) is a
    SimulationError naming the level and the cause, never a bare ZeroDivisionError or IndexError."""
    level = parse_level(table_level())
    assert simulate(level, KNOCK, settings=settings).solved

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise error

    monkeypatch.setattr(module, function, broken)  # (the tool's polygons are matched afresh in every run)
    with pytest.raises(SimulationError, match=rf"level 'TestTable': the engine could not be set up for this run "
                                              rf"\({type(error).__name__}\(") as raised:
        simulate(level, KNOCK, settings=settings)
    assert raised.value.__cause__ is error
