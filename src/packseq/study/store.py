"""The study database: one SQLite file holding a study's configuration, its trials and every answer.

Durability and concurrency rules (docs/study.md, "Durability"):

* WAL journal, ``synchronous=FULL``: a transaction that returned from COMMIT survives a killed process and
  a power cut. Every write is one transaction (``BEGIN IMMEDIATE`` ... ``COMMIT``) and a caller is told
  "recorded" only after COMMIT returned.
* ``BEGIN IMMEDIATE`` takes the write lock before reading, so two experimenters (threads or processes)
  can never both see a trial as unanswered and both record it; the loser waits (busy timeout) and then
  sees the first answer.
* Every operation opens its own short-lived connection: safe from any thread or process, nothing cached.
* A second answer is refused unless ``amend``; an amendment first copies the earlier answer into
  ``answer_audit``, so nothing is ever overwritten without a trace.
* Hand-out: ``next_trial(participant)`` returns the trial already handed to that participant and not yet
  answered (so a crashed VR client or a reloaded page resumes it), else the first trial in schedule order
  that nobody holds, or whose holder's lease ran out (the holder crashed or left). Every hand-out is logged.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import sqlite3
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import closing, contextmanager
from dataclasses import asdict, dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from packseq.study.errors import (
    AlreadyAnsweredError,
    HandedToOtherError,
    InvalidJudgementError,
    NotAStudyError,
    NotHandedOutError,
    StudyBusyError,
    StudyConfigError,
    StudyDatabaseError,
    StudyExistsError,
    StudyNotFoundError,
    UnknownStudyError,
    UnknownTrialError,
)

__all__ = ["JUDGEMENTS", "SCHEMA_VERSION", "Answer", "HandOut", "NewTrial", "StudyInfo", "StudyStore", "utc_now"]

SCHEMA_VERSION = 1
"""The database schema this version writes; an older file is migrated, a newer one refused."""
JUDGEMENTS = ("human", "computer")
"""What a participant may answer for a trial."""
BUSY_TIMEOUT_S = 30.0
DEFAULT_LEASE_MINUTES = 30.0
MAX_LEASE_MINUTES = 525_600.0
"""A year: a longer lease is no lease at all (and overflows date arithmetic far beyond it)."""

def _check_lease(minutes: float) -> None:
    if not (0 < minutes <= MAX_LEASE_MINUTES and math.isfinite(minutes)):
        raise StudyConfigError(f"lease must be a number of minutes in (0, {MAX_LEASE_MINUTES:g}], got {minutes:g}")


_SCHEMA = """
CREATE TABLE meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE study (
    id                   TEXT PRIMARY KEY,
    created_at           TEXT NOT NULL,
    seed                 INTEGER NOT NULL,
    conditions           TEXT NOT NULL,           -- JSON list of condition dicts, in the order given
    trials_per_condition INTEGER NOT NULL,
    lease_minutes        REAL NOT NULL,
    config               TEXT NOT NULL,           -- JSON: dataset, planner options, schedule facts, versions
    model                TEXT                     -- JSON provenance of the model, NULL if no generated order
);
CREATE TABLE trials (
    id          INTEGER PRIMARY KEY,              -- the trial id handed out and answered
    position    INTEGER NOT NULL UNIQUE,          -- hand-out order
    block       INTEGER NOT NULL,
    condition   TEXT NOT NULL,
    scene       TEXT NOT NULL,
    objects     TEXT NOT NULL,                    -- JSON list, sorted (reveals nothing)
    sequence    TEXT NOT NULL,                    -- JSON list: the order shown
    detail      TEXT NOT NULL DEFAULT '{}',       -- JSON: chunks, seed, unreachable objects
    handed_to   TEXT,                             -- participant holding it ('' = anonymous), NULL = nobody
    handed_at   TEXT,
    hand_count  INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX trials_holder ON trials (handed_to);
CREATE TABLE answers (
    trial_id    INTEGER PRIMARY KEY REFERENCES trials (id),
    judgement   TEXT NOT NULL CHECK (judgement IN ('human', 'computer')),
    participant TEXT,
    answered_at TEXT NOT NULL,
    handed_at   TEXT,
    revision    INTEGER NOT NULL DEFAULT 1
);
CREATE TABLE answer_audit (                       -- every answer an amendment replaced
    id            INTEGER PRIMARY KEY AUTOINCREMENT,
    trial_id      INTEGER NOT NULL REFERENCES trials (id),
    judgement     TEXT NOT NULL,
    participant   TEXT,
    answered_at   TEXT NOT NULL,
    revision      INTEGER NOT NULL,
    superseded_at TEXT NOT NULL,
    superseded_by TEXT NOT NULL
);
CREATE TABLE handouts (                           -- every time a trial was given to somebody new
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    trial_id    INTEGER NOT NULL REFERENCES trials (id),
    participant TEXT NOT NULL,
    handed_at   TEXT NOT NULL,
    reason      TEXT NOT NULL CHECK (reason IN ('new', 'reclaimed', 'released')),
    previous    TEXT
);
"""


def utc_now() -> datetime:
    """Current time, timezone-aware UTC."""
    return datetime.now(UTC)


def _stamp(when: datetime) -> str:
    """Fixed-width ISO 8601 UTC, so text comparison is time comparison."""
    return when.astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


@dataclass(frozen=True)
class NewTrial:
    """A trial to store at creation time."""

    position: int
    block: int
    condition: str
    scene: str
    objects: Sequence[str]
    order: Sequence[str]
    detail: dict[str, Any]


@dataclass(frozen=True)
class StudyInfo:
    """The study's configuration as stored."""

    id: str
    created_at: str
    seed: int
    conditions: list[dict[str, Any]]
    trials_per_condition: int
    lease_minutes: float
    config: dict[str, Any]
    model: dict[str, Any] | None

    @property
    def condition_names(self) -> list[str]:
        """Condition names in the order given at creation."""
        return [c["name"] for c in self.conditions]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return asdict(self)


@dataclass(frozen=True)
class HandOut:
    """What ``next`` returns. ``trial_id`` is ``None`` when nothing can be handed out now: ``done`` when every
    trial is answered, else the ``remaining`` unanswered trials are all held by other participants.
    ``remaining`` counts unanswered trials (this one included), ``total`` all trials; neither reveals a
    condition."""

    study_id: str
    trial_id: int | None
    objects: list[str]
    order: list[str]
    participant: str | None
    position: int | None = None
    resumed: bool = False
    done: bool = False
    remaining: int = 0
    total: int = 0
    condition: str | None = None
    scene: str | None = None

    def to_dict(self, *, reveal: bool = False) -> dict[str, Any]:
        """The public form; condition and scene only with ``reveal``."""
        data: dict[str, Any] = {
            "trial_id": self.trial_id,
            "objects": self.objects,
            "order": self.order,
            "study_id": self.study_id,
            "participant": self.participant,
            "position": self.position,
            "resumed": self.resumed,
            "done": self.done,
            "remaining": self.remaining,
            "total": self.total,
        }
        if reveal:
            data["condition"] = self.condition
            data["scene"] = self.scene
        return data


@dataclass(frozen=True)
class Answer:
    """A recorded judgement, as committed."""

    trial_id: int
    judgement: str
    participant: str | None
    answered_at: str
    revision: int
    amended: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return asdict(self)


class StudyStore:
    """Access to one study database file. Cheap to create; holds no open connection."""

    def __init__(self, path: str | os.PathLike[str], *, busy_timeout_s: float = BUSY_TIMEOUT_S) -> None:
        self.path = Path(path)
        self.busy_timeout_s = busy_timeout_s
        if not self.path.is_file():
            raise StudyNotFoundError(
                f"no study database at {self.path} (create one with: packseq study create {self.path} ...)"
            )
        try:
            with closing(self._connect()) as conn:
                row = conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise NotAStudyError(f"{self.path} is not a packseq study database ({exc})") from None
        if row is None:
            raise NotAStudyError(f"{self.path} is not a packseq study database (no schema_version)")
        if int(row[0]) > SCHEMA_VERSION:
            raise NotAStudyError(
                f"{self.path} has study schema {row[0]}; this packseq reads up to {SCHEMA_VERSION} (upgrade it)"
            )
        self._info: StudyInfo | None = None

    # --- creation -----------------------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        path: str | os.PathLike[str],
        *,
        study_id: str,
        seed: int,
        conditions: Sequence[dict[str, Any]],
        trials_per_condition: int,
        trials: Sequence[NewTrial],
        config: dict[str, Any],
        model: dict[str, Any] | None,
        lease_minutes: float = DEFAULT_LEASE_MINUTES,
    ) -> StudyStore:
        """Write a new study database. It is built in a temporary file and moved into place only when
        complete, so a crash never leaves a half-made study; an existing file is never overwritten."""
        path = Path(path)
        if path.exists():
            raise StudyExistsError(f"{path} already exists; refusing to overwrite a study (choose another path)")
        _check_lease(lease_minutes)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        tmp = Path(tmp_name)
        try:
            with closing(sqlite3.connect(tmp, isolation_level=None)) as conn:
                conn.execute("PRAGMA journal_mode = WAL")
                conn.execute("PRAGMA synchronous = FULL")
                conn.execute("BEGIN IMMEDIATE")
                for statement in _split_sql(_SCHEMA):
                    conn.execute(statement)
                conn.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
                conn.execute(
                    "INSERT INTO study VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (
                        study_id,
                        _stamp(utc_now()),
                        seed,
                        _dumps(list(conditions)),
                        trials_per_condition,
                        lease_minutes,
                        _dumps(config),
                        None if model is None else _dumps(model),
                    ),
                )
                conn.executemany(
                    "INSERT INTO trials (id, position, block, condition, scene, objects, sequence, detail)"
                    " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    [
                        (
                            t.position + 1,
                            t.position,
                            t.block,
                            t.condition,
                            t.scene,
                            _dumps(list(t.objects)),
                            _dumps(list(t.order)),
                            _dumps(t.detail),
                        )
                        for t in trials
                    ],
                )
                conn.execute("COMMIT")
                conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            if path.exists():  # created by someone else meanwhile
                raise StudyExistsError(f"{path} already exists; refusing to overwrite a study")
            os.replace(tmp, path)
            _fsync_dir(path.parent)
        finally:
            for leftover in (tmp, Path(f"{tmp}-wal"), Path(f"{tmp}-shm")):
                leftover.unlink(missing_ok=True)
        return cls(path)

    # --- connections --------------------------------------------------------------------------------
    def _connect(self) -> sqlite3.Connection:
        conn = sqlite3.connect(self.path, timeout=self.busy_timeout_s, isolation_level=None)
        conn.row_factory = sqlite3.Row
        conn.execute(f"PRAGMA busy_timeout = {int(self.busy_timeout_s * 1000)}")
        conn.execute("PRAGMA synchronous = FULL")
        conn.execute("PRAGMA foreign_keys = ON")
        return conn

    @contextmanager
    def _read(self) -> Iterator[sqlite3.Connection]:
        """One read transaction (a consistent snapshot)."""
        with self._sqlite_errors(), closing(self._connect()) as conn:
            conn.execute("BEGIN")
            try:
                yield conn
            finally:
                conn.execute("COMMIT")

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """One write transaction: BEGIN IMMEDIATE ... COMMIT, rolled back on any error. Returns only after
        COMMIT returned, i.e. once the transaction is durable."""
        with self._sqlite_errors(), closing(self._connect()) as conn:
            conn.execute("BEGIN IMMEDIATE")
            try:
                yield conn
            except BaseException:
                conn.execute("ROLLBACK")
                raise
            conn.execute("COMMIT")

    @contextmanager
    def _sqlite_errors(self) -> Iterator[None]:
        """SQLite's exceptions as study errors that name the file."""
        try:
            yield
        except sqlite3.OperationalError as exc:
            text = str(exc)
            if "locked" in text or "busy" in text:
                raise StudyBusyError(
                    f"{self.path}: another writer held the study database for over {self.busy_timeout_s:g} s; retry"
                ) from None
            raise StudyDatabaseError(f"{self.path}: {text}") from None
        except sqlite3.DatabaseError as exc:
            raise StudyDatabaseError(f"{self.path}: {exc}") from None

    # --- reading ------------------------------------------------------------------------------------
    @property
    def info(self) -> StudyInfo:
        """The study's configuration (read once; it never changes)."""
        if self._info is None:
            with self._read() as conn:
                row = conn.execute("SELECT * FROM study").fetchone()
            if row is None:
                raise NotAStudyError(f"{self.path} holds no study")
            self._info = StudyInfo(
                id=row["id"],
                created_at=row["created_at"],
                seed=row["seed"],
                conditions=json.loads(row["conditions"]),
                trials_per_condition=row["trials_per_condition"],
                lease_minutes=row["lease_minutes"],
                config=json.loads(row["config"]),
                model=None if row["model"] is None else json.loads(row["model"]),
            )
        return self._info

    def check_study(self, study_id: str) -> None:
        """Raise :class:`UnknownStudyError` unless ``study_id`` is this database's study."""
        if study_id != self.info.id:
            raise UnknownStudyError(f"unknown study {study_id!r}: {self.path} holds study {self.info.id!r}")

    def counts(self) -> dict[str, dict[str, int]]:
        """Per condition (in creation order): human, computer, n answered, scheduled, in progress."""
        out = {
            name: {"human": 0, "computer": 0, "n": 0, "scheduled": 0, "in_progress": 0}
            for name in self.info.condition_names
        }
        with self._read() as conn:
            rows = conn.execute(
                "SELECT t.condition AS condition, a.judgement AS judgement, t.handed_to IS NOT NULL AS held,"
                " COUNT(*) AS k FROM trials t LEFT JOIN answers a ON a.trial_id = t.id"
                " GROUP BY t.condition, a.judgement, held"
            ).fetchall()
        for row in rows:
            entry = out.setdefault(
                row["condition"], {"human": 0, "computer": 0, "n": 0, "scheduled": 0, "in_progress": 0}
            )
            entry["scheduled"] += row["k"]
            if row["judgement"] is not None:
                entry[row["judgement"]] += row["k"]
                entry["n"] += row["k"]
            elif row["held"]:
                entry["in_progress"] += row["k"]
        return out

    def status(self) -> dict[str, Any]:
        """Progress of the whole study plus per condition."""
        counts = self.counts()
        total = sum(c["scheduled"] for c in counts.values())
        answered = sum(c["n"] for c in counts.values())
        in_progress = sum(c["in_progress"] for c in counts.values())
        with self._read() as conn:
            amendments = conn.execute("SELECT COUNT(*) FROM answer_audit").fetchone()[0]
            participants = conn.execute(
                "SELECT COUNT(DISTINCT participant) FROM answers WHERE participant IS NOT NULL"
            ).fetchone()[0]
        return {
            "study_id": self.info.id,
            "path": str(self.path),
            "created_at": self.info.created_at,
            "trials": total,
            "answered": answered,
            "in_progress": in_progress,
            "pending": total - answered - in_progress,
            "amendments": amendments,
            "participants": participants,
            "conditions": counts,
        }

    def trial(self, trial_id: int) -> dict[str, Any]:
        """Everything about one trial, condition included (for export and checks, not for participants)."""
        with self._read() as conn:
            row = conn.execute("SELECT * FROM trials WHERE id = ?", (trial_id,)).fetchone()
            if row is None:
                raise UnknownTrialError(self._unknown_trial(conn, trial_id))
            answer = conn.execute("SELECT * FROM answers WHERE trial_id = ?", (trial_id,)).fetchone()
        return _trial_dict(row, answer)

    def export(self) -> dict[str, Any]:
        """All trials with their answers, the amendment audit and the hand-out log."""
        with self._read() as conn:
            trials = conn.execute("SELECT * FROM trials ORDER BY position").fetchall()
            answers = {r["trial_id"]: r for r in conn.execute("SELECT * FROM answers")}
            audit = [dict(r) for r in conn.execute("SELECT * FROM answer_audit ORDER BY id")]
            handouts = [dict(r) for r in conn.execute("SELECT * FROM handouts ORDER BY id")]
        return {
            "study": self.info.to_dict(),
            "trials": [_trial_dict(t, answers.get(t["id"])) for t in trials],
            "audit": audit,
            "handouts": handouts,
        }

    # --- writing ------------------------------------------------------------------------------------
    def next_trial(
        self, participant: str | None = None, *, lease_minutes: float | None = None, now: datetime | None = None
    ) -> HandOut:
        """Hand out a trial to ``participant`` (``None`` = the anonymous experimenter) and record it.

        The participant's unanswered trial comes back first (resume after a crash or reload); otherwise the
        first free trial in schedule order, a free trial being one nobody holds or whose lease expired.
        """
        key = participant or ""
        lease = self.info.lease_minutes if lease_minutes is None else lease_minutes
        _check_lease(lease)
        now = now or utc_now()
        stamp = _stamp(now)
        cutoff = _stamp(now - timedelta(minutes=lease))
        unanswered = "FROM trials t WHERE NOT EXISTS (SELECT 1 FROM answers a WHERE a.trial_id = t.id)"
        with self._write() as conn:
            row = conn.execute(
                f"SELECT * {unanswered} AND t.handed_to = ? ORDER BY t.position LIMIT 1", (key,)
            ).fetchone()
            resumed = row is not None
            if resumed:
                conn.execute("UPDATE trials SET handed_at = ? WHERE id = ?", (stamp, row["id"]))  # renew the lease
            else:
                row = conn.execute(
                    f"SELECT * {unanswered} AND (t.handed_to IS NULL OR t.handed_at < ?) ORDER BY t.position LIMIT 1",
                    (cutoff,),
                ).fetchone()
                if row is not None:
                    reason = "new" if row["hand_count"] == 0 else "reclaimed"
                    conn.execute(
                        "UPDATE trials SET handed_to = ?, handed_at = ?, hand_count = hand_count + 1 WHERE id = ?",
                        (key, stamp, row["id"]),
                    )
                    conn.execute(
                        "INSERT INTO handouts (trial_id, participant, handed_at, reason, previous)"
                        " VALUES (?, ?, ?, ?, ?)",
                        (row["id"], key, stamp, reason, row["handed_to"]),
                    )
            left = conn.execute(f"SELECT COUNT(*) {unanswered}").fetchone()[0]
            total = conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
        if row is None:
            return HandOut(self.info.id, None, [], [], participant, done=left == 0, remaining=left, total=total)
        return HandOut(
            study_id=self.info.id,
            trial_id=row["id"],
            objects=json.loads(row["objects"]),
            order=json.loads(row["sequence"]),
            participant=participant,
            position=row["position"],
            resumed=resumed,
            remaining=left,
            total=total,
            condition=row["condition"],
            scene=row["scene"],
        )

    def release(self, trial_id: int) -> str | None:
        """Give an unanswered trial back to the pool (its participant left without judging it).

        Returns who held it (``None`` for the anonymous experimenter).
        """
        with self._write() as conn:
            row = conn.execute("SELECT * FROM trials WHERE id = ?", (trial_id,)).fetchone()
            if row is None:
                raise UnknownTrialError(self._unknown_trial(conn, trial_id))
            if conn.execute("SELECT 1 FROM answers WHERE trial_id = ?", (trial_id,)).fetchone():
                raise AlreadyAnsweredError(f"trial {trial_id} is answered; only an unanswered trial can be released")
            if row["handed_to"] is None:
                raise NotHandedOutError(f"trial {trial_id} is not handed out to anybody; nothing to release")
            conn.execute("UPDATE trials SET handed_to = NULL, handed_at = NULL WHERE id = ?", (trial_id,))
            conn.execute(
                "INSERT INTO handouts (trial_id, participant, handed_at, reason, previous) VALUES (?, '', ?, ?, ?)",
                (trial_id, _stamp(utc_now()), "released", row["handed_to"]),
            )
        return row["handed_to"] or None

    def answer(self, trial_id: int, judgement: str, *, participant: str | None = None, amend: bool = False) -> Answer:
        """Record ``human`` or ``computer`` for a handed-out trial; committed when this returns.

        A second answer raises :class:`AlreadyAnsweredError` unless ``amend``; an amendment keeps the
        replaced answer in the audit table. Naming a participant other than the trial's holder is refused, and
        so is naming none for a trial handed to a named participant (both catch mistyped trial ids).
        """
        judgement = judgement.strip().lower() if isinstance(judgement, str) else judgement
        if judgement not in JUDGEMENTS:
            raise InvalidJudgementError(f"judgement must be 'human' or 'computer', got {judgement!r}")
        stamp = _stamp(utc_now())
        with self._write() as conn:
            row = conn.execute("SELECT * FROM trials WHERE id = ?", (trial_id,)).fetchone()
            if row is None:
                raise UnknownTrialError(self._unknown_trial(conn, trial_id))
            if row["hand_count"] == 0:
                raise NotHandedOutError(
                    f"trial {trial_id} was never handed out (ask for it with 'next' first; is the id mistyped?)"
                )
            holder = row["handed_to"]
            if participant and holder and participant != holder:
                raise HandedToOtherError(
                    f"trial {trial_id} is handed to participant {holder!r}, not {participant!r} (is the id mistyped?)"
                )
            if not participant and holder:  # naming nobody must not bypass the mistyped-id check above
                raise HandedToOtherError(
                    f"trial {trial_id} was handed to participant {holder}; repeat with --participant "
                    f'{shlex.quote(holder)} (HTTP: "participant": {json.dumps(holder)}), or check the trial id'
                )
            who = participant or holder or None
            old = conn.execute("SELECT * FROM answers WHERE trial_id = ?", (trial_id,)).fetchone()
            if old is not None and not amend:
                raise AlreadyAnsweredError(
                    f"trial {trial_id} is already answered ({old['judgement']!r} at {old['answered_at']}); "
                    "pass --amend (or amend=true) to replace it, the earlier answer is kept in the audit"
                )
            if old is None:
                conn.execute(
                    "INSERT INTO answers (trial_id, judgement, participant, answered_at, handed_at, revision)"
                    " VALUES (?, ?, ?, ?, ?, 1)",
                    (trial_id, judgement, who, stamp, row["handed_at"]),
                )
                revision = 1
            else:
                conn.execute(
                    "INSERT INTO answer_audit (trial_id, judgement, participant, answered_at, revision,"
                    " superseded_at, superseded_by) VALUES (?, ?, ?, ?, ?, ?, ?)",
                    (
                        trial_id,
                        old["judgement"],
                        old["participant"],
                        old["answered_at"],
                        old["revision"],
                        stamp,
                        judgement,
                    ),
                )
                revision = old["revision"] + 1
                who = participant or old["participant"]
                conn.execute(
                    "UPDATE answers SET judgement = ?, participant = ?, answered_at = ?, revision = ?"
                    " WHERE trial_id = ?",
                    (judgement, who, stamp, revision, trial_id),
                )
        return Answer(trial_id, judgement, who, stamp, revision, amended=old is not None)

    @staticmethod
    def _unknown_trial(conn: sqlite3.Connection, trial_id: int) -> str:
        low, high = conn.execute("SELECT MIN(id), MAX(id) FROM trials").fetchone()
        return f"unknown trial {trial_id} (this study's trials are {low}..{high})"


def _trial_dict(row: sqlite3.Row, answer: sqlite3.Row | None) -> dict[str, Any]:
    return {
        "trial_id": row["id"],
        "position": row["position"],
        "block": row["block"],
        "condition": row["condition"],
        "scene": row["scene"],
        "objects": json.loads(row["objects"]),
        "order": json.loads(row["sequence"]),
        "detail": json.loads(row["detail"]),
        "handed_to": row["handed_to"],
        "handed_at": row["handed_at"],
        "hand_count": row["hand_count"],
        "judgement": None if answer is None else answer["judgement"],
        "participant": None if answer is None else answer["participant"],
        "answered_at": None if answer is None else answer["answered_at"],
        "revision": None if answer is None else answer["revision"],
    }


def _dumps(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def _split_sql(script: str) -> list[str]:
    """Statements of a schema script (no semicolons inside statements)."""
    lines = [line.split("--", 1)[0] for line in script.splitlines()]
    return [s.strip() for s in "\n".join(lines).split(";") if s.strip()]


def _fsync_dir(folder: Path) -> None:
    """Make the rename itself durable (POSIX); harmless where directories cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
