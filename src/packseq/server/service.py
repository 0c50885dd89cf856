"""What one app serves: a model, planners for it, and the planning sessions of its clients.

The routes are thin; this class does the work and holds every piece of state, so two apps built in one
process (as tests do) share nothing.
"""

from __future__ import annotations

import secrets
import time
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

from packseq.catalogue import CATALOGUE, resolve_in_vocabulary
from packseq.errors import InputError, UnknownObjectError
from packseq.server.errors import TooManyObjects
from packseq.server.sessions import SessionRecord, SessionStore
from packseq.server.settings import Settings

CHAIN_METHODS = ("beam", "greedy", "random", "sample")
RANDOM_METHODS = frozenset({"random", "sample"})
_PLANNER_CACHE = 64


class NotInSession(InputError):
    """A placement of an object that the session does not have left."""

    status = 422
    code = "not_in_session"

    def __init__(self, message: str, field: str = "object") -> None:
        self.field = field
        super().__init__(message)


class Service:
    """The model, the planners and the session store behind one app."""

    def __init__(self, model: Any, settings: Settings) -> None:
        self.model = model
        self.settings = settings
        self.started = time.time()
        self.store = SessionStore(
            settings.session_db, max_sessions=settings.max_sessions, idle_s=settings.session_idle_s
        )
        self.vocabulary: tuple[str, ...] = tuple(getattr(model, "vocabulary", ()) or ())
        self._vocab_set = frozenset(self.vocabulary)
        self._boxed = bool(self.vocabulary) and all(v in CATALOGUE.keys for v in self.vocabulary)
        self._planners: OrderedDict[tuple[Any, ...], Any] = OrderedDict()
        # per-process cache of rebuilt planning sessions: id -> (version, PlanningSession)
        self._live: OrderedDict[str, tuple[int, Any]] = OrderedDict()
        self._resolved: dict[str, str] = {}
        # the model's own name resolution (catalogue or vocabulary, as it was trained) when it has one
        self._model_resolve = getattr(model, "resolve", None)

    def close(self) -> None:
        """Release the session database."""
        self.store.close()

    # --- names --------------------------------------------------------------------------------------

    def methods(self) -> list[str]:
        """Methods this model can plan with."""
        methods = getattr(self.model, "methods", None)
        if methods is not None:
            return list(methods)
        families = sorted(getattr(self.model, "families", {}) or {})
        return [*CHAIN_METHODS, *(f for f in families if f not in CHAIN_METHODS)]

    def resolve(self, names: Sequence[str], *, field: str = "objects") -> list[str]:
        """Canonical names for a request's object list; checks the size limit and every name."""
        if len(names) > self.settings.max_objects:
            raise TooManyObjects(
                f"{field} has {len(names)} objects; this server accepts at most {self.settings.max_objects}"
            )
        out = []
        for i, name in enumerate(names):
            out.append(self.resolve_one(name, field=f"{field}[{i}]"))
        return out

    def resolve_one(self, name: str, *, field: str = "object") -> str:
        """Canonical name of one object, resolved as the model does (catalogue for BoxED models, else vocabulary)."""
        hit = self._resolved.get(name)
        if hit is not None:
            return hit
        try:
            if self._model_resolve is not None:
                key = self._model_resolve(name)
            elif self._boxed or not self.vocabulary:
                key = CATALOGUE.resolve(name)
            else:
                key = resolve_in_vocabulary(name, self.vocabulary)
        except UnknownObjectError as exc:
            exc.field = field  # type: ignore[attr-defined]
            raise
        if len(self._resolved) < 10_000:
            self._resolved[name] = key
        return key

    def check_method(self, method: str) -> None:
        """Refuse a method this model cannot plan with (422 naming the choices)."""
        methods = self.methods()
        if method not in methods:
            raise InputError(f"unknown method {method!r}; expected one of {', '.join(methods)}")

    # --- planning -----------------------------------------------------------------------------------

    def planner(self, options: dict[str, Any]) -> Any:
        """A planner for these options (cached: building one is cheap, but not free)."""
        from packseq.planner import Planner

        self.check_method(options["method"])
        key = tuple(sorted(options.items()))
        planner = self._planners.get(key)
        if planner is None:
            planner = Planner(self.model, **options)
            self._planners[key] = planner
            if len(self._planners) > _PLANNER_CACHE:
                self._planners.popitem(last=False)
        else:
            self._planners.move_to_end(key)
        return planner

    # --- sessions -----------------------------------------------------------------------------------

    def start_session(self, names: Sequence[str], options: dict[str, Any]) -> tuple[SessionRecord, Any]:
        """Create a session; random methods get a fixed seed so every worker replays it identically."""
        objects = self.resolve(names)
        options = dict(options)
        if options.get("seed") is None:
            options["seed"] = secrets.randbits(63)
        planner = self.planner(options)
        session = planner.start(objects)
        record = self.store.create(objects, options)
        self._remember(record.id, record.version, session)
        return record, session

    def session(self, session_id: str) -> tuple[SessionRecord, Any]:
        """A session's record and its rebuilt planning session (marks it used)."""
        record = self.store.get(session_id)
        return record, self._rebuild(record)

    def place(self, session_id: str, name: str, height: float) -> tuple[SessionRecord, Any, list[str]]:
        """Apply one placement atomically; returns the new record, the session and the ``next`` before."""
        mutated = False
        try:
            with self.store.update(session_id) as pending:
                session = self._rebuild(pending.record)
                obj = self.resolve_one(name, field="object")
                remaining = list(session.remaining)
                if obj not in remaining:
                    left = ", ".join(sorted(set(remaining))) or "nothing (the session is done)"
                    raise NotInSession(f"object {obj!r} is not left in session {session_id!r}; left to pack: {left}")
                before = list(session.next)
                mutated = True
                session.placed(obj, height)
                pending.place(obj, height)
        except BaseException:
            if mutated:  # the cached state may be ahead of the database: rebuild it next time
                self._live.pop(session_id, None)
            raise
        self._remember(session_id, pending.record.version, session)
        return pending.record, session, before

    def delete_session(self, session_id: str) -> None:
        """Forget a session."""
        self._live.pop(session_id, None)
        self.store.delete(session_id)

    def _rebuild(self, record: SessionRecord) -> Any:
        """The planning session for a record: from this process's cache, caught up or replayed."""
        cached = self._live.get(record.id)
        if cached is not None and cached[0] <= record.version:
            version, session = cached
        else:
            version, session = 0, self.planner(record.options).start(list(record.objects))
        for obj, height in record.placed[version:]:
            session.placed(obj, height)
        self._remember(record.id, record.version, session)
        return session

    def _remember(self, session_id: str, version: int, session: Any) -> None:
        self._live[session_id] = (version, session)
        self._live.move_to_end(session_id)
        while len(self._live) > self.settings.max_sessions:
            self._live.popitem(last=False)
