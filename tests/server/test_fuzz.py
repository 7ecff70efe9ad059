"""Property-based fuzzing of the OpenAPI schema (schemathesis + hypothesis): no input produces a server error,
and nothing stored is invalid (no NUL or control character, JSON that parses) on either database.

Schemathesis generates schema-shaped requests; each is then made hostile with some probability: any string
(body, path, query) may become NUL bytes, other control characters, lone surrogates, a formula or a very long
string; any number NaN, an infinity or a huge value; any object may gain a nested NaN; a body may carry invalid
UTF-8. The requests are sent as raw JSON (Python's encoder writes NaN and Infinity, which browsers never do but
an attacker may), so the server's own parsing is what is tested. Path tokens are swapped for a real session's
token half of the time so that request bodies reach the services instead of stopping at "unknown session".
"""

from __future__ import annotations

import csv
import io
import json
import random
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.core import NotSet

from tests.server.conftest import Participant, auth

CONTROL = "".join(chr(c) for c in (*range(0, 32), 127))
HOSTILE_TEXT = st.one_of(
    st.sampled_from(["\x00", "a\x00b", "\x00" * 40, "\x07\x08\x1b[31m", "\ud800", "x\udfffy", "\t", "\r\n",
                     '=HYPERLINK("http://evil.example/?leak="&B2,"Click")', "-1+1", "@SUM(A1)", " padded ",
                     "\u2028\u2029", "\ufeff"]),
    st.text(alphabet=st.characters(categories=["Cc", "Cs"]), min_size=1, max_size=12),
    st.builds(lambda c, n: c * n, st.sampled_from(["x", "\x00", "é", "\U0001f600"]), st.integers(300, 70_000)),
)
URL_TEXT = 1000  # characters per path or query value: the test client refuses URLs over 64 KiB before sending
HOSTILE_NUMBER = st.sampled_from([float("nan"), float("inf"), float("-inf"), 1e308, -1e308, 2**63, -(2**63) - 1,
                                  10**40, 5e-324])


INSERTED_KEYS = st.sampled_from(["PROLIFIC_PID", "workerId", "STUDY_ID", "assignmentId", "v", "\x00"])
HOSTILE_VALUE = st.one_of(HOSTILE_TEXT, HOSTILE_NUMBER, HOSTILE_NUMBER.map(lambda x: {"deep": [x]}))

Path = tuple[str | int, ...]


def _slots(value: Any, path: Path = ()) -> list[tuple[Path, bool]]:
    """Every place a hostile value can go: (path, whether it is a new key of an object)."""
    if isinstance(value, dict):
        out = [(path, True)]
        for k, v in value.items():
            out += _slots(v, (*path, k))
        return out
    if isinstance(value, list):
        return [s for i, v in enumerate(value) for s in _slots(v, (*path, i))]
    return [] if isinstance(value, bool) or value is None else [(path, False)]


def _put(value: Any, path: Path, new: Any, insert_key: str | None) -> Any:
    if not path:
        if insert_key is not None:
            return {**value, insert_key: new}
        return new
    head, rest = path[0], path[1:]
    if isinstance(value, dict):
        return {**value, head: _put(value[head], rest, new, insert_key)}
    return [(_put(v, rest, new, insert_key) if i == head else v) for i, v in enumerate(value)]


def hostile(value: Any, data: st.DataObject, rounds: int) -> Any:
    """``value`` with ``rounds`` of its leaves (or new keys of its objects) replaced by hostile values.

    One change at a time reaches the deep checks (the rest of the request stays valid); several at once
    test that the errors are reported together."""
    for _ in range(rounds):
        # deepest first (hypothesis favours small indices): nested objects such as params and event data
        slots = sorted((s for s in _slots(value) if s[0]), key=lambda s: (-len(s[0]), not s[1]))
        if not slots:
            return data.draw(HOSTILE_TEXT) if isinstance(value, str) else value
        path, insert = slots[data.draw(st.integers(0, len(slots) - 1))]
        key = data.draw(INSERTED_KEYS) if insert else None
        value = _put(value, path, data.draw(HOSTILE_VALUE if insert else _like(_get(value, path))), key)
    return value


