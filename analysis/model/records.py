"""Model attempt rows: one record type for the CSV header, the writer and the reader.

The first seven columns are the published Virtual Tools model layout
``Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY`` (Trial = level id, Idx = model run,
AttemptNum from 0, TotalAttempts = attempts the run used, or ``max_attempts + 1`` = 11 for a run
that never succeeded). vtlab's own columns follow: ``variant``, ``seed`` (the run's own seed:
``run_model(level, variant, params, numpy.random.default_rng(seed))`` replays the run), ``success``
(this attempt solved the level) and ``reward`` (of this real attempt).
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from analysis.model.agent import ModelAttempt
from analysis.textfile import not_gzip, open_text


@dataclass(frozen=True)
class ModelRecord:
    """One real attempt of one model run, as written to and read from the CSV."""

    trial: str = field(metadata={"column": "Trial"})
    idx: int = field(metadata={"column": "Idx"})
    attempt_num: int = field(metadata={"column": "AttemptNum"})
    total_attempts: int = field(metadata={"column": "TotalAttempts"})
    tool: str = field(metadata={"column": "Tool"})
    pos_x: float = field(metadata={"column": "PosX"})
    pos_y: float = field(metadata={"column": "PosY"})
    variant: str = field(metadata={"column": "variant"})
    seed: int = field(metadata={"column": "seed"})
    success: bool = field(metadata={"column": "success"})
    reward: float = field(metadata={"column": "reward"})

    def as_row(self) -> list[str]:
        return [_format(getattr(self, f.name)) for f in fields(self)]


COLUMNS: tuple[str, ...] = tuple(f.metadata["column"] for f in fields(ModelRecord))
PUBLISHED_COLUMNS = COLUMNS[:7]
_TYPES = {f.metadata["column"]: f.type for f in fields(ModelRecord)}
_TRUE = {"true", "1", "yes"}
_FALSE = {"false", "0", "no"}


def _format(value: Any) -> str:
    if isinstance(value, bool):
        return "True" if value else "False"
    if isinstance(value, float):
        return repr(value)  # round-trips exactly, so a re-read equals what was written
    return str(value)


def records_for_run(
    level_id: str, idx: int, attempts: Sequence[ModelAttempt], variant: str, seed: int, max_attempts: int
) -> list[ModelRecord]:
    """The rows of one run; TotalAttempts is the attempts used, or ``max_attempts + 1`` if unsolved."""
    solved = bool(attempts) and attempts[-1].success
    total = len(attempts) if solved else max_attempts + 1
    return [
        ModelRecord(level_id, idx, a.attempt_num, total, a.tool, a.x, a.y, variant, seed, a.success, a.reward)
        for a in attempts
    ]


def write_records(path: str | Path, records: Iterable[ModelRecord]) -> int:
    """Write the header and the rows (gzip-compressed when ``path`` ends in ``.gz``); returns the number of rows."""
    n = 0
    with open_text(path, "w") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for r in records:
            writer.writerow(r.as_row())
            n += 1
    return n


def _parse(column: str, text: str, where: str) -> Any:
    kind = _TYPES[column]
    try:
        if kind == "int":
            value = float(text)  # "3.0" from a spreadsheet is fine; "3.5" is not
            if not value.is_integer():
                raise ValueError
            return int(value) if abs(value) < 2**53 else int(text)
        if kind == "float":
            return float(text)
        if kind == "bool":
            low = text.strip().lower()
            if low in _TRUE | _FALSE:
                return low in _TRUE
            raise ValueError
    except ValueError:
        raise ValueError(f"{where}: column {column}: cannot read {text!r} as {kind}") from None
    return text


def read_records(path: str | Path) -> list[ModelRecord]:
    """Read a model CSV written by ``write_records``.

    A file with only the published seven columns is read too; vtlab's own columns then default to
    variant ``""``, seed -1, success = the last row of a run with TotalAttempts <= 10, reward NaN.
    """
    p = Path(path)
    with open_text(p, "r") as fh:
        reader = csv.DictReader(fh)
        try:
            header = reader.fieldnames or []
            rows = list(reader)
        except (OSError, EOFError) as exc:  # a .gz name on a file that is not (all) gzip
            raise ValueError(not_gzip(p, exc)) from None
    missing = [c for c in PUBLISHED_COLUMNS if c not in header]
    if missing:
        raise ValueError(f"{p}: missing column(s) {', '.join(missing)}; expected {','.join(COLUMNS)}")
    out: list[ModelRecord] = []
    for i, row in enumerate(rows):
        where = f"{p}: line {i + 2}"
        values = {c: _parse(c, row[c], where) for c in PUBLISHED_COLUMNS}
        if all(c in header for c in COLUMNS):
            values.update({c: _parse(c, row[c], where) for c in COLUMNS[7:]})
        else:
            last = i + 1 == len(rows) or rows[i + 1]["Idx"] != row["Idx"] or rows[i + 1]["Trial"] != row["Trial"]
            values.update(variant="", seed=-1, success=last and values["TotalAttempts"] <= 10, reward=float("nan"))
        out.append(ModelRecord(*(values[c] for c in COLUMNS)))
    return out
