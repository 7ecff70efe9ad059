"""First tools: counting, the distance between people's and a model's choice, people's favourite."""

from __future__ import annotations

from collections import Counter

import pytest

from analysis.attempts import HumanAttempt, ModelAttempt
from analysis.compare.first_tools import (
    compare_first_tools,
    favourite,
    model_first_tools,
    people_first_tools,
    total_variation,
)
from analysis.fit import first_placements


def human(pid: str, level: str, num: int, tool: str) -> HumanAttempt:
    return HumanAttempt(
        ID=pid, Trial=level, AttemptNum=num, Tool=tool, PosX=1.0, PosY=1.0, Time=0.0,
        SuccessTrial=False, TrialOrder=0, SuccessPlace=False,
    )  # fmt: skip


def model(idx: int, level: str, num: int, tool: str) -> ModelAttempt:
    return ModelAttempt(Trial=level, Idx=idx, AttemptNum=num, TotalAttempts=3, Tool=tool, PosX=1.0, PosY=1.0)


def test_only_first_placements_count() -> None:
    rows = [human("p1", "A", 1, "obj3"), human("p1", "A", 0, "obj1"), human("p2", "A", 0, "obj2")]
    assert people_first_tools(first_placements(rows)) == {"A": Counter(obj1=1, obj2=1)}
    runs = [model(0, "A", 0, "obj2"), model(0, "A", 1, "obj1"), model(1, "A", 0, "obj2")]
    assert model_first_tools(runs) == {"A": Counter(obj2=2)}


def test_total_variation_and_favourite() -> None:
    assert total_variation(Counter(obj1=2), Counter(obj1=5)) == 0.0
    assert total_variation(Counter(obj1=1), Counter(obj2=3)) == 1.0
    assert total_variation(Counter(obj1=3, obj2=1), Counter(obj1=1, obj2=1)) == pytest.approx(0.25)
    assert favourite(Counter(obj2=2, obj1=2, obj3=1)) == "obj1"  # a tie goes to the tool named first
    assert favourite(Counter(obj2=3, obj1=2)) == "obj2"
    with pytest.raises(ValueError, match="at least one first placement"):
        total_variation(Counter(), Counter(obj1=1))


def test_a_model_that_spreads_its_tools_picks_peoples_favourite_less_often() -> None:
    people = {"A": Counter(obj1=8, obj2=1, obj3=1), "B": Counter(obj2=5, obj3=5)}
    model_ = {"A": Counter(obj1=1, obj2=1, obj3=1), "B": Counter(obj2=9, obj3=1), "C": Counter(obj1=1)}
    fit = compare_first_tools(people, model_)
    assert fit.levels == ("A", "B")  # C: no people
    assert fit.favourite_less_often == ("A",)  # B's favourite (obj2, the tie's first) is picked more often
    assert fit.mean_total_variation == pytest.approx((0.8 - 1 / 3 + 0.4) / 2)
    with pytest.raises(ValueError, match="no level"):
        compare_first_tools(people, {"C": Counter(obj1=1)})
