"""Session exhaustion (issue 19): a limit per client, and a full store reclaims the longest-unused sessions.

The same cases run against the SQLite store (in memory and in a file) and a real Redis.
"""

from __future__ import annotations

import sqlite3
import time
from pathlib import Path

import pytest

from packseq.server.sessions import SessionLimitError, SessionNotFound, SessionStore


@pytest.fixture(scope="module")
def redis_url():
    pytest.importorskip("redis")
    from tests.fixtures.redis_support import RedisProcess

    server = RedisProcess().start()
    yield server.url
    server.close()


@pytest.fixture(params=["memory", "file", "redis"])
def make_store(request: pytest.FixtureRequest, tmp_path: Path):
    made = []

    def make(**kwargs):
        if request.param == "redis":
            import redis

            from packseq.server.redis_sessions import RedisSessionStore

            url = request.getfixturevalue("redis_url")
            redis.Redis.from_url(url).flushdb()
            store = RedisSessionStore(url, **kwargs)
        else:
            store = SessionStore(tmp_path / "s.sqlite" if request.param == "file" else None, **kwargs)
        made.append(store)
        return store

    yield make
    for store in made:
        store.close()


def test_one_client_cannot_take_every_session(make_store) -> None:
    store = make_store(max_sessions=10, idle_s=60, max_per_client=3)
    mine = [store.create(["a"], {}, "10.0.0.1") for _ in range(3)]
    with pytest.raises(SessionLimitError, match=r"client 10\.0\.0\.1 already holds 3 open sessions") as info:
        store.create(["a"], {}, "10.0.0.1")
    assert info.value.limit == 3
    # other clients are not affected
    for k in range(5):
        store.create(["a"], {}, f"10.0.0.{k + 2}")
    # a deleted session frees the client's slot
    store.delete(mine[0].id)
    store.create(["a"], {}, "10.0.0.1")
    with pytest.raises(SessionLimitError):
        store.create(["a"], {}, "10.0.0.1")
    assert len(store) == 8


def test_a_full_store_reclaims_the_longest_unused_sessions(make_store) -> None:
    store = make_store(max_sessions=4, idle_s=60, max_per_client=3, reclaim_s=0.3)
    flood = [store.create(["a"], {}, "10.0.0.66") for _ in range(3)] + [store.create(["a"], {}, "10.0.0.67")]
    with pytest.raises(SessionLimitError, match="already holds 3"):
        store.create(["a"], {}, "10.0.0.66")
    # full of sessions in use: refused, and the message says why
    with pytest.raises(SessionLimitError, match=r"too many open sessions \(limit 4\); none has been unused for 0\.3 s"):
        store.create(["a"], {}, "10.0.0.7")
    time.sleep(0.4)
    store.get(flood[2].id)  # in use: kept
    first = store.create(["a"], {}, "10.0.0.7")
    second = store.create(["a"], {}, "10.0.0.8")
    assert len(store) == 4
    with pytest.raises(SessionNotFound):
        store.get(flood[0].id)  # the oldest went first
    with pytest.raises(SessionNotFound):
        store.get(flood[1].id)
    # the flooding client's reclaimed sessions no longer count against it; the last unused session goes now
    store.create(["a"], {}, "10.0.0.66")
    with pytest.raises(SessionNotFound):
        store.get(flood[3].id)
    for record in (flood[2], first, second):
        store.get(record.id)


def test_without_reclaim_a_full_store_refuses(make_store) -> None:
    store = make_store(max_sessions=2, idle_s=60)
    store.create(["a"], {}, "x")
    store.create(["a"], {}, "y")
    time.sleep(0.05)
    with pytest.raises(SessionLimitError, match=r"too many open sessions \(limit 2\); delete"):
        store.create(["a"], {}, "z")


def test_a_session_file_from_before_the_client_column_opens(tmp_path: Path) -> None:
    path = tmp_path / "old.sqlite"
    db = sqlite3.connect(path)
    db.executescript(
        "CREATE TABLE sessions (id TEXT PRIMARY KEY, objects TEXT NOT NULL, options TEXT NOT NULL, "
        "placed TEXT NOT NULL, created REAL NOT NULL, last_used REAL NOT NULL);"
    )
    now = time.time()
    db.execute("INSERT INTO sessions VALUES ('old', '[\"a\"]', '{}', '[]', ?, ?)", (now, now))
    db.commit()
    db.close()
    store = SessionStore(path, max_per_client=1)
    try:
        assert store.get("old").objects == ("a",)
        store.create(["b"], {}, "10.0.0.1")
        with pytest.raises(SessionLimitError):
            store.create(["b"], {}, "10.0.0.1")
    finally:
        store.close()
