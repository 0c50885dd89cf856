"""The bounded session store on its own: bounds, expiry, atomic updates, sharing one file between processes."""

from __future__ import annotations

import multiprocessing as mp
import threading
from pathlib import Path

import pytest

from packseq.errors import SessionError
from packseq.server.sessions import SessionLimitError, SessionNotFound, SessionStore


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture(params=["memory", "file"])
def store_factory(request: pytest.FixtureRequest, tmp_path: Path):
    made: list[SessionStore] = []

    def make(**kwargs) -> SessionStore:
        path = tmp_path / "sessions.sqlite" if request.param == "file" else None
        store = SessionStore(path, **kwargs)
        made.append(store)
        return store

    yield make
    for store in made:
        store.close()


def test_create_get_roundtrip(store_factory) -> None:
    store = store_factory()
    record = store.create(["003 cracker box", "011 banana", "011 banana"], {"method": "beam", "seed": 7})
    again = store.get(record.id)
    assert again.objects == ("003 cracker box", "011 banana", "011 banana")
    assert again.options == {"method": "beam", "seed": 7}
    assert again.placed == ()
    assert again.version == 0
    assert len(record.id) >= 16


def test_ids_are_unique(store_factory) -> None:
    store = store_factory(max_sessions=500)
    ids = {store.create(["a"], {}).id for _ in range(300)}
    assert len(ids) == 300
    assert len(store) == 300


def test_update_appends_placements(store_factory) -> None:
    store = store_factory()
    record = store.create(["a", "b"], {})
    with store.update(record.id) as pending:
        pending.place("a", 0.25)
    assert pending.record.placed == (("a", 0.25, None),)
    pose = {"position": [0.01, 0.0, -0.02], "quaternion": [0.0, 0.0, 0.0, 1.0], "source": "reported"}
    with store.update(record.id) as pending:
        pending.place("b", 0.9, pose)
    assert store.get(record.id).placed == (("a", 0.25, None), ("b", 0.9, pose))


def test_failed_update_writes_nothing(store_factory) -> None:
    store = store_factory()
    record = store.create(["a", "b"], {})
    with pytest.raises(RuntimeError), store.update(record.id) as pending:
        pending.place("a", 0.5)
        raise RuntimeError("refused")
    assert store.get(record.id).placed == ()


def test_unknown_and_deleted_sessions_are_not_found(store_factory) -> None:
    store = store_factory()
    with pytest.raises(SessionNotFound, match=r"unknown session 'nope'.*never existed, was deleted, or expired"):
        store.get("nope")
    record = store.create(["a"], {})
    store.delete(record.id)
    with pytest.raises(SessionError, match="unknown session"):
        store.get(record.id)
    with pytest.raises(SessionNotFound):
        store.delete(record.id)
    with pytest.raises(SessionNotFound), store.update(record.id):
        pass


def test_idle_sessions_expire_and_say_so(store_factory) -> None:
    clock = Clock()
    store = store_factory(idle_s=60, clock=clock)
    kept = store.create(["a"], {})
    dropped = store.create(["b"], {})
    clock.now += 40
    store.get(kept.id)  # touching it resets its idle time
    clock.now += 40
    assert store.get(kept.id).id == kept.id
    with pytest.raises(SessionNotFound, match=r"expired: it was unused for 80 s \(the limit is 60 s\)"):
        store.get(dropped.id)
    assert len(store) == 1
    assert store.purge() == 1
    with pytest.raises(SessionNotFound, match="unknown session"):
        store.get(dropped.id)


def test_session_bound_holds(store_factory) -> None:
    clock = Clock()
    store = store_factory(max_sessions=5, idle_s=100, clock=clock)
    records = [store.create(["a"], {}) for _ in range(5)]
    with pytest.raises(SessionLimitError, match=r"too many open sessions \(limit 5\)") as info:
        store.create(["a"], {})
    assert info.value.limit == 5
    assert len(store) == 5
    # the live sessions were not evicted to make room
    for r in records:
        store.get(r.id)
    # deleting one frees a slot
    store.delete(records[0].id)
    store.create(["a"], {})
    with pytest.raises(SessionLimitError):
        store.create(["a"], {})
    # expired sessions free their slots
    clock.now += 101
    for _ in range(5):
        store.create(["a"], {})
    assert len(store) == 5


def test_concurrent_updates_from_threads_are_all_kept(tmp_path: Path) -> None:
    store = SessionStore(tmp_path / "s.sqlite")
    record = store.create(["x"] * 200, {})

    def work(k: int) -> None:
        for i in range(25):
            with store.update(record.id) as pending:
                pending.place(f"t{k}", float(i))

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert store.get(record.id).version == 200
    store.close()


def _hammer(path: str, session_id: str, tag: str, n: int) -> None:
    store = SessionStore(path)
    for i in range(n):
        with store.update(session_id) as pending:
            pending.place(tag, float(i))
    store.close()


def test_processes_share_one_file(tmp_path: Path) -> None:
    path = tmp_path / "shared.sqlite"
    store = SessionStore(path)
    record = store.create(["x"], {})
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_hammer, args=(str(path), record.id, f"p{k}", 40)) for k in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    placed = store.get(record.id).placed
    assert len(placed) == 80
    # each process's own placements kept their order: no lost or reordered read-modify-write
    for tag in ("p0", "p1"):
        assert [h for o, h, _ in placed if o == tag] == [float(i) for i in range(40)]
    store.close()


def test_records_written_before_poses_still_read(tmp_path: Path) -> None:
    """A session file from a server without poses (placements stored as [object, height]) replays unchanged."""
    import sqlite3

    store = SessionStore(tmp_path / "old.sqlite")
    record = store.create(["a", "b"], {})
    store.close()
    db = sqlite3.connect(tmp_path / "old.sqlite")
    db.execute("UPDATE sessions SET placed = ? WHERE id = ?", ('[["a", 0.5]]', record.id))
    db.commit()
    db.close()
    assert SessionStore(tmp_path / "old.sqlite").get(record.id).placed == (("a", 0.5, None),)
