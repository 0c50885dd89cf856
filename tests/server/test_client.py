"""``packseq.client.Client`` against the app: one method per route, 4xx answers raised as packseq errors."""

from __future__ import annotations

import warnings

import pytest

from packseq.client import Client, PlanResult, Prediction, ServiceError, SessionState
from packseq.errors import InputError, PackseqError, SessionError, UnknownObjectError
from packseq.planning.options import PlanOptions
from packseq.planning.planner import Planner
from packseq.server import Settings, create_app
from tests.fixtures.server_support import OBJECTS, ServerProcess, make_model

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

TOKEN = "client-token"


@pytest.fixture(scope="module")
def model():
    return make_model()


@pytest.fixture(scope="module")
def api(model):
    app = create_app(model, settings=Settings(token=TOKEN, max_objects=30, max_sessions=5))
    with TestClient(app, base_url="http://testserver") as http, Client(token=TOKEN, http=http) as client:
        yield client


def test_health_model_objects(api, model) -> None:
    assert api.health()["status"] == "ok"
    info = api.model()
    assert info["vocabulary"] == list(model.vocabulary)
    assert info["auth"] is True
    objects = api.objects()
    assert len(objects) == 24 and objects[0]["key"] == "002 masterchef can"


def test_predict_and_plan(api, model) -> None:
    prediction = api.predict(OBJECTS, method="greedy", max_length=None)
    assert isinstance(prediction, Prediction)
    assert prediction.sequence == Planner(model, method="greedy", max_length=None).predict(OBJECTS)
    plan = api.plan(OBJECTS, max_length=2)
    assert isinstance(plan, PlanResult)
    expected = Planner(model, max_length=2).plan(OBJECTS)
    assert (plan.plan, plan.chunks, plan.unreachable) == (expected.plan, expected.chunks, expected.unreachable)


def test_options_object_and_changes(api, model) -> None:
    options = PlanOptions(method="Beam-3", beam_width=2)
    expected = Planner(model, options, max_length=None).plan(OBJECTS)
    assert api.plan(OBJECTS, options, max_length=None).plan == expected.plan
    session = api.start_session(OBJECTS, options, stack_height=0.3, seed=1)
    assert session.options == {**options.to_dict(), "stack_height": 0.3, "seed": 1}
    api.delete_session(session.id)


def test_an_episode(api, model) -> None:
    session = api.start_session(OBJECTS, method="sample", seed=5)
    assert isinstance(session, SessionState)
    reference = Planner(model, method="sample", seed=5).start(OBJECTS)
    assert session.next == reference.next
    heights = iter([0.1, 0.9, 0.3, 0.2, 0.85, 0.4])
    while not session.done:
        obj = session.next[0]
        height = next(heights)
        session = api.placed(session.id, obj, height)
        reference.placed(obj, height)
        assert session.next == reference.next and session.remaining == reference.remaining
    state = api.get_session(session.id)
    assert state.done and len(state.placed) == len(OBJECTS)
    assert state.options["method"] == "sample"
    api.delete_session(session.id)
    with pytest.raises(SessionError, match="unknown session") as info:
        api.get_session(session.id)
    assert info.value.status == 404 and info.value.code == "session_not_found"


def test_errors_are_packseq_errors(api) -> None:
    with pytest.raises(UnknownObjectError) as info:
        api.predict(["banana", "bananna split"])
    assert info.value.status == 422
    assert info.value.name == "bananna split"
    assert "011 banana" in info.value.suggestions
    with pytest.raises(InputError, match="at most 30") as too_many:
        api.plan(["banana"] * 31)
    assert too_many.value.code == "too_many_objects"
    with pytest.raises(InputError, match=r"beam_width must be an integer in \[1, 64\], got 0"):
        api.predict(OBJECTS, beam_width=0)  # PlanOptions refuses it before anything is sent
    with pytest.raises(InputError, match="stack_height is an option of sessions"):
        api.plan(OBJECTS, stack_height=0.5)
    with pytest.raises(InputError, match="list of names"):
        api.predict("banana")  # type: ignore[arg-type]
    session = api.start_session(["banana"])
    with pytest.raises(InputError, match="not left in session") as not_in:
        api.placed(session.id, "mug", 0.1)
    assert not_in.value.code == "not_in_session"
    api.delete_session(session.id)


def test_session_limit_is_a_session_error(api) -> None:
    ids = []
    try:
        with pytest.raises(SessionError, match="too many open sessions") as info:
            for _ in range(10):
                ids.append(api.start_session(["banana"]).id)
        assert info.value.status == 429
        assert len(ids) == 5
    finally:
        for sid in ids:
            api.delete_session(sid)


def test_wrong_token(model) -> None:
    app = create_app(model, settings=Settings(token=TOKEN))
    with TestClient(app) as http, Client(token="nope", http=http) as client:
        with pytest.raises(ServiceError, match="wrong bearer token") as info:
            client.model()
        assert info.value.status == 401 and info.value.code == "unauthorized"
        assert client.health()["status"] == "ok"


def test_unreachable_server_is_a_service_error() -> None:
    from tests.fixtures.server_support import free_port

    with Client(f"http://127.0.0.1:{free_port()}", timeout=1.0) as client, pytest.raises(ServiceError) as info:
        client.health()
    assert isinstance(info.value, PackseqError)
    assert "ConnectError" in str(info.value)


def test_client_against_a_real_server() -> None:
    with ServerProcess("--token", TOKEN) as server, Client(server.url, token=TOKEN) as client:
        assert client.health()["status"] == "ok"
        session = client.start_session(["cracker box", "banana", "mug"])
        while not session.done:
            session = client.placed(session.id, session.next[0], 0.2)
        client.delete_session(session.id)
        assert client.plan(["mug", "banana"]).plan


def test_async_client_in_process(model) -> None:
    """AsyncClient over an ASGI transport: same answers and the same error classes as Client."""
    import asyncio

    import httpx

    from packseq.client import AsyncClient

    app = create_app(model, settings=Settings(token=TOKEN, max_objects=30))

    async def run() -> None:
        async with httpx.AsyncClient(transport=httpx.ASGITransport(app), base_url="http://test") as http:
            api = AsyncClient(token=TOKEN, http=http)
            assert (await api.health())["status"] == "ok"
            plan = await api.plan(OBJECTS, max_length=2)
            assert plan.plan == Planner(model, max_length=2).plan(OBJECTS).plan
            with pytest.raises(UnknownObjectError) as info:
                await api.predict(["bananna split"])
            assert info.value.status == 422  # type: ignore[attr-defined]
            session = await api.start_session(["banana", "mug"])
            state = await api.placed(session.id, "mug")
            assert state.placed == [("025 mug", None)] and state.options == session.options
            await api.delete_session(session.id)
            await api.close()  # does not close the httpx client it was given
            assert not http.is_closed

    asyncio.run(run())
