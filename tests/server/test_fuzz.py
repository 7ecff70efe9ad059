"""Property-based fuzzing of the OpenAPI schema (schemathesis): no input produces a server error.

Path tokens are swapped for a real session's token half of the time so that request bodies reach the
services instead of stopping at "unknown session".
"""

from __future__ import annotations

import random

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error

from tests.server.conftest import Participant, auth


@pytest.fixture
def live_token(client) -> str:
    p = Participant.start(client, params={"PROLIFIC_PID": "fuzz"})
    p.begin()
    return p.token


def test_no_input_causes_a_server_error(client, live_token: str) -> None:
    # driven by hand rather than through schemathesis' pytest plugin, so the same test runs on both databases
    schema = schemathesis.openapi.from_asgi("/openapi.json", client.app)
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 15
    for operation in operations:

        @given(case=operation.as_strategy())
        @settings(max_examples=30, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))
        def fuzz(case) -> None:
            if "token" in (case.path_parameters or {}) and random.Random(repr(case.body)).random() < 0.5:
                case.path_parameters["token"] = live_token
            headers = auth() if case.path.startswith("/api/admin") else None
            response = case.call(headers=headers)
            assert response.status_code < 500, (
                f"{case.method} {case.formatted_path}: {response.status_code} {response.text[:300]}")
            case.validate_response(response, checks=[not_a_server_error])
            content_type = "".join(response.headers.get("content-type", []))
            if response.status_code >= 400 and content_type.startswith("application/json"):
                body = response.json()
                assert set(body) == {"error"} and {"code", "message", "detail"} <= set(body["error"])

        fuzz()
