"""Property-based API tests: schemathesis generates requests from /openapi.json.

Every documented operation of the limited server (API keys on, so the auth checks have
something to check; the default timeout, so that a slow picture on a loaded machine is
not a 504) is called with generated valid and invalid inputs; each answer
must be documented (status, media type, schema), never a 5xx, and invalid input must
be refused. Data that fits the schema may still be refused with 400 or 422: a string
is not necessarily a G-code program, an object not necessarily a machine, and no JSON
Schema can say so; those statuses are the documented answers for such input.
"""

from __future__ import annotations

import hypothesis
import schemathesis
from schemathesis.config import SchemathesisConfig

from tests.service.conftest import Server, auth

#: Generated requests per operation (fifteen operations).
EXAMPLES = 50

CONFIG = SchemathesisConfig.from_dict(
    {
        "checks": {
            "positive_data_acceptance": {"expected-statuses": ["2xx", "400", "404", "422"]},
        },
    }
)


def _schema(server: Server) -> schemathesis.BaseSchema:
    return schemathesis.openapi.from_url(f"{server.url}/openapi.json", config=CONFIG)


def test_api_conforms_to_its_openapi_document(limited: Server) -> None:
    schema = _schema(limited)
    assert len(list(schema.get_all_operations())) == 15  # every route of the API
    failures: list[str] = []

    for result in schema.get_all_operations():
        operation = result.ok()

        @hypothesis.settings(
            max_examples=EXAMPLES,
            deadline=None,
            derandomize=True,
            database=None,
            suppress_health_check=list(hypothesis.HealthCheck),
        )
        @hypothesis.given(case=operation.as_strategy())
        def check(case: schemathesis.Case) -> None:
            case.call_and_validate(headers=auth())

        try:
            check()
        except Exception as exc:  # collect every operation's failure, then report
            failures.append(f"{operation.label}: {exc}")
    assert not failures, "\n\n".join(failures)
