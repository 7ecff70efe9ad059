"""From attempt rows to per-level outcomes: how many placements each participant or model run used,
and whether (and when) it solved the level. Definitions follow ssr-model.md §3.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from analysis.attempts import MAX_ATTEMPTS, HumanAttempt, ModelAttempt


@dataclass(frozen=True)
class Outcomes:
    """One level's players (participants or model runs), one entry each, in a fixed order.

    attempts: placements counted for the attempts statistic.
    solved: whether the player solved the level (people: a logged solving placement, the published
        analysis's definition; models: within 10).
    solved_at: 1-based number of the solving placement, ``inf`` when never solved.
    reported: people: solved by their own record, SuccessTrial, also when the solving placement is
        missing from the log (``None``: the same as ``solved``, as for models).
    """

    players: tuple[str, ...]
    attempts: np.ndarray
    solved: np.ndarray
    solved_at: np.ndarray
    reported: np.ndarray | None = field(default=None)

    @property
    def solved_reported(self) -> np.ndarray:
        return self.solved if self.reported is None else self.reported

    def __len__(self) -> int:
        return len(self.players)

    @property
    def mean_attempts(self) -> float:
        return float(self.attempts.mean())

    @property
    def accuracy(self) -> float:
        return float(self.solved.mean())

    @property
    def accuracy_reported(self) -> float:
        """Share solved by the players' own record (people: SuccessTrial)."""
        return float(self.solved_reported.mean())

    @property
    def accuracy_within(self) -> float:
        """Share solved within 10 placements (the stricter definition for people)."""
        return float((self.solved_at <= MAX_ATTEMPTS).mean())

    def solved_within(self, k: int) -> float:
        """Share of players whose solving placement was among their first ``k``."""
        return float((self.solved_at <= k).mean())


def _outcomes(
    players: list[str],
    attempts: list[float],
    solved: list[bool],
    solved_at: list[float],
    reported: list[bool] | None = None,
) -> Outcomes:
    return Outcomes(
        players=tuple(players),
        attempts=np.asarray(attempts, dtype=float),
        solved=np.asarray(solved, dtype=bool),
        solved_at=np.asarray(solved_at, dtype=float),
        reported=None if reported is None else np.asarray(reported, dtype=bool),
    )


def human_outcomes(rows: Iterable[HumanAttempt]) -> dict[str, Outcomes]:
    """Per level: each participant's placements up to and including the first success (all if never solved).

    A participant solved the level when one of their logged placements is flagged as the success
    (SuccessPlace): the published analysis's definition. Scored this way, the published SSUP runs'
    accuracy correlates with people's at r = 0.87, the paper's 0.86; with SuccessTrial it would be 0.74.

    In the published table some participants are solved by SuccessTrial with no placement flagged as
    the success (61 of 1,316 sessions on the 20 original levels; 14 of 46 on Towers_B), and none of
    their logged placements solves when replayed on the original engine: the solving placement was
    not logged. They count as unsolved here, their attempts are all logged placements (the published
    definition), and ``reported`` keeps SuccessTrial, for the "solved by their own record" accuracy.
    """
    by_player: dict[tuple[str, str], list[HumanAttempt]] = {}
    for r in rows:
        by_player.setdefault((r.Trial, r.ID), []).append(r)
    grouped: dict[str, tuple[list[str], list[float], list[bool], list[float], list[bool]]] = {}
    for (level, pid), placements in sorted(by_player.items()):
        placements.sort(key=lambda r: r.AttemptNum)
        first = next((i for i, r in enumerate(placements) if r.SuccessPlace), None)
        g = grouped.setdefault(level, ([], [], [], [], []))
        g[0].append(pid)
        g[1].append(float(len(placements) if first is None else first + 1))
        g[2].append(first is not None)
        g[3].append(float("inf") if first is None else float(first + 1))
        g[4].append(first is not None or any(r.SuccessTrial for r in placements))
    return {level: _outcomes(*g) for level, g in grouped.items()}


def run_solved(rows: Iterable[ModelAttempt]) -> dict[tuple[str, int], tuple[int, bool]]:
    """Per (level, run): TotalAttempts and whether the run solved the level.

    vtlab's own files say so in the ``success`` column (which also covers runs with a cap other than
    10); the published layout says it with TotalAttempts <= 10 (11 = unsolved).
    """
    totals: dict[tuple[str, int], int] = {}
    flags: dict[tuple[str, int], bool | None] = {}
    for r in rows:
        key = (r.Trial, r.Idx)
        totals[key] = r.TotalAttempts
        if r.success is not None:
            flags[key] = bool(flags.get(key)) or r.success
        else:
            flags.setdefault(key, None)
    return {k: (t, t <= MAX_ATTEMPTS if flags[k] is None else bool(flags[k])) for k, t in totals.items()}


def model_outcomes(rows: Iterable[ModelAttempt]) -> dict[str, Outcomes]:
    """Per level: each run's attempts = min(TotalAttempts, 10), and whether it solved the level.

    An unsolved run's TotalAttempts is the cap + 1 (11 in the published layout), so it counts cap attempts.
    """
    grouped: dict[str, tuple[list[str], list[float], list[bool], list[float]]] = {}
    for (level, run), (total, solved) in sorted(run_solved(rows).items()):
        attempts = min(total if solved else total - 1, MAX_ATTEMPTS)
        g = grouped.setdefault(level, ([], [], [], []))
        g[0].append(str(run))
        g[1].append(float(attempts))
        g[2].append(solved)
        g[3].append(float(total) if solved else float("inf"))
    return {level: _outcomes(*g) for level, g in grouped.items()}


def first_actions(rows: Iterable[ModelAttempt]) -> dict[str, list[ModelAttempt]]:
    """Per level: each run's first real attempt."""
    first: dict[tuple[str, int], ModelAttempt] = {}
    for r in rows:
        key = (r.Trial, r.Idx)
        if key not in first or r.AttemptNum < first[key].AttemptNum:
            first[key] = r
    out: dict[str, list[ModelAttempt]] = {}
    for (level, _), r in sorted(first.items()):
        out.setdefault(level, []).append(r)
    return out


def solving_actions(rows: Iterable[ModelAttempt]) -> dict[str, list[ModelAttempt]]:
    """Per level: the last attempt of each run that solved the level (that attempt is its success)."""
    rows = list(rows)
    solved = run_solved(rows)
    last: dict[tuple[str, int], ModelAttempt] = {}
    for r in rows:
        if not solved[(r.Trial, r.Idx)][1]:
            continue
        key = (r.Trial, r.Idx)
        if key not in last or r.AttemptNum > last[key].AttemptNum:
            last[key] = r
    out: dict[str, list[ModelAttempt]] = {}
    for (level, _), r in sorted(last.items()):
        out.setdefault(level, []).append(r)
    return out


def human_first_and_solving(
    rows: Iterable[HumanAttempt],
) -> tuple[dict[str, list[HumanAttempt]], dict[str, list[HumanAttempt]]]:
    """Per level: each participant's first placement, and their first successful placement."""
    first: dict[tuple[str, str], HumanAttempt] = {}
    solving: dict[tuple[str, str], HumanAttempt] = {}
    for r in rows:
        key = (r.Trial, r.ID)
        if key not in first or r.AttemptNum < first[key].AttemptNum:
            first[key] = r
        if r.SuccessPlace and (key not in solving or r.AttemptNum < solving[key].AttemptNum):
            solving[key] = r
    a: dict[str, list[HumanAttempt]] = {}
    b: dict[str, list[HumanAttempt]] = {}
    for (level, _), r in sorted(first.items()):
        a.setdefault(level, []).append(r)
    for (level, _), r in sorted(solving.items()):
        b.setdefault(level, []).append(r)
    return a, b
