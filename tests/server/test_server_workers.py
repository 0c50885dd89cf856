"""A real ``packseq serve --workers 2``: sessions stay correct whichever worker a request lands on."""

from __future__ import annotations

import httpx
import pytest

from packseq.modelfile import load_model
from packseq.planning.planner import Planner
from tests.fixtures.server_support import ServerProcess

pytestmark = pytest.mark.slow

OBJECTS = [
    "cracker box", "sugar box", "banana", "strawberry", "mug", "bleach cleanser",
    "tomato soup can", "apple", "bread", "golf ball",
]  # fmt: skip
HEIGHTS = [0.05, 0.4, 0.85, 0.2, 0.6, 0.9, 0.1, 0.3, 0.7, 0.5]
TOKEN = "worker-test-token"


# no keep-alive: every request opens a new connection, which the kernel may hand to either worker
_HTTP = httpx.Client(
    timeout=10.0, headers={"Authorization": f"Bearer {TOKEN}"}, limits=httpx.Limits(max_keepalive_connections=0)
)


def fresh(method: str, url: str, **kwargs) -> httpx.Response:
    """One request on a new connection."""
    return _HTTP.request(method, url, **kwargs)


def test_two_workers_share_sessions() -> None:
    with ServerProcess("--workers", "2", env={"PACKSEQ_TOKEN": TOKEN}) as server:
        assert httpx.post(server.url + "/v1/plan", json={"objects": OBJECTS}).status_code == 401
        episodes = {}
        for k in range(24):
            method = "sample" if k % 2 else "beam"
            r = fresh("POST", server.url + "/v1/sessions", json={"objects": OBJECTS, "method": method, "seed": k})
            assert r.status_code == 201, r.text
            body = r.json()
            episodes[body["id"]] = {"method": method, "seed": k, "nexts": [body["next"]], "order": [], "body": body}
        workers = set()
        # drive all episodes round-robin, one placement per episode per round, each on a new connection
        while any(not e["body"]["done"] for e in episodes.values()):
            for sid, e in episodes.items():
                if e["body"]["done"]:
                    continue
                obj = e["body"]["next"][0]
                height = HEIGHTS[len(e["order"]) % len(HEIGHTS)]
                r = fresh("POST", f"{server.url}/v1/sessions/{sid}/placed", json={"object": obj, "height": height})
                assert r.status_code == 200, r.text
                e["order"].append(obj)
                e["body"] = r.json()
                e["nexts"].append(e["body"]["next"])
            workers.add(fresh("GET", server.url + "/healthz").json()["worker"])
        for _ in range(20):
            workers.add(fresh("GET", server.url + "/healthz").json()["worker"])
        assert len(workers) == 2, "requests never reached the second worker"

        model = load_model(None)
        for sid, e in episodes.items():
            session = Planner(model, method=e["method"], seed=e["seed"]).start(OBJECTS)
            expected = [session.next]
            for i, obj in enumerate(e["order"]):
                session.placed(obj, HEIGHTS[i % len(HEIGHTS)])
                expected.append(session.next)
            assert e["nexts"] == expected, sid
            state = fresh("GET", f"{server.url}/v1/sessions/{sid}").json()
            assert [p["object"] for p in state["placed"]] == e["order"]
            assert fresh("DELETE", f"{server.url}/v1/sessions/{sid}").status_code == 204
            assert fresh("GET", f"{server.url}/v1/sessions/{sid}").status_code == 404
