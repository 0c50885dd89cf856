"""Property-based requests generated from the service's own OpenAPI schema: never a 5xx, always the schema.

Positive and negative examples for every operation, a bounded number of each, against an app with and one
without a token. ``positive_data_acceptance`` is left out on purpose: object names are resolved against the
catalogue at run time, so a random string that the schema allows is rightly refused with 422.
"""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import positive_data_acceptance

from packseq.server import Settings, create_app

TOKEN = "schemathesis-token"
MAX_EXAMPLES = 15

open_schema = schemathesis.openapi.from_asgi("/openapi.json", create_app(settings=Settings(max_sessions=100)))
open_schema.config.generation.update(max_examples=MAX_EXAMPLES, deterministic=True)

authed_schema = schemathesis.openapi.from_asgi(
    "/openapi.json", create_app(settings=Settings(token=TOKEN, max_sessions=100))
)
authed_schema.config.generation.update(max_examples=MAX_EXAMPLES, deterministic=True)

_settings = settings(
    max_examples=MAX_EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True
)


@open_schema.parametrize()
@_settings
def test_open_server_conforms(case) -> None:
    case.call_and_validate(excluded_checks=[positive_data_acceptance])


@authed_schema.parametrize()
@_settings
def test_token_server_conforms(case) -> None:
    case.call_and_validate(headers={"Authorization": f"Bearer {TOKEN}"}, excluded_checks=[positive_data_acceptance])
