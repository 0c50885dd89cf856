"""Planning sessions over HTTP: episodes, stack detection, errors, expiry, the bound, many at once."""

from __future__ import annotations

import asyncio
import time
import warnings

import httpx
import pytest

from packseq.planning.planner import Planner
from packseq.server import Settings, create_app
from tests.fixtures.server_support import OBJECTS, make_model

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient


@pytest.fixture(scope="module")
def model():
    return make_model()


@pytest.fixture(scope="module")
def client(model):
    with TestClient(create_app(model)) as c:
        yield c


def error_of(response, status: int, code: str) -> dict:
    assert response.status_code == status, response.text
    err = response.json()["error"]
    assert err["code"] == code
    return err


def run_episode(client, objects, heights, **options) -> list[dict]:
    """Start a session, always place ``next[0]`` at the next height; returns every response body."""
    created = client.post("/v1/sessions", json={"objects": objects, **options})
    assert created.status_code == 201, created.text
    body = created.json()
    bodies = [body]
    session_id = body["id"]
    for height in heights:
        if body.get("done"):
            break
        response = client.post(f"/v1/sessions/{session_id}/placed", json={"object": body["next"][0], "height": height})
        assert response.status_code == 200, response.text
        body = response.json()
        bodies.append(body)
    return bodies


def test_one_episode_follows_the_planner(client, model) -> None:
    heights = [0.1, 0.3, 0.9, 0.2, 0.5, 0.95]
    bodies = run_episode(client, OBJECTS, heights)
    # the same episode, driven directly through the planner
    session = Planner(model).start(OBJECTS)
    assert bodies[0]["next"] == session.next
    assert sorted(bodies[0]["remaining"]) == sorted(model.resolve(o) for o in OBJECTS)
    for body, height in zip(bodies[1:], heights, strict=True):
        chunks = len(session.chunks)
        session.placed(session.next[0], height)
        assert body["next"] == session.next
        assert body["remaining"] == session.remaining
        assert body["done"] == session.done
        assert body["replanned"] == (len(session.chunks) > chunks)
    assert bodies[-1]["done"] is True
    assert bodies[-1]["next"] == [] and bodies[-1]["remaining"] == []


def test_stack_detection_replans(client) -> None:
    created = client.post("/v1/sessions", json={"objects": OBJECTS, "max_length": 3}).json()
    assert len(created["next"]) == 3
    low = client.post(f"/v1/sessions/{created['id']}/placed", json={"object": created["next"][0], "height": 0.1})
    assert low.json()["next"] == created["next"][1:]
    assert low.json()["replanned"] is False
    top = client.post(f"/v1/sessions/{created['id']}/placed", json={"object": low.json()["next"][0], "height": 0.85})
    assert top.json()["replanned"] is True


def test_stack_height_option_and_unknown_height(client) -> None:
    created = client.post("/v1/sessions", json={"objects": OBJECTS, "stack_height": 2.0}).json()
    assert created["options"]["stack_height"] == 2.0
    high = client.post(f"/v1/sessions/{created['id']}/placed", json={"object": created["next"][0], "height": 0.95})
    assert high.json()["replanned"] is False
    unknown = client.post(f"/v1/sessions/{created['id']}/placed", json={"object": high.json()["next"][0]})
    assert unknown.status_code == 200
    state = client.get(f"/v1/sessions/{created['id']}").json()
    assert [p["height"] for p in state["placed"]] == [0.95, None]


def test_placing_something_other_than_next_is_allowed(client) -> None:
    created = client.post("/v1/sessions", json={"objects": OBJECTS}).json()
    other = next(o for o in created["remaining"] if o not in created["next"])
    response = client.post(f"/v1/sessions/{created['id']}/placed", json={"object": other, "height": 0.2})
    assert response.status_code == 200
    assert other not in response.json()["remaining"]


def test_get_and_delete(client) -> None:
    created = client.post("/v1/sessions", json={"objects": OBJECTS, "method": "greedy"}).json()
    sid = created["id"]
    client.post(f"/v1/sessions/{sid}/placed", json={"object": "cracker box", "height": 0.3})
    state = client.get(f"/v1/sessions/{sid}")
    assert state.status_code == 200
    body = state.json()
    assert body["id"] == sid
    assert body["placed"] == [{"object": "003 cracker box", "height": 0.3, "position": None, "quaternion": None}]
    assert body["options"]["method"] == "greedy"
    assert isinstance(body["options"]["seed"], int)
    assert len(body["remaining"]) == len(OBJECTS) - 1
    assert body["chunks"][0] == created["next"]
    assert client.delete(f"/v1/sessions/{sid}").status_code == 204
    assert "unknown session" in error_of(client.get(f"/v1/sessions/{sid}"), 404, "session_not_found")["message"]
    error_of(client.delete(f"/v1/sessions/{sid}"), 404, "session_not_found")
    error_of(client.post(f"/v1/sessions/{sid}/placed", json={"object": "mug", "height": 0.1}), 404, "session_not_found")


