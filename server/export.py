"""Streamed exports: attempts, sessions and events as CSV, everything as JSON, and the data dictionary.

Every function yields text chunks while it reads rows in batches, so an export of any size runs in
constant memory; the HTTP routes and ``vtlab export`` share them.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable, Iterable, Iterator

from pydantic import BaseModel
from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload, sessionmaker

from server.models import AttemptRow, EventRow, SessionRow, TrialRow
from server.records import (
    FORMULA_STARTS,
    AttemptRecord,
    EventRecord,
    SessionRecord,
    attempt_record,
    dictionary,
    event_record,
    header,
    session_record,
)

BATCH = 500


def spreadsheet_safe(value: object) -> object:
    """A CSV cell a spreadsheet shows as text: a string it would run as a formula gets a leading ``'``.

    The characters that start a formula in Excel, LibreOffice or Google Sheets (=, +, -, @, tab, carriage
    return, and their full-width forms) and the quote itself (so the prefix can be undone unambiguously:
    strip one leading ``'``). Numbers are left alone; the JSON export is never changed.
    """
    if isinstance(value, str) and value.startswith(FORMULA_STARTS):
        return "'" + value
    return "" if value is None else value


def _csv_chunks(columns: list[str], rows: Iterable[list[object]]) -> Iterator[str]:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\r\n")  # RFC 4180, which spreadsheets expect
    writer.writerow(columns)
    n = 0
    for row in rows:
        writer.writerow([spreadsheet_safe(v) for v in row])
        n += 1
        if n % BATCH == 0:
            yield buf.getvalue()
            buf.seek(0)
            buf.truncate()
    yield buf.getvalue()


def _values(record: BaseModel) -> list[object]:
    return list(record.model_dump().values())


def attempt_records(db: Session) -> Iterator[AttemptRecord]:
    q = (
        select(AttemptRow, TrialRow, SessionRow)
        .join(TrialRow, AttemptRow.trial_id == TrialRow.id)
        .join(SessionRow, AttemptRow.session_id == SessionRow.id)
        .order_by(SessionRow.id, TrialRow.index, AttemptRow.attempt_num)
        .execution_options(yield_per=BATCH)
    )
    for a, t, s in db.execute(q):
        yield attempt_record(a, t, s)


def session_records(db: Session) -> Iterator[SessionRecord]:
    counts = dict(db.execute(select(AttemptRow.session_id, func.count()).group_by(AttemptRow.session_id)).all())
    q = select(SessionRow).order_by(SessionRow.id).options(selectinload(SessionRow.trials))
    for s in db.scalars(q.execution_options(yield_per=BATCH)):
        yield session_record(s, counts.get(s.id, 0))


def event_records(db: Session) -> Iterator[EventRecord]:
    q = (
        select(EventRow, SessionRow.public_id)
        .join(SessionRow, EventRow.session_id == SessionRow.id)
        .order_by(EventRow.id)
        .execution_options(yield_per=BATCH)
    )
    for e, public_id in db.execute(q):
        yield event_record(e, public_id)


_READERS: dict[str, tuple[type[BaseModel], Callable[[Session], Iterator[BaseModel]]]] = {"attempts": (AttemptRecord, attempt_records), "sessions": (SessionRecord, session_records),
            "events": (EventRecord, event_records)}


def stream_csv(factory: sessionmaker[Session], table: str) -> Iterator[str]:
    """CSV of one table (attempts, sessions or events), read in one consistent transaction."""
    model, reader = _READERS[table]
    with factory() as db, db.begin():
        yield from _csv_chunks(header(model), (_values(r) for r in reader(db)))


def stream_json(factory: sessionmaker[Session]) -> Iterator[str]:
    """``{"dictionary": [...], "sessions": [...], "attempts": [...], "events": [...]}``, streamed."""
    with factory() as db, db.begin():
        yield '{"dictionary": ' + json.dumps(dictionary(), ensure_ascii=False)
        for table in ("sessions", "attempts", "events"):
            yield f', "{table}": ['
            first = True
            for record in _READERS[table][1](db):
                yield ("" if first else ",\n") + record.model_dump_json()
                first = False
            yield "]"
        yield "}\n"


def dictionary_csv() -> Iterator[str]:
    cols = ["table", "column", "type", "description"]
    yield from _csv_chunks(cols, ([r[c] for c in cols] for r in dictionary()))
