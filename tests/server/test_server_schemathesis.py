"""Property-based requests generated from the service's own OpenAPI schema: never a 5xx, always the schema.

Positive and negative examples for every operation, a bounded number of each, against an app with and one
without a token, both serving a study (``--study``), so the study routes are generated too. Every default
check runs, among them ``status_code_conformance`` (each status answered is declared) and
``response_schema_conformance`` (each body, errors included, validates against its declared schema).
``positive_data_acceptance`` is left out on purpose: object names are resolved against the catalogue at
run time, so a random string that the schema allows is rightly refused with 422.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import positive_data_acceptance

from packseq.server import Settings, create_app
from tests.fixtures.study_support import make_dataset, make_model, make_study

TOKEN = "schemathesis-token"
MAX_EXAMPLES = 15


def _study_db() -> Path:
    """A small study for the apps to serve (module level: schemathesis builds its tests at import)."""
    root = Path(tempfile.mkdtemp(prefix="packseq-schemathesis-"))
    dataset = make_dataset(root / "Dataset")
    return make_study(root / "study.db", dataset, make_model(dataset, root / "model.json"), trials=4).path


STUDY = _study_db()

open_schema = schemathesis.openapi.from_asgi(
    "/openapi.json", create_app(settings=Settings(max_sessions=100, study_db=STUDY))
)
open_schema.config.generation.update(max_examples=MAX_EXAMPLES, deterministic=True)

authed_schema = schemathesis.openapi.from_asgi(
    "/openapi.json", create_app(settings=Settings(token=TOKEN, max_sessions=100, study_db=STUDY))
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


def test_every_error_status_has_the_error_body_and_study_routes_are_generated() -> None:
    schema = create_app(settings=Settings(token=TOKEN, study_db=STUDY)).openapi()
    assert "HTTPValidationError" not in schema["components"]["schemas"]
    paths = schema["paths"]
    assert {"/v1/studies/{study_id}/next", "/v1/trials/{trial_id}/answer", "/v1/trials/{trial_id}/release"} <= set(
        paths
    )
    for path, item in paths.items():
        for verb, operation in item.items():
            answers = operation["responses"]
            if operation.get("parameters") or "requestBody" in operation:
                assert "422" in answers, (verb, path)
            if path.startswith("/v1"):
                assert "401" in answers, (verb, path)
            for status, answer in answers.items():
                if status.startswith(("4", "5")):
                    ref = answer["content"]["application/json"]["schema"]["$ref"]
                    assert ref.endswith("/ErrorResponse"), (verb, path, status)
                else:
                    assert status in ("200", "201", "204"), (verb, path, status)
                    if status != "204":
                        assert "$ref" in answer["content"]["application/json"]["schema"], (verb, path)
