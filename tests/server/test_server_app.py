"""Every route of the service and every error it answers, through FastAPI's TestClient."""

from __future__ import annotations

import warnings

import pytest

from packseq.catalogue import CATALOGUE
from packseq.errors import NotFittedError, PackseqError, StudyError
from packseq.server import Settings, create_app
from packseq.server.errors import (
    ERROR_CODES,
    NotInSession,
    SessionLimitError,
    SessionNotFound,
    error_class,
    status_and_code,
)
from packseq.study.errors import AlreadyAnsweredError
from tests.fixtures.server_support import OBJECTS, make_model

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

TOKEN = "s3cret-token"


@pytest.fixture(scope="module")
def model():
    return make_model()


@pytest.fixture(scope="module")
def client(model):
    with TestClient(create_app(model, settings=Settings(max_objects=50))) as c:
        yield c


@pytest.fixture(scope="module")
def authed(model):
    with TestClient(create_app(model, settings=Settings(token=TOKEN))) as c:
        yield c


def error_of(response, status: int, code: str) -> dict:
    assert response.status_code == status, response.text
    body = response.json()
    assert set(body) == {"error"}
    assert body["error"]["code"] == code
    assert isinstance(body["error"]["message"], str) and body["error"]["message"]
    return body["error"]


# --- health, model, objects ----------------------------------------------------------------------------


def test_healthz(client) -> None:
    response = client.get("/healthz")
    assert response.status_code == 200
    assert response.json()["status"] == "ok"
    assert response.headers["content-type"] == "application/json"


def test_model_describes_what_is_served(client, model) -> None:
    body = client.get("/v1/model").json()
    assert body["vocabulary"] == list(model.vocabulary)
    assert body["provenance"]["source"] == "tests"
    assert body["methods"][:4] == ["beam", "greedy", "random", "sample"]
    assert set(model.families) <= set(body["methods"])
    expected = {
        "method": model.default_method,
        "beam_width": 5,
        "max_length": 3,
        "seed": None,
        "sample": False,
        "temperature": None,
    }
    assert body["defaults"] == expected
    assert model.default_method == "attributes"  # the fixture's model has the attribute family
    assert body["limits"]["max_objects"] == 50
    assert body["auth"] is False


def test_objects_lists_the_catalogue(client, model) -> None:
    body = client.get("/v1/objects").json()
    assert body["count"] == len(body["data"]) == len(CATALOGUE)
    by_key = {o["key"]: o for o in body["data"]}
    assert by_key["005 tomato soup can"]["aliases"] == ["tomato coup can"]
    assert by_key["003 cracker box"]["in_model"] is True
    assert by_key["005 tomato soup can"]["in_model"] is ("005 tomato soup can" in model.vocabulary)


def test_openapi_lists_every_route(client) -> None:
    paths = client.get("/openapi.json").json()["paths"]
    expected = {
        "/healthz": {"get"},
        "/v1/model": {"get"},
        "/v1/objects": {"get"},
        "/v1/predict": {"post"},
        "/v1/plan": {"post"},
        "/v1/sessions": {"post"},
        "/v1/sessions/{session_id}/placed": {"post"},
        "/v1/sessions/{session_id}": {"get", "delete"},
    }
    for path, methods in expected.items():
        assert methods <= set(paths[path]), path


# --- auth ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("method", "path"),
    [("get", "/v1/model"), ("get", "/v1/objects"), ("post", "/v1/predict"), ("get", "/v1/sessions/x")],
)
def test_token_is_required(authed, method, path) -> None:
    response = authed.request(method, path, json={"objects": OBJECTS})
    err = error_of(response, 401, "unauthorized")
    assert "missing bearer token" in err["message"]
    assert response.headers["www-authenticate"] == "Bearer"
    wrong = authed.request(method, path, json={"objects": OBJECTS}, headers={"Authorization": "Bearer nope"})
    assert "wrong bearer token" in error_of(wrong, 401, "unauthorized")["message"]
    basic = authed.request(method, path, json={"objects": OBJECTS}, headers={"Authorization": "Basic abc"})
    error_of(basic, 401, "unauthorized")


def test_token_lets_requests_in_and_healthz_stays_open(authed) -> None:
    assert authed.get("/healthz").status_code == 200
    ok = authed.get("/v1/model", headers={"Authorization": f"Bearer {TOKEN}"})
    assert ok.status_code == 200
    assert ok.json()["auth"] is True


def test_openapi_declares_bearer_auth(authed) -> None:
    schema = authed.get("/openapi.json").json()
    assert schema["components"]["securitySchemes"]["HTTPBearer"]["scheme"] == "bearer"


