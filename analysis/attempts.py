"""The one reader of attempt tables, validated row by row: people's and the model's.

Human attempts: the published Virtual Tools release (``FullGameSuccessData.csv``) and vtlab's own
export (``vtlab export attempts``, docs/server.md's data dictionary), whose first ten columns are the
published ones; of its further columns the reader uses ``practice`` and ``session_kind``:

    ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace

Model attempts (the published model layout; ``vtlab model run`` adds variant, seed, success, reward):

    Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY[,variant,seed,success,reward]

A table whose name ends in ``.gz`` is read through gzip (the model runs kept in ``docs/model/runs``).
Every problem is reported as ``file:line: column: problem`` so that it can be fixed in an editor.
By default a bad row makes the whole table unusable (``TableError``); a caller that can work with
the good rows (the replay of recorded outcomes) passes a ``malformed`` list and gets every bad row
there instead. Every analysis command reads its tables here (compare, sessions, fit, replay); this
module reads the exported files, never the server's tables, and imports nothing of ``server``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError

from analysis.textfile import not_gzip, open_text

HUMAN_COLUMNS = (
    "ID",
    "Trial",
    "AttemptNum",
    "Tool",
    "PosX",
    "PosY",
    "Time",
    "SuccessTrial",
    "TrialOrder",
    "SuccessPlace",
)
MODEL_COLUMNS = ("Trial", "Idx", "AttemptNum", "TotalAttempts", "Tool", "PosX", "PosY")
MODEL_OPTIONAL = ("variant", "seed", "success", "reward")
# a model run stops after 10 real attempts; TotalAttempts = 11 marks a run that never solved the level
MAX_ATTEMPTS = 10
UNSOLVED_TOTAL = MAX_ATTEMPTS + 1
MAX_ERRORS = 20  # stop listing problems after this many; the first ones are what needs fixing


class TableError(ValueError):
    """An attempt table that cannot be used; the message names the file, line and column."""


@dataclass(frozen=True)
class Malformed:
    """A row that could not be read: its line in the file (header = 1) and what is wrong with it."""

    line: int
    problem: str


def _blank_to_none(value: Any) -> Any:
    return None if isinstance(value, str) and value.strip() == "" else value


def _float_int(value: Any) -> Any:
    # pandas writes integer columns with NaNs as floats ("3.0"); accept those, refuse "3.5"
    if isinstance(value, str):
        s = value.strip()
        try:
            return int(s)  # exact, also for 63-bit run seeds beyond a float's 53 bits
        except ValueError:
            pass
        try:
            f = float(s)
        except ValueError:
            return s
        if math.isfinite(f) and f.is_integer():
            return int(f)
        return s
    return value


Int = Annotated[int, BeforeValidator(_float_int)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Name = Annotated[str, Field(min_length=1)]


class _Row(BaseModel):
    model_config = ConfigDict(extra="ignore", frozen=True, str_strip_whitespace=True)


class HumanAttempt(_Row):
    """One participant placement."""

    ID: Name
    Trial: Name
    AttemptNum: Annotated[Int, Field(ge=0)]
    Tool: Name
    PosX: Finite
    PosY: Finite
    Time: Annotated[Finite | None, BeforeValidator(_blank_to_none)] = None
    SuccessTrial: bool
    TrialOrder: Annotated[Int | None, BeforeValidator(_blank_to_none)] = None
    SuccessPlace: bool
    # vtlab's export marks its practice level; the published layout has no such column
    practice: Annotated[bool | None, BeforeValidator(_blank_to_none)] = None
    session_kind: Annotated[str | None, BeforeValidator(_blank_to_none)] = None  # vtlab: live, test or pilot
    line: int = Field(default=0, exclude=True)  # line of the row in its file (header = 1), set by the reader


class ModelAttempt(_Row):
    """One real attempt of one model run."""

    Trial: Name
    Idx: Int
    AttemptNum: Annotated[Int, Field(ge=0)]
    TotalAttempts: Annotated[Int, Field(ge=1, le=UNSOLVED_TOTAL)]
    Tool: Name
    PosX: Finite
    PosY: Finite
    variant: Annotated[str | None, BeforeValidator(_blank_to_none)] = None
    seed: Annotated[Int | None, BeforeValidator(_blank_to_none)] = None
    success: Annotated[bool | None, BeforeValidator(_blank_to_none)] = None
    reward: Annotated[Finite | None, BeforeValidator(_blank_to_none)] = None


_HINTS = {
    "int_parsing": "must be a whole number",
    "int_from_float": "must be a whole number",
    "float_parsing": "must be a number",
    "finite_number": "must be a finite number (not nan or inf)",
    "bool_parsing": "must be True/False (or 1/0)",
    "string_too_short": "must not be empty",
}


def _describe(err: Any) -> str:
    col = ".".join(str(p) for p in err["loc"]) or "row"
    value = err.get("input")
    msg = _HINTS.get(err["type"], str(err["msg"]))
    if err["type"] == "missing":
        return f"{col}: is required"
    shown = "" if isinstance(value, dict) else f" (got {value!r})"
    return f"{col}: {msg}{shown}"


def _rows(path: Path, required: tuple[str, ...]) -> Iterator[tuple[int, dict[str, str | None] | str]]:
    """(line number, row or the problem that makes it unreadable) for each non-empty data row; the
    header is checked first (TableError if it lacks a required column)."""
    try:
        handle = open_text(path, "r", encoding="utf-8-sig")
    except OSError as exc:
        raise TableError(f"{path}: cannot read: {exc.strerror}") from None
    with handle:
        reader = csv.DictReader(handle)
        try:
            header = reader.fieldnames
        except UnicodeDecodeError:
            raise TableError(f"{path}: not UTF-8 text; save the table as UTF-8 CSV") from None
        except (OSError, EOFError) as exc:  # a .gz name on a file that is not (all) gzip
            raise TableError(not_gzip(path, exc)) from None
        if not header:
            raise TableError(f"{path}: the file is empty; expected a header line {','.join(required)}")
        missing = [c for c in required if c not in header]
        if missing:
            raise TableError(
                f"{path}:1: missing column(s) {', '.join(missing)}; expected a header with "
                f"{','.join(required)} (found {','.join(h or '?' for h in header)})"
            )
        try:
            for row in reader:
                extra = row.pop(None, None)
                if extra is not None:  # more cells than header columns
                    yield reader.line_num, (
                        f"{len(header) + len(extra)} cells for {len(header)} columns; check for an unquoted comma"
                    )
                elif any(v is None for v in row.values()):
                    yield reader.line_num, f"{sum(v is None for v in row.values())} cell(s) missing at the end of the row"
                elif any((v or "").strip() for v in row.values()):
                    yield reader.line_num, row
        except csv.Error as exc:
            raise TableError(f"{path}:{reader.line_num}: not valid CSV: {exc}") from None
        except UnicodeDecodeError:
            raise TableError(f"{path}: not UTF-8 text; save the table as UTF-8 CSV") from None
        except (OSError, EOFError) as exc:
            raise TableError(not_gzip(path, exc)) from None


def read_table(
    path: str | Path, model: type[_Row], required: tuple[str, ...], malformed: list[Malformed] | None = None
) -> list[Any]:
    """Every row of a table as ``model``; TableError listing the first problems, or, with a ``malformed``
    list, the bad rows appended there (one entry per row) and the good ones returned."""
    p = Path(path)
    out: list[Any] = []
    errors: list[str] = []
    for line, row in _rows(p, required):
        if isinstance(row, str):
            problems = [row]
        else:
            try:
                out.append(model.model_validate({**row, "line": line}))
                continue
            except ValidationError as exc:
                problems = [_describe(e) for e in exc.errors()]
        if malformed is not None:
            malformed.append(Malformed(line, "; ".join(problems)))
            continue
        errors.extend(f"{p}:{line}: {problem}" for problem in problems)
        if len(errors) >= MAX_ERRORS:
            errors.append(f"{p}: stopped after {MAX_ERRORS} problems")
            break
    if errors:
        raise TableError("\n".join(errors))
    if not out and malformed is None:
        raise TableError(f"{p}: no data rows after the header")
    return out


def read_human(
    path: str | Path,
    *,
    include_practice: bool = False,
    kinds: Collection[str] | None = None,
    notes: list[str] | None = None,
    dedupe: bool = True,
    malformed: list[Malformed] | None = None,
) -> list[HumanAttempt]:
    """All placements of a human attempt table (published layout or vtlab's export).

    Rows of vtlab's practice level (``practice`` = True) are left out unless ``include_practice``.
    ``kinds`` keeps only vtlab sessions of those kinds (e.g. ``{"live"}``); tables without a
    ``session_kind`` column are refused then, since the filter could not be applied.
    With ``dedupe`` (the default, for analyses of people's sequences) a participant who appears on a
    level under two TrialOrders (the published release has a few such repeated blocks) keeps the first
    one, and a repeated attempt number within one TrialOrder keeps its first row; both are counted
    in ``notes`` when a list is given. ``dedupe=False`` keeps every recorded row (a replay of recorded
    outcomes re-simulates each). ``malformed``: see the module docstring.
    """
    rows: list[HumanAttempt] = read_table(path, HumanAttempt, HUMAN_COLUMNS, malformed)
    if not include_practice:
        rows = [r for r in rows if not r.practice]
        if not rows and malformed is None:
            raise TableError(f"{path}: every row is a practice placement; nothing to analyse")
    if kinds is not None:
        if any(r.session_kind is None for r in rows):
            raise TableError(
                f"{path}: no session_kind column (or empty cells); only vtlab's export can be filtered by session kind"
            )
        rows = [r for r in rows if r.session_kind in kinds]
        if not rows:
            raise TableError(f"{path}: no rows of session kind {', '.join(sorted(kinds))}")
    return _dedupe(rows, str(path), notes) if dedupe else rows


def _dedupe(rows: list[HumanAttempt], path: str, notes: list[str] | None) -> list[HumanAttempt]:
    # a row without TrialOrder belongs to whatever play its participant-level pair has
    first_order: dict[tuple[str, str], int] = {}
    repeated_blocks: set[tuple[str, str]] = set()
    for r in rows:
        if r.TrialOrder is None:
            continue
        key = (r.ID, r.Trial)
        order = first_order.setdefault(key, r.TrialOrder)
        if r.TrialOrder != order:
            repeated_blocks.add(key)
            first_order[key] = min(order, r.TrialOrder)
    kept: list[HumanAttempt] = []
    seen: set[tuple[str, str, int]] = set()
    duplicates = 0
    for r in rows:
        if r.TrialOrder is not None and r.TrialOrder != first_order[(r.ID, r.Trial)]:
            continue
        attempt = (r.ID, r.Trial, r.AttemptNum)
        if attempt in seen:
            duplicates += 1
            continue
        seen.add(attempt)
        kept.append(r)
    if notes is not None:
        if repeated_blocks:
            notes.append(
                f"{path}: {len(repeated_blocks)} participant-level pair(s) appear under two TrialOrders; "
                "the first-played one is used"
            )
        if duplicates:
            notes.append(f"{path}: {duplicates} row(s) repeat an attempt number of the same play; the first is kept")
    return kept


def read_model(path: str | Path) -> list[ModelAttempt]:
    """All attempts of a model attempt table; checks that each run's rows agree on TotalAttempts."""
    rows: list[ModelAttempt] = read_table(path, ModelAttempt, MODEL_COLUMNS)
    totals: dict[tuple[str | None, str, int], int] = {}
    counts: dict[tuple[str | None, str, int], int] = {}
    for r in rows:
        key = (r.variant, r.Trial, r.Idx)
        if totals.setdefault(key, r.TotalAttempts) != r.TotalAttempts:
            raise TableError(
                f"{path}: run {r.Idx} on {r.Trial!r} has rows with TotalAttempts {totals[key]} and "
                f"{r.TotalAttempts}; every row of a run must carry the same total"
            )
        counts[key] = counts.get(key, 0) + 1
    for key, n in counts.items():
        # an unsolved run may list an 11th placement (the published SSUP runs do); it is never counted
        expected = UNSOLVED_TOTAL if totals[key] == UNSOLVED_TOTAL else totals[key]
        if n > expected:
            raise TableError(
                f"{path}: run {key[2]} on {key[1]!r} has {n} rows but TotalAttempts {totals[key]} "
                f"allows at most {expected}"
            )
    return rows


def split_variants(path: str | Path, rows: list[ModelAttempt]) -> dict[str, list[ModelAttempt]]:
    """Rows by model variant: the ``variant`` column when present, else the file's name."""
    stem = Path(path).stem
    out: dict[str, list[ModelAttempt]] = {}
    for r in rows:
        out.setdefault(r.variant or stem, []).append(r)
    return out
