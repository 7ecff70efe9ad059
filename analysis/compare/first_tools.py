"""Which tool people and the models try first on each level.

People's first tool is far from uniform: on most original levels one tool takes half or more of
the participants' first placements (Launch_B obj1 74 %, Prevention_A obj3 70 %, Catapult obj2
66 %). A model whose prior draws tools uniformly, and whose imagination barely tells the tools
apart, picks people's favourite less often. This module counts the first tools and scores how far
a model's choice is from people's: the total variation distance between the two distributions
over the level's tools (0 = the same shares, 1 = no tool in common), and whether the model picks
people's favourite tool less often than people do.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from analysis.attempts import ModelAttempt
from analysis.compare.outcomes import first_actions
from analysis.model.likelihood import Placement


def people_first_tools(firsts: Mapping[str, Sequence[Placement]]) -> dict[str, Counter[str]]:
    """Per level: how many participants placed each tool first, from ``analysis.fit.first_placements``."""
    return {lv: Counter(tool for tool, _, _ in placements) for lv, placements in firsts.items()}


def model_first_tools(rows: Iterable[ModelAttempt]) -> dict[str, Counter[str]]:
    """Per level: how many model runs placed each tool first (``analysis.compare.outcomes.first_actions``)."""
    return {lv: Counter(r.Tool for r in runs) for lv, runs in first_actions(rows).items()}


def total_variation(a: Counter[str], b: Counter[str]) -> float:
    """Half the summed absolute difference of the two share distributions (both must be non-empty)."""
    na, nb = sum(a.values()), sum(b.values())
    if not na or not nb:
        raise ValueError("total variation needs at least one first placement on each side")
    return 0.5 * sum(abs(a[t] / na - b[t] / nb) for t in set(a) | set(b))


def share(counts: Counter[str], tool: str) -> float:
    """The share of first placements that used ``tool`` (``counts`` must be non-empty)."""
    return counts[tool] / sum(counts.values())


def favourite(counts: Counter[str]) -> str:
    """The most frequent tool; a tie goes to the tool named first (obj1 before obj2)."""
    return min(counts, key=lambda t: (-counts[t], t))


@dataclass(frozen=True)
class FirstToolFit:
    """How one model's first tools compare with people's over the levels both played."""

    levels: tuple[str, ...]
    mean_total_variation: float
    favourite_less_often: tuple[str, ...]  # levels where the model picks people's favourite less often


def compare_first_tools(people: Mapping[str, Counter[str]], model: Mapping[str, Counter[str]]) -> FirstToolFit:
    levels = tuple(sorted(lv for lv in people if lv in model and people[lv] and model[lv]))
    if not levels:
        raise ValueError("no level with first placements of both people and the model")
    tvs = [total_variation(people[lv], model[lv]) for lv in levels]
    less = []
    for lv in levels:
        fav = favourite(people[lv])
        if share(model[lv], fav) < share(people[lv], fav):
            less.append(lv)
    return FirstToolFit(levels, sum(tvs) / len(tvs), tuple(less))