# --- request errors --------------------------------------------------------------------------------------


def test_malformed_json(client) -> None:
    response = client.post("/v1/predict", content=b'{"objects": [', headers={"content-type": "application/json"})
    assert "not valid JSON" in error_of(response, 400, "malformed_json")["message"]


@pytest.mark.parametrize("body", [b"[" * 50_000 + b"]" * 50_000, b'{"objects": ["\xff\xfe"]}'])
def test_unparseable_bodies(client, body) -> None:
    response = client.post("/v1/plan", content=body, headers={"content-type": "application/json"})
    error_of(response, 400, "malformed_json")


def test_body_must_say_it_is_json(client) -> None:
    response = client.post("/v1/predict", content=b'{"objects": ["003"]}', headers={"content-type": "text/plain"})
    assert "application/json" in error_of(response, 415, "unsupported_media_type")["message"]


def test_oversized_body(client) -> None:
    response = client.post("/v1/predict", json={"objects": ["x" * 50] * 10_000})
    error_of(response, 413, "body_too_large")


def test_oversized_chunked_body(client) -> None:
    def chunks():
        yield b'{"objects": ['
        for _ in range(10_000):
            yield b'"' + b"x" * 50 + b'",'
        yield b'"003"]}'

    response = client.post("/v1/predict", content=chunks(), headers={"content-type": "application/json"})
    error_of(response, 413, "body_too_large")


def test_chunked_body_within_limit_is_read(client) -> None:
    def chunks():
        yield b'{"objects": '
        yield b'["003", "banana"], "max_length": null}'

    response = client.post("/v1/predict", content=chunks(), headers={"content-type": "application/json"})
    assert response.status_code == 200, response.text


@pytest.mark.parametrize(
    ("body", "loc", "kind"),
    [
        ({}, "body.objects", "missing"),
        ({"objects": []}, "body.objects", "too_short"),
        ({"objects": "cracker box"}, "body.objects", "list_type"),
        ({"objects": [3]}, "body.objects[0]", "string_type"),
        ({"objects": [""]}, "body.objects[0]", "string_too_short"),
        ({"objects": ["x" * 101]}, "body.objects[0]", "string_too_long"),
        ({"objects": OBJECTS, "beam_width": 0}, "body.beam_width", "greater_than_equal"),
        ({"objects": OBJECTS, "beam_width": "5"}, "body.beam_width", "int_type"),
        ({"objects": OBJECTS, "beam_width": True}, "body.beam_width", "int_type"),
        ({"objects": OBJECTS, "beam_width": 2.5}, "body.beam_width", "int_type"),
        ({"objects": OBJECTS, "max_length": -1}, "body.max_length", "greater_than_equal"),
        ({"objects": OBJECTS, "seed": -1}, "body.seed", "greater_than_equal"),
        ({"objects": OBJECTS, "temperature": 0}, "body.temperature", "greater_than"),
        ({"objects": OBJECTS, "beamwidth": 3}, "body.beamwidth", "extra_forbidden"),
    ],
)
def test_validation_errors_name_the_field(client, body, loc, kind) -> None:
    err = error_of(client.post("/v1/predict", json=body), 422, "validation_error")
    assert {"loc": loc, "type": kind} in [{"loc": f["loc"], "type": f["type"]} for f in err["fields"]]
    assert loc in err["message"]


def test_body_that_is_not_an_object(client) -> None:
    err = error_of(client.post("/v1/predict", json=["003"]), 422, "validation_error")
    assert err["fields"][0]["loc"] == "body"


def test_unknown_route_and_method(client) -> None:
    assert "GET /v2/predict" in error_of(client.get("/v2/predict"), 404, "not_found")["message"]
    error_of(client.delete("/v1/predict"), 405, "method_not_allowed")
    response = client.put("/v1/sessions/abc")
    error_of(response, 405, "method_not_allowed")
    assert response.headers["allow"] == "DELETE, GET"  # both routes on the path, not only the first


def test_a_bug_is_a_json_500_and_the_server_keeps_serving(model) -> None:
    app = create_app(model)

    def broken(*args, **kwargs):
        raise RuntimeError("boom")

    app.state.service.planner = broken
    with TestClient(app, raise_server_exceptions=False) as c:
        err = error_of(c.post("/v1/plan", json={"objects": OBJECTS}), 500, "internal_error")
        assert "RuntimeError" in err["message"] and "boom" not in err["message"]
        assert c.get("/healthz").status_code == 200


# --- error mapping ---------------------------------------------------------------------------------------


