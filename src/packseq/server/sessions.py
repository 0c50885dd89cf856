"""The bounded session store: planning episodes that survive across requests, connections and workers.

A session is stored as what is needed to rebuild it, not as a Python object: the objects it started with,
the planning options (with a fixed seed), and the placements reported so far. Any worker process can
then rebuild the planner's session by replaying the placements, so ``--workers N`` needs no sticky
connections. The store is one SQLite table: in memory for a single worker, or a WAL-mode file that all
workers of one server open (``Settings.session_db``). Every read-modify-write runs inside ``BEGIN
IMMEDIATE``, so two workers cannot both apply a placement to the same version of a session.

Bounds: at most ``max_sessions`` sessions exist at once, at most ``max_per_client`` of them for one client
(its address), and a session unused for ``idle_s`` seconds is expired (a 404 that says so). When the store
is full, a new session reclaims the sessions that have been unused longest, if unused for at least
``reclaim_s`` seconds; only if there is none is it a 429 ``too_many_sessions``. So one client filling the
store locks no one out for longer than ``reclaim_s``, and a session in use is never reclaimed.
"""

from __future__ import annotations

import secrets
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import orjson

from packseq.server.errors import SessionLimitError, SessionNotFound

__all__ = [
    "SessionLimitError",
    "SessionNotFound",
    "SessionRecord",
    "SessionStore",
    "client_limit_error",
    "total_limit_error",
]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS sessions (
    id TEXT PRIMARY KEY,
    objects TEXT NOT NULL,
    options TEXT NOT NULL,
    placed TEXT NOT NULL,
    created REAL NOT NULL,
    last_used REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS sessions_last_used ON sessions (last_used);
"""
_CLIENT_COLUMN = """
ALTER TABLE sessions ADD COLUMN client TEXT NOT NULL DEFAULT '';
"""
_CLIENT_INDEX = "CREATE INDEX IF NOT EXISTS sessions_client ON sessions (client);"


@dataclass(frozen=True, slots=True)
class SessionRecord:
    """Everything needed to rebuild one planning session."""

    id: str
    objects: tuple[str, ...]
    options: dict[str, Any]
    placed: tuple[tuple[str, float | None, dict[str, Any] | None], ...]
    """``(object, height, pose)`` per placement; ``pose`` is ``{"position", "quaternion", "source"}`` (where the
    object went, as reported or as suggested) or None (no pose known: left out of the height map)."""
    created: float
    last_used: float

    @property
    def version(self) -> int:
        """Number of placements so far; changes with every update."""
        return len(self.placed)


class SessionStore:
    """SQLite-backed, bounded, expiring session records (thread-safe; process-safe with a file)."""

    def __init__(
        self,
        path: str | Path | None = None,
        *,
        max_sessions: int = 1000,
        idle_s: float = 900.0,
        max_per_client: int | None = None,
        reclaim_s: float | None = None,
        clock: Callable[[], float] = time.time,
    ) -> None:
        self.path = Path(path) if path is not None else None
        self.max_sessions = max_sessions
        self.idle_s = idle_s
        self.max_per_client = max_sessions if max_per_client is None else min(max_per_client, max_sessions)
        self.reclaim_s = reclaim_s  # None: never reclaim (a full store refuses until sessions expire)
        self._clock = clock
        self._lock = threading.Lock()
        self._db: sqlite3.Connection | None = None
        self._connect()

    def __repr__(self) -> str:
        where = self.path or "memory"
        return f"SessionStore({where}, max_sessions={self.max_sessions}, idle_s={self.idle_s})"

    def _connect(self) -> sqlite3.Connection:
        """The connection, opened on first use (and again after :meth:`close`, for a file)."""
        if self._db is None:
            target = str(self.path) if self.path is not None else ":memory:"
            db = sqlite3.connect(target, isolation_level=None, check_same_thread=False, timeout=10.0)
            db.execute("PRAGMA busy_timeout = 10000")
            if self.path is not None:
                db.execute("PRAGMA journal_mode = WAL")
                db.execute("PRAGMA synchronous = NORMAL")
            db.executescript(_SCHEMA)
            columns = {row[1] for row in db.execute("PRAGMA table_info(sessions)")}
            if "client" not in columns:  # a session file from before per-client limits
                db.executescript(_CLIENT_COLUMN)
            db.execute(_CLIENT_INDEX)
            self._db = db
        return self._db

    def close(self) -> None:
        """Close the connection; a file store reopens on next use, a memory store starts empty."""
        with self._lock:
            if self._db is not None:
                self._db.close()
                self._db = None

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            db = self._connect()
            db.execute("BEGIN IMMEDIATE")
            try:
                yield db
            except BaseException:
                db.execute("ROLLBACK")
                raise
            else:
                db.execute("COMMIT")

    def _expired_before(self) -> float:
        return self._clock() - self.idle_s

    def create(self, objects: Sequence[str], options: dict[str, Any], client: str = "") -> SessionRecord:
        """Store a new session for ``client`` (an address; "" = not counted per client); raises
        :class:`SessionLimitError` when the client holds its limit, or the store is full of sessions in use."""
        now = self._clock()
        record = SessionRecord(secrets.token_urlsafe(12), tuple(objects), dict(options), (), now, now)
        with self._transaction() as db:
            db.execute("DELETE FROM sessions WHERE last_used < ?", (now - self.idle_s,))
            if client and self.max_per_client < self.max_sessions:  # else the total's limit says it all
                (held,) = db.execute("SELECT COUNT(*) FROM sessions WHERE client = ?", (client,)).fetchone()
                if held >= self.max_per_client:
                    raise client_limit_error(client, self.max_per_client, self.idle_s)
            (count,) = db.execute("SELECT COUNT(*) FROM sessions").fetchone()
            if count >= self.max_sessions and self.reclaim_s is not None:
                db.execute(
                    "DELETE FROM sessions WHERE id IN (SELECT id FROM sessions WHERE last_used <= ? "
                    "ORDER BY last_used LIMIT ?)",
                    (now - self.reclaim_s, count - self.max_sessions + 1),
                )
                (count,) = db.execute("SELECT COUNT(*) FROM sessions").fetchone()
            if count >= self.max_sessions:
                raise total_limit_error(self.max_sessions, self.idle_s, self.reclaim_s)
            db.execute(
                "INSERT INTO sessions (id, objects, options, placed, created, last_used, client) "
                "VALUES (?, ?, ?, ?, ?, ?, ?)",
                (record.id, orjson.dumps(record.objects), orjson.dumps(record.options), b"[]", now, now, client),
            )
        return record

    def _read(self, db: sqlite3.Connection, session_id: str) -> SessionRecord:
        row = db.execute(
            "SELECT objects, options, placed, created, last_used FROM sessions WHERE id = ?", (session_id,)
        ).fetchone()
        if row is None:
            raise SessionNotFound(
                f"unknown session {session_id!r}: it never existed, was deleted, or expired "
                f"(sessions expire after {self.idle_s:g} s without a request; a full server reclaims idle ones)",
                session_id,
            )
        objects, options, placed, created, last_used = row
        now = self._clock()
        if last_used < now - self.idle_s:  # left in place (the transaction rolls back) until the next purge
            raise SessionNotFound(
                f"session {session_id!r} expired: it was unused for {now - last_used:.0f} s "
                f"(the limit is {self.idle_s:g} s); start a new one",
                session_id,
            )
        return SessionRecord(
            session_id,
            tuple(orjson.loads(objects)),
            orjson.loads(options),
            tuple(_entry(e) for e in orjson.loads(placed)),
            created,
            last_used,
        )

    def get(self, session_id: str) -> SessionRecord:
        """The session's record (and mark it used); raises :class:`SessionNotFound`."""
        with self._transaction() as db:
            record = self._read(db, session_id)
            now = self._clock()
            db.execute("UPDATE sessions SET last_used = ? WHERE id = ?", (now, session_id))
        return _touched(record, now)

    @contextmanager
    def update(self, session_id: str) -> Iterator[_Update]:
        """Read a session, let the caller decide on a new placement, and write it, all under one lock.

        If the block raises, nothing is written (not even the last-used time).
        """
        with self._transaction() as db:
            pending = _Update(self._read(db, session_id))
            yield pending
            now = self._clock()
            placed = list(pending.record.placed) + list(pending.added)
            db.execute(
                "UPDATE sessions SET placed = ?, last_used = ? WHERE id = ?",
                (orjson.dumps(placed), now, session_id),
            )
            pending.record = SessionRecord(
                session_id,
                pending.record.objects,
                pending.record.options,
                tuple(_entry(e) for e in placed),
                pending.record.created,
                now,
            )
            pending.added = []

    def delete(self, session_id: str) -> None:
        """Remove a session; raises :class:`SessionNotFound` if there is none (or it had expired)."""
        with self._transaction() as db:
            self._read(db, session_id)
            db.execute("DELETE FROM sessions WHERE id = ?", (session_id,))

    def purge(self) -> int:
        """Delete expired sessions; returns how many."""
        with self._transaction() as db:
            cursor = db.execute("DELETE FROM sessions WHERE last_used < ?", (self._expired_before(),))
            return cursor.rowcount

    def __len__(self) -> int:
        """Live (unexpired) sessions."""
        with self._lock:
            (count,) = (
                self._connect()
                .execute("SELECT COUNT(*) FROM sessions WHERE last_used >= ?", (self._expired_before(),))
                .fetchone()
            )
        return int(count)


def client_limit_error(client: str, limit: int, idle_s: float) -> SessionLimitError:
    """The 429 for a client that already holds ``limit`` open sessions."""
    return SessionLimitError(
        f"client {client} already holds {limit} open sessions (the limit per client); delete finished ones "
        f"with DELETE /v1/sessions/{{id}} or wait: unused sessions expire after {idle_s:g} s",
        limit,
    )


def total_limit_error(limit: int, idle_s: float, reclaim_s: float | None) -> SessionLimitError:
    """The 429 for a store full of sessions in use."""
    reclaim = f"none has been unused for {reclaim_s:g} s, the age at which one is reclaimed" if reclaim_s else ""
    return SessionLimitError(
        f"too many open sessions (limit {limit}){'; ' + reclaim if reclaim else ''}; delete finished sessions "
        f"with DELETE /v1/sessions/{{id}} or wait: unused sessions expire after {idle_s:g} s",
        limit,
    )


def _height(value: Any) -> float | None:
    return None if value is None else float(value)


def _entry(item: Any) -> tuple[str, float | None, dict[str, Any] | None]:
    """One stored placement: ``[object, height]`` (records written before poses) or ``[object, height, pose]``."""
    pose = item[2] if len(item) > 2 else None
    return str(item[0]), _height(item[1]), (dict(pose) if pose is not None else None)


def _touched(record: SessionRecord, now: float) -> SessionRecord:
    return SessionRecord(record.id, record.objects, record.options, record.placed, record.created, now)


class _Update:
    """A session being updated: ``record`` as read, ``added`` placements to append."""

    __slots__ = ("added", "record")

    def __init__(self, record: SessionRecord) -> None:
        self.record = record
        self.added: list[tuple[str, float | None, dict[str, Any] | None]] = []

    def place(self, obj: str, height: float | None, pose: dict[str, Any] | None = None) -> None:
        """Append one placement to what will be written (``height`` None = not measured; ``pose`` None =
        not known)."""
        self.added.append((obj, _height(height), pose))
