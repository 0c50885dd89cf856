"""Sessions in a real Redis, shared by two real ``packseq serve`` processes."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import httpx
import pytest

from tests.fixtures.redis_support import RedisProcess
from tests.fixtures.server_support import OBJECTS, ServerProcess, write_model

pytest.importorskip("redis")


@pytest.fixture(scope="module")
def redis_server():
    server = RedisProcess().start()
    yield server
    server.close()


@pytest.fixture
def store(redis_server):
    import redis

    from packseq.server.redis_sessions import RedisSessionStore

    redis.Redis.from_url(redis_server.url).flushdb()
    store = RedisSessionStore(redis_server.url, max_sessions=3, idle_s=60)
    yield store
    store.close()


# --- the store --------------------------------------------------------------------------------------


def test_store_keeps_records_like_the_sqlite_store(store) -> None:
    from packseq.server.sessions import SessionNotFound

    record = store.create(["a", "b"], {"method": "beam", "seed": 3})
    assert store.get(record.id).objects == ("a", "b") and store.get(record.id).options == {"method": "beam", "seed": 3}
    with store.update(record.id) as pending:
        pending.place("a", 0.25)
    with store.update(record.id) as pending:
        pending.place("b", None)
    got = store.get(record.id)
    assert got.placed == (("a", 0.25, None), ("b", None, None)) and got.version == 2 and got.last_used >= got.created
    with pytest.raises(RuntimeError), store.update(record.id) as pending:
        pending.place("c", 0.1)
        raise RuntimeError("the caller refused")
    assert store.get(record.id).version == 2  # nothing written
    assert len(store) == 1
    store.delete(record.id)
    with pytest.raises(SessionNotFound, match="unknown session"):
        store.get(record.id)
    with pytest.raises(SessionNotFound):
        store.delete(record.id)


def test_store_limit_and_expiry(redis_server, store) -> None:
    from packseq.server.redis_sessions import RedisSessionStore
    from packseq.server.sessions import SessionLimitError, SessionNotFound

    ids = [store.create(["a"], {}).id for _ in range(3)]
    with pytest.raises(SessionLimitError, match="limit 3"):
        store.create(["a"], {})
    store.delete(ids[0])
    store.create(["a"], {})
    short = RedisSessionStore(redis_server.url, max_sessions=3, idle_s=0.3, prefix="short:")
    first = short.create(["a"], {})
    short.create(["a"], {})
    time.sleep(0.5)
    with pytest.raises(SessionNotFound):
        short.get(first.id)
    assert len(short) == 0
    short.create(["a"], {})  # expired ones no longer count against the limit
    assert len(short) == 1
    short.close()


def test_racing_updates_lose_nothing(redis_server, store) -> None:
    """Threads with their own connections (as separate servers would be) append to one session."""
    from packseq.server.redis_sessions import RedisSessionStore

    record = store.create([f"o{i}" for i in range(40)], {})
    errors: list[BaseException] = []

    def worker(k: int) -> None:
        own = RedisSessionStore(redis_server.url)
        try:
            for i in range(k, 40, 4):
                with own.update(record.id) as pending:
                    time.sleep(0.001)  # widen the window between read and write
                    pending.place(f"o{i}", float(i))
        except BaseException as exc:  # reported below
            errors.append(exc)
        finally:
            own.close()

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    placed = store.get(record.id).placed
    assert sorted(o for o, _, _ in placed) == sorted(f"o{i}" for i in range(40))


def test_a_redis_that_is_down_is_a_503_error(store, redis_server) -> None:
    from packseq.server.redis_sessions import RedisSessionStore, SessionStoreUnavailable

    dead = RedisSessionStore(f"redis://127.0.0.1:{redis_server.port + 1 if redis_server.port < 65535 else 1}/0")
    with pytest.raises(SessionStoreUnavailable, match=r"session store redis://127\.0\.0\.1:\d+/0 is unavailable") as e:
        dead.create(["a"], {})
    from packseq.server.errors import status_and_code

    assert status_and_code(e.value) == (503, "sessions_unavailable")


# --- two servers ------------------------------------------------------------------------------------


@pytest.fixture
def two_servers(redis_server, tmp_path: Path):
    import redis

    redis.Redis.from_url(redis_server.url).flushdb()
    model = write_model(tmp_path / "model.json")
    args = ("--model", str(model), "--sessions", redis_server.url)
    with ServerProcess(*args) as a, ServerProcess(*args) as b:
        yield a, b


def _done_episode(servers, session_id: str, first: dict) -> list[str]:
    """Follow the plan to the end, alternating servers; returns the objects placed."""
    body, placed, k = first, [], 0
    while not body["done"]:
        obj = body["next"][0]
        response = httpx.post(f"{servers[k % len(servers)].url}/v1/sessions/{session_id}/placed", json={"object": obj})
        assert response.status_code == 200, response.text
        body, k = response.json(), k + 1
        placed.append(obj)
    return placed


def test_a_session_started_on_one_server_is_continued_on_the_other(two_servers) -> None:
    a, b = two_servers
    created = httpx.post(f"{a.url}/v1/sessions", json={"objects": OBJECTS, "method": "greedy"}).json()
    state = httpx.get(f"{b.url}/v1/sessions/{created['id']}").json()
    assert state["next"] == created["next"] and state["remaining"] == created["remaining"]
    placed = _done_episode([b, a], created["id"], created)
    assert len(placed) == len(OBJECTS)
    for server in (a, b):
        final = httpx.get(f"{server.url}/v1/sessions/{created['id']}").json()
        assert final["done"] and [p["object"] for p in final["placed"]] == placed


def test_concurrent_placements_from_both_servers_lose_nothing(two_servers) -> None:
    a, b = two_servers
    objects = OBJECTS * 2  # twelve placements, two of each object
    created = httpx.post(f"{a.url}/v1/sessions", json={"objects": objects}).json()
    names = list(created["remaining"])
    statuses: list[int] = []

    def place(server: ServerProcess, share: list[str]) -> None:
        with httpx.Client(base_url=server.url, timeout=30) as client:
            for name in share:
                r = client.post(f"/v1/sessions/{created['id']}/placed", json={"object": name, "height": 0.2})
                statuses.append(r.status_code)

    threads = [
        threading.Thread(target=place, args=(a, names[0::2])),
        threading.Thread(target=place, args=(b, names[1::2])),
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert statuses == [200] * len(names)
    final = httpx.get(f"{b.url}/v1/sessions/{created['id']}").json()
    assert sorted(p["object"] for p in final["placed"]) == sorted(names)
    assert final["done"] and final["remaining"] == []


def test_killing_one_server_mid_episode_lets_the_other_finish(two_servers) -> None:
    a, b = two_servers
    created = httpx.post(f"{a.url}/v1/sessions", json={"objects": OBJECTS}).json()
    first = httpx.post(f"{a.url}/v1/sessions/{created['id']}/placed", json={"object": created["next"][0]}).json()
    assert a.proc is not None
    a.proc.kill()
    a.proc.wait(10)
    with pytest.raises(httpx.HTTPError):
        httpx.get(f"{a.url}/healthz", timeout=2)
    placed = _done_episode([b], created["id"], first)
    final = httpx.get(f"{b.url}/v1/sessions/{created['id']}").json()
    assert final["done"] and [p["object"] for p in final["placed"]] == [created["next"][0], *placed]


def test_redis_restarting_is_a_clear_503_then_service_resumes(two_servers, redis_server) -> None:
    a, b = two_servers
    created = httpx.post(f"{a.url}/v1/sessions", json={"objects": OBJECTS}).json()
    redis_server.stop()
    try:
        for response in (
            httpx.get(f"{b.url}/v1/sessions/{created['id']}"),
            httpx.post(f"{a.url}/v1/sessions/{created['id']}/placed", json={"object": created["next"][0]}),
            httpx.post(f"{a.url}/v1/sessions", json={"objects": OBJECTS}),
        ):
            assert response.status_code == 503, response.text
            error = response.json()["error"]
            assert error["code"] == "sessions_unavailable" and redis_server.url in error["message"]
        assert httpx.post(f"{a.url}/v1/plan", json={"objects": OBJECTS}).status_code == 200  # no session needed
    finally:
        redis_server.start()
    again = httpx.post(f"{b.url}/v1/sessions", json={"objects": OBJECTS})
    assert again.status_code == 201
    assert httpx.get(f"{a.url}/v1/sessions/{again.json()['id']}").status_code == 200


def test_serve_with_an_unreachable_redis_fails_in_one_line(tmp_path: Path) -> None:
    import subprocess
    import sys

    from tests.fixtures.server_support import free_port

    url = f"redis://127.0.0.1:{free_port()}/0"
    cmd = [sys.executable, "-c", "from packseq.cli.main import run; run()", "serve", "--sessions", url]
    done = subprocess.run([*cmd, "--port", str(free_port())], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert done.stderr.count("\n") == 1 and f"--sessions: the session store {url} is unavailable" in done.stderr