def test_status_and_code_come_from_the_one_table_nearest_class_first() -> None:
    class Custom(AlreadyAnsweredError):
        pass

    class Bare(PackseqError):
        pass

    class Proud(PackseqError):
        status = 500  # a class attribute is not how a status is chosen: only the table decides

    assert status_and_code(Custom("x")) == (409, "already_answered")
    assert status_and_code(StudyError("x")) == (400, "study_error")
    assert status_and_code(Bare("x")) == (400, "bare")
    assert status_and_code(Proud("x")) == (400, "proud")
    assert status_and_code(NotInSession("x")) == (422, "not_in_session")
    assert status_and_code(NotFittedError("x")) == (422, "model_error")


def test_domain_errors_carry_no_http_status() -> None:
    from packseq.server.errors import ServerBusy, SessionConflict, SessionStoreUnavailable

    for row in ERROR_CODES:
        # a client's fault is a 4xx; only an unreachable or racing shared session store and a worker at its
        # connection limit are a (retryable) 503
        expected_503 = row.cls in (SessionStoreUnavailable, SessionConflict, ServerBusy)
        assert (row.status == 503) if expected_503 else (400 <= row.status < 500), row
        for klass in row.cls.__mro__:
            assert "status" not in vars(klass) and "code" not in vars(klass), klass


def test_every_code_maps_back_to_the_class_that_produces_it() -> None:
    for row in ERROR_CODES:
        if row.code == "bad_request":
            assert error_class(row.code) is None
            continue
        klass = error_class(row.code)
        # a code shared by several rows (``unsupported_media_type``) stands for the first of them
        assert klass is next(r.cls for r in ERROR_CODES if r.code == row.code), row
        # the class the client raises answers with the same code again
        if klass is SessionNotFound:
            exc: PackseqError = SessionNotFound("x", session_id="s")
        elif klass is SessionLimitError:
            exc = SessionLimitError("x", limit=1)
        else:
            exc = klass("x")
        assert status_and_code(exc)[1] == row.code


def test_settings_validate_and_travel_through_the_environment(tmp_path) -> None:
    settings = Settings(token="t", workers=2, session_db=tmp_path / "s.sqlite", max_objects=7, session_idle_s=1.5)
    assert Settings.from_env(settings.to_env()) == settings
    assert Settings.from_env({}) == Settings()
    with pytest.raises(PackseqError, match="needs session_db"):
        Settings(workers=2)
    with pytest.raises(PackseqError, match="port must be between 1 and 65535, got 0"):
        Settings(port=0)
    with pytest.raises(PackseqError, match="PACKSEQ_MAX_OBJECTS='many' is not a valid int"):
        Settings.from_env({"PACKSEQ_MAX_OBJECTS": "many"})
    assert Settings(host="127.0.0.2").loopback and Settings(host="::1").loopback
    assert Settings(host="localhost").loopback
    assert not Settings(host="0.0.0.0").loopback and not Settings(host="192.0.2.1").loopback


def test_apps_share_no_state(model) -> None:
    a = create_app(model, settings=Settings(max_objects=3))
    b = create_app(model)
    assert a is not b
    assert a.state.service is not b.state.service
    assert a.state.service.store is not b.state.service.store


# --- predict and plan ------------------------------------------------------------------------------------


def test_predict_matches_the_planner(client, model) -> None:
    from packseq.planning.planner import Planner

    response = client.post("/v1/predict", json={"objects": OBJECTS})
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["sequence"] == Planner(model).predict(OBJECTS)
    assert 1 <= len(body["sequence"]) <= 3
    assert body["elapsed_ms"] >= 0


def test_predict_options_reach_the_planner(client, model) -> None:
    from packseq.planning.planner import Planner

    for options in (
        {"method": "greedy", "max_length": None},
        {"method": "random", "seed": 3},
        {"method": "sample", "seed": 11, "temperature": 0.5, "max_length": 2},
        {"method": "beam", "beam_width": 1, "max_length": 5},
    ):
        body = client.post("/v1/predict", json={"objects": OBJECTS, **options}).json()
        assert body["sequence"] == Planner(model, **options).predict(OBJECTS), options


def test_plan_orders_every_object(client, model) -> None:
    from packseq.planning.planner import Planner

    objects = [*OBJECTS, "banana", "tomato soup can"]  # a copy, and an object the model never saw
    body = client.post("/v1/plan", json={"objects": objects, "method": "beam"}).json()
    expected = Planner(model, method="beam").plan(objects)
    assert body["plan"] == expected.plan
    assert body["chunks"] == expected.chunks
    assert body["unreachable"] == expected.unreachable == ["005 tomato soup can"]
    assert sorted(body["plan"]) == sorted(model.resolve(o) for o in objects)
    # the default method (attributes) places the unseen object by what it is, so nothing is unreachable
    body = client.post("/v1/plan", json={"objects": objects}).json()
    expected = Planner(model).plan(objects)
    assert body["plan"] == expected.plan and body["unreachable"] == expected.unreachable == []
    assert sorted(body["plan"]) == sorted(model.resolve(o) for o in objects)
    assert [o for c in body["chunks"] for o in c] == body["plan"]
    assert all(len(c) <= 3 for c in body["chunks"])