def test_placement_errors(client) -> None:
    created = client.post("/v1/sessions", json={"objects": ["banana", "mug"]}).json()
    url = f"/v1/sessions/{created['id']}/placed"
    err = error_of(client.post(url, json={"object": "golf ball", "height": 0.1}), 422, "not_in_session")
    assert "058 golf ball" in err["message"] and "011 banana" in err["message"]
    err = error_of(client.post(url, json={"object": "banan", "height": 0.1}), 422, "unknown_object")
    assert err["suggestions"][0] == "011 banana"
    for bad in ({"object": "banana", "height": "high"}, {"object": "banana", "height": 9}, {"height": 0.1}):
        error_of(client.post(url, json=bad), 422, "validation_error")
    # the bad requests changed nothing
    assert client.get(f"/v1/sessions/{created['id']}").json()["placed"] == []
    client.post(url, json={"object": "banana", "height": 0.1})
    done = client.post(url, json={"object": "mug", "height": 0.1}).json()
    assert done["done"] is True
    err = error_of(client.post(url, json={"object": "mug", "height": 0.1}), 422, "not_in_session")
    assert "session is done" in err["message"]


def test_session_create_validation(client) -> None:
    error_of(client.post("/v1/sessions", json={"objects": []}), 422, "validation_error")
    error_of(client.post("/v1/sessions", json={"objects": OBJECTS, "max_length": -1}), 422, "validation_error")
    error_of(client.post("/v1/sessions", json={"objects": OBJECTS, "method": "nope"}), 422, "invalid_input")
    long_id = "x" * 65
    error_of(client.get(f"/v1/sessions/{long_id}"), 422, "validation_error")


def test_expired_session_is_a_404_that_says_so(model) -> None:
    with TestClient(create_app(model, settings=Settings(session_idle_s=0.2))) as c:
        sid = c.post("/v1/sessions", json={"objects": OBJECTS}).json()["id"]
        time.sleep(0.1)
        assert c.get(f"/v1/sessions/{sid}").status_code == 200  # a request resets the idle time
        time.sleep(0.3)
        err = error_of(c.get(f"/v1/sessions/{sid}"), 404, "session_not_found")
        assert "expired" in err["message"] and "0.2 s" in err["message"]
        error_of(c.post(f"/v1/sessions/{sid}/placed", json={"object": "mug", "height": 0}), 404, "session_not_found")


def test_session_bound_holds_over_http(model) -> None:
    with TestClient(create_app(model, settings=Settings(max_sessions=4))) as c:
        ids = [c.post("/v1/sessions", json={"objects": OBJECTS}).json()["id"] for _ in range(4)]
        err = error_of(c.post("/v1/sessions", json={"objects": OBJECTS}), 429, "too_many_sessions")
        assert "limit 4" in err["message"]
        for sid in ids:  # nobody was evicted
            assert c.get(f"/v1/sessions/{sid}").status_code == 200
        c.delete(f"/v1/sessions/{ids[0]}")
        assert c.post("/v1/sessions", json={"objects": OBJECTS}).status_code == 201
        error_of(c.post("/v1/sessions", json={"objects": OBJECTS}), 429, "too_many_sessions")
        assert c.get("/healthz").status_code == 200


def test_many_concurrent_sessions(model) -> None:
    """200 episodes interleaved on one event loop: each ends exactly as the planner alone would end it."""
    app = create_app(model, settings=Settings(max_sessions=200, max_sessions_per_client=200))  # all from one client
    heights = [0.1, 0.5, 0.9, 0.3, 0.85, 0.2, 0.6]
    objects = [*OBJECTS, "golf ball"]

    async def episode(http: httpx.AsyncClient, k: int) -> tuple[list[list[str]], list[str]]:
        r = await http.post("/v1/sessions", json={"objects": objects, "method": "sample", "seed": k})
        assert r.status_code == 201, r.text
        body = r.json()
        sid = body["id"]
        nexts, order = [body["next"]], []
        while not body.get("done"):
            obj = body["next"][0]
            height = heights[len(order) % len(heights)]
            order.append(obj)
            await asyncio.sleep(0)  # let the other episodes interleave
            r = await http.post(f"/v1/sessions/{sid}/placed", json={"object": obj, "height": height})
            assert r.status_code == 200, r.text
            body = r.json()
            nexts.append(body["next"])
        return nexts, order

    async def main() -> list[tuple[list[list[str]], list[str]]]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://test") as http:
            return await asyncio.gather(*(episode(http, k) for k in range(200)))

    results = asyncio.run(main())
    assert len(app.state.service.store) == 200
    for k, (nexts, order) in enumerate(results):
        session = Planner(model, method="sample", seed=k).start(objects)
        expected = [session.next]
        for i, obj in enumerate(order):
            session.placed(obj, heights[i % len(heights)])
            expected.append(session.next)
        assert nexts == expected, k
        assert sorted(order) == sorted(model.resolve(o) for o in objects)


def test_first_remaining_maps_each_object_in_the_order_sent(client) -> None:
    """docs/unity.md relies on this to map canonical keys back to scene objects."""
    names = ["003", "Banana", "cracker box", "025_mug", "tooth brush"]
    body = client.post("/v1/sessions", json={"objects": names}).json()
    assert body["remaining"] == ["003 cracker box", "011 banana", "003 cracker box", "025 mug", "102 toothbrush"]