def _get(value: Any, path: Path) -> Any:
    for p in path:
        value = value[p]
    return value


def _like(leaf: Any) -> st.SearchStrategy[Any]:
    return HOSTILE_TEXT if isinstance(leaf, str) else st.one_of(HOSTILE_NUMBER, HOSTILE_TEXT)


def raw_json(body: Any, data: st.DataObject) -> bytes:
    """The body as the bytes an attacker could send: NaN/Infinity literals, and sometimes invalid UTF-8."""
    raw = json.dumps(body, allow_nan=True).encode("ascii")  # lone surrogates become \\udxxx escapes
    if data.draw(st.integers(0, 9)) == 9 and len(raw) > 2:
        cut = data.draw(st.integers(1, len(raw) - 1))
        raw = raw[:cut] + data.draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\xc0\x80"])) + raw[cut:]
    return raw


def no_control(text: str) -> bool:
    return not any(c in CONTROL for c in text.replace("\r\n", "").replace("\n", "")) and not any(
        "\ud800" <= c <= "\udfff" for c in text)


def strict_json(text: str) -> Any:
    def refuse(name: str) -> Any:
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture
def live_token(client) -> str:
    p = Participant.start(client, params={"PROLIFIC_PID": "fuzz"})
    p.begin()
    return p.token


def test_no_input_causes_a_server_error_or_stores_garbage(client, live_token: str) -> None:
    # driven by hand rather than through schemathesis' pytest plugin, so the same test runs on both databases
    schema = schemathesis.openapi.from_asgi("/openapi.json", client.app)
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 15
    for operation in operations:

        @given(case=operation.as_strategy(), data=st.data())
        @settings(max_examples=40, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))
        def fuzz(case, data: st.DataObject) -> None:
            rounds = data.draw(st.sampled_from([1, 0, 3]))  # hostile changes: one, none (schema-shaped), several
            has_body = case.method.upper() in ("POST", "PUT", "PATCH") and not isinstance(case.body, NotSet)
            request = hostile({"path": dict(case.path_parameters or {}), "query": dict(case.query or {}),
                               "body": case.body if has_body else None}, data, rounds)
            path_params = request["path"] if isinstance(request["path"], dict) else {}
            if "token" in path_params and random.Random(repr(case.body)).random() < 0.5:
                path_params["token"] = live_token
            path = case.path.format(**{k: _quote(str(v)[:URL_TEXT]) for k, v in path_params.items()})
            query = request["query"] if isinstance(request["query"], dict) else {}
            if query:
                path += "?" + "&".join(f"{_quote(str(k))}={_quote(str(v)[:URL_TEXT])}" for k, v in query.items())
            headers = dict(auth()) if case.path.startswith("/api/admin") else {}
            kwargs: dict[str, Any] = {}
            if has_body:
                kwargs["content"] = raw_json(request["body"], data)
                headers["Content-Type"] = "application/json"
            response = client.request(case.method, path, headers=headers, **kwargs)
            assert response.status_code < 500, f"{case.method} {path}: {response.status_code} {response.text[:300]}"
            if response.status_code >= 400 and response.headers.get("content-type", "").startswith("application/json"):
                body = response.json()
                assert set(body) == {"error"} and {"code", "message", "detail"} <= set(body["error"])

        fuzz()
    # what was stored is valid on both databases: every exported cell free of control characters and of lone
    # surrogates, every JSON cell strict JSON
    for table in ("sessions", "attempts", "events"):
        r = client.get(f"/api/admin/export/{table}.csv", headers=auth())
        assert r.status_code == 200
        for row in csv.DictReader(io.StringIO(r.text)):
            for column, cell in row.items():
                assert no_control(cell), f"{table}.{column} stores a control character: {cell[:80]!r}"
                if column.endswith("_json"):
                    strict_json(cell)
    strict_json(client.get("/api/admin/export/data.json", headers=auth()).text)


def _quote(s: str) -> str:
    from urllib.parse import quote

    return quote(s.encode("utf-8", "surrogatepass"), safe="")