def test_max_length_zero_means_no_limit_as_on_the_command_line(client) -> None:
    objects = [*OBJECTS, "banana", "tomato soup can"]
    for route in ("/v1/predict", "/v1/plan"):
        zero = client.post(route, json={"objects": objects, "method": "beam", "max_length": 0})
        assert zero.status_code == 200, zero.text
        none = client.post(route, json={"objects": objects, "method": "beam", "max_length": None}).json()
        three = client.post(route, json={"objects": objects, "method": "beam", "max_length": 3}).json()
        key = "sequence" if route == "/v1/predict" else "chunks"
        assert zero.json()[key] == none[key] != three[key]
    session = client.post("/v1/sessions", json={"objects": objects, "method": "beam", "max_length": 0})
    assert session.status_code == 201, session.text
    assert session.json()["options"]["max_length"] is None


@pytest.mark.parametrize("method", ["position", "precedence"])
def test_family_methods(client, method) -> None:
    body = client.post("/v1/plan", json={"objects": OBJECTS, "method": method, "max_length": 4}).json()
    assert len(body["plan"]) == len(OBJECTS)
    assert [len(c) for c in body["chunks"]] == [4, 2]


def test_unknown_object_has_suggestions(client) -> None:
    for route in ("/v1/predict", "/v1/plan", "/v1/sessions"):
        err = error_of(client.post(route, json={"objects": ["banana", "crackr box"]}), 422, "unknown_object")
        assert err["name"] == "crackr box"
        assert err["suggestions"][0] == "003 cracker box"
        assert err["field"] == "objects[1]"
        assert "crackr box" in err["message"]


def test_too_many_objects(client) -> None:
    err = error_of(client.post("/v1/plan", json={"objects": ["banana"] * 51}), 422, "too_many_objects")
    assert "51 objects" in err["message"] and "at most 50" in err["message"]
    assert client.post("/v1/plan", json={"objects": ["banana"] * 50}).status_code == 200


def test_default_object_limit_is_200(model) -> None:
    with TestClient(create_app(model)) as c:
        assert c.get("/v1/model").json()["limits"]["max_objects"] == 200
        error_of(c.post("/v1/predict", json={"objects": ["banana"] * 201}), 422, "too_many_objects")
        assert c.post("/v1/predict", json={"objects": ["banana"] * 200}).status_code == 200


def test_unknown_method(client) -> None:
    err = error_of(client.post("/v1/predict", json={"objects": OBJECTS, "method": "telepathy"}), 422, "invalid_input")
    assert "unknown method 'telepathy'" in err["message"] and "beam" in err["message"]


def test_heavy_requests_are_served(client) -> None:
    body = client.post("/v1/plan", json={"objects": ["banana", "mug"] * 25, "beam_width": 32, "max_length": None})
    assert body.status_code == 200
    assert len(body.json()["plan"]) == 50


def test_answer_cache_only_serves_fixed_answers(model) -> None:
    with TestClient(create_app(model)) as c:
        first = c.post("/v1/plan", json={"objects": OBJECTS}).json()
        again = c.post("/v1/plan", json={"objects": OBJECTS}).json()
        assert again["plan"] == first["plan"] and again["chunks"] == first["chunks"]
        # the same objects in another order are planned afresh, and match the planner on that order
        from packseq.planning.planner import Planner

        reordered = list(reversed(OBJECTS))
        assert c.post("/v1/plan", json={"objects": reordered}).json()["plan"] == Planner(model).plan(reordered).plan
        # seedless random answers are never cached: eight 24-object shuffles are not all the same
        many = ["cracker box", "banana", "mug", "sugar box"] * 6
        plans = {tuple(c.post("/v1/plan", json={"objects": many, "method": "random"}).json()["plan"]) for _ in range(8)}
        assert len(plans) > 1
        seeded = {tuple(c.post("/v1/plan", json={"objects": many, "method": "random", "seed": 4}).json()["plan"])}
        seeded |= {tuple(c.post("/v1/plan", json={"objects": many, "method": "random", "seed": 4}).json()["plan"])}
        assert len(seeded) == 1
