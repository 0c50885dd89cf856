"""A real ``packseq serve --workers 2 --sessions redis://...``: both worker processes share Redis's sessions."""

from __future__ import annotations

import threading

import httpx
import pytest

from packseq.modelfile import load_model
from packseq.planning.planner import Planner
from tests.fixtures.redis_support import RedisProcess
from tests.fixtures.server_support import OBJECTS, ServerProcess, write_model

pytest.importorskip("redis")
pytestmark = pytest.mark.slow

HEIGHTS = [0.05, 0.4, 0.85, 0.2, 0.6, 0.9]

# no keep-alive: every request opens a new connection, which the kernel may hand to either worker
_HTTP = httpx.Client(timeout=30.0, limits=httpx.Limits(max_keepalive_connections=0))


@pytest.fixture(scope="module")
def redis_server():
    server = RedisProcess().start()
    yield server
    server.close()


@pytest.fixture(scope="module")
def served(redis_server, tmp_path_factory):
    """One server of two workers on Redis, with the model file it serves."""
    model = write_model(tmp_path_factory.mktemp("redis-workers") / "model.json")
    with ServerProcess("--workers", "2", "--model", str(model), "--sessions", redis_server.url) as server:
        yield server, model


def _workers(server: ServerProcess, tries: int = 40) -> set[int]:
    return {_HTTP.get(server.url + "/healthz").json()["worker"] for _ in range(tries)}


def test_sessions_created_on_one_worker_continue_on_the_other(served, redis_server) -> None:
    import redis

    server, model_file = served
    episodes = {}
    for k in range(16):
        method = "sample" if k % 2 else "beam"
        r = _HTTP.post(server.url + "/v1/sessions", json={"objects": OBJECTS, "method": method, "seed": k})
        assert r.status_code == 201, r.text
        body = r.json()
        episodes[body["id"]] = {"method": method, "seed": k, "nexts": [body["next"]], "order": [], "body": body}
    keys = redis.Redis.from_url(redis_server.url).keys("packseq:session:*")
    assert {k.decode().rsplit(":", 1)[1] for k in keys} >= set(episodes)  # the records are in Redis
    seen: set[int] = set()
    while any(not e["body"]["done"] for e in episodes.values()):  # one placement per episode per round
        for sid, e in episodes.items():
            if e["body"]["done"]:
                continue
            height = HEIGHTS[len(e["order"]) % len(HEIGHTS)]
            obj = e["body"]["next"][0]
            r = _HTTP.post(f"{server.url}/v1/sessions/{sid}/placed", json={"object": obj, "height": height})
            assert r.status_code == 200, r.text
            e["order"].append(obj)
            e["body"] = r.json()
            e["nexts"].append(e["body"]["next"])
        seen |= _workers(server, 4)
    seen |= _workers(server)
    assert len(seen) == 2, "requests never reached the second worker"
    model = load_model(model_file)
    for sid, e in episodes.items():  # every worker replayed the same episode a single planner gives
        session = Planner(model, method=e["method"], seed=e["seed"]).start(OBJECTS)
        expected = [session.next]
        for i, obj in enumerate(e["order"]):
            session.placed(obj, HEIGHTS[i % len(HEIGHTS)])
            expected.append(session.next)
        assert e["nexts"] == expected, sid
        assert len(e["order"]) == len(OBJECTS)
        state = _HTTP.get(f"{server.url}/v1/sessions/{sid}").json()
        assert [p["object"] for p in state["placed"]] == e["order"]
        assert _HTTP.delete(f"{server.url}/v1/sessions/{sid}").status_code == 204
        assert _HTTP.get(f"{server.url}/v1/sessions/{sid}").status_code == 404


def test_concurrent_placements_on_both_workers_lose_nothing(served) -> None:
    server, _ = served
    objects = OBJECTS * 4  # 24 placements, four of each object
    created = _HTTP.post(server.url + "/v1/sessions", json={"objects": objects})
    assert created.status_code == 201, created.text
    sid = created.json()["id"]
    names = list(created.json()["remaining"])
    statuses: list[int] = []

    def place(share: list[str]) -> None:
        with httpx.Client(timeout=30.0, limits=httpx.Limits(max_keepalive_connections=0)) as client:
            for name in share:
                r = client.post(f"{server.url}/v1/sessions/{sid}/placed", json={"object": name, "height": 0.2})
                statuses.append(r.status_code)

    threads = [threading.Thread(target=place, args=(names[k::4],)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert statuses == [200] * len(names)
    assert len(_workers(server)) == 2
    final = _HTTP.get(f"{server.url}/v1/sessions/{sid}").json()
    assert sorted(p["object"] for p in final["placed"]) == sorted(names)
    assert final["done"] and final["remaining"] == []
