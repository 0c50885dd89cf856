"""What one app serves: a model, planners for it, and the planning sessions of its clients.

The routes are thin; this class does the work and holds every piece of state, so two apps built in one
process (as tests do) share nothing.

Planning a BoxED-sized request (24 objects) takes about a millisecond, so it runs right on the event loop
(a thread hop would cost more than the work). A request that may take longer (more objects, wider beams)
runs in the app's :class:`~packseq.server.work.WorkPool` instead, so it cannot stall the other connections
of its worker, and it stops when its client disconnects. Answers to deterministic
requests (a method the registry calls deterministic, see :meth:`packseq.planning.options.Method.is_deterministic`,
or any method with a seed) are kept in a bounded cache keyed by the resolved objects, in the order given, and
the :class:`~packseq.planning.options.PlanOptions`: the same object set asked again costs no planning.
"""

from __future__ import annotations

import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from packseq.catalogue import CATALOGUE, resolve_in_vocabulary
from packseq.errors import UnknownObjectError
from packseq.planning.options import PlanOptions, methods_for
from packseq.server.errors import InvalidPose, NotInSession, TooManyObjects
from packseq.server.redis_sessions import open_store
from packseq.server.sessions import SessionRecord
from packseq.server.settings import Settings
from packseq.server.work import WorkPool

__all__ = ["Service", "is_heavy"]


T = TypeVar("T")

_PLANNER_CACHE = 64
_RESULT_CACHE = 4096
"""Answers kept for repeated deterministic requests (a lab asks for the same object sets again and again)."""
POSE_SLACK_M = 0.02
"""How far a reported object's bounding-box centre may lie beyond a wall or under the floor (m)."""
POSE_ABOVE_M = 0.25
"""How far above the rim a reported centre may be (m): the box has no lid, and piles stand out of it."""
_INLINE_OBJECTS = 24
"""Requests with at most this many objects (a BoxED scene's 24; and a beam of at most 16) run on the event
loop: 48 objects take about 6 ms, which on the loop held ``/healthz`` at 86 ms under load (issue 19)."""


def is_heavy(n_objects: int, options: PlanOptions) -> bool:
    """Whether planning this request may take long enough to belong in the thread pool."""
    return n_objects > _INLINE_OBJECTS or options.beam_width > 16


class Service:
    """The model, the planners and the session store behind one app."""

    def __init__(self, model: Any, settings: Settings) -> None:
        self.model = model
        self.settings = settings
        self.started = time.time()
        self.store: Any = open_store(settings)
        self.vocabulary: tuple[str, ...] = tuple(getattr(model, "vocabulary", ()) or ())
        self._boxed = bool(self.vocabulary) and all(v in CATALOGUE.keys for v in self.vocabulary)
        # the model's own name resolution (catalogue or vocabulary, as it was trained) when it has one
        self._model_resolve: Callable[[str], str] | None = getattr(model, "resolve", None)
        self._resolved: dict[str, str] = {}
        self._planners: OrderedDict[PlanOptions, Any] = OrderedDict()
        self._results: OrderedDict[tuple[Any, ...], dict[str, Any]] = OrderedDict()
        self._cache_lock = threading.Lock()  # heavy requests use the caches from pool threads
        # this process's rebuilt planning sessions: id -> (version, PlanningSession); the store is the truth
        self._live: OrderedDict[str, tuple[int, Any]] = OrderedDict()
        self._sessions_lock = threading.RLock()
        # the placement model (a model file's `placement` section) and each session's box: id -> (version, state)
        self.placement: Any = getattr(model, "placement", None)
        self._boxes: OrderedDict[str, tuple[int, Any]] = OrderedDict()
        self.work = WorkPool()

    def warm_up(self) -> None:
        """Plan once with the default options, so the chain's lazy tables are built before the first request."""
        if not self.vocabulary:
            return
        try:
            self.planner(PlanOptions(method="beam")).plan(list(self.vocabulary))
        except Exception:  # a model the planner cannot use fails on the first request instead, with its message
            return

    def close(self) -> None:
        """Release the session database and the heavy-request threads."""
        self.work.close()
        self.store.close()

    async def run(
        self, heavy: bool, fn: Callable[..., T], *args: Any, receive: Any = None, interruptible: bool = False
    ) -> T:
        """Call ``fn`` on the event loop, or in the work pool when ``heavy`` (stopped if ``receive``, the
        request's ASGI receive, reports a disconnect; ``interruptible`` only for pure computation, not for work
        that writes the session store)."""
        if heavy:
            return await self.work.run(fn, *args, receive=receive, interruptible=interruptible)
        return fn(*args)

    # --- names --------------------------------------------------------------------------------------

    def methods(self) -> list[str]:
        """Methods this model can plan with."""
        methods = getattr(self.model, "methods", None)
        return list(methods) if methods is not None else methods_for(self.model)

    def resolve(self, names: Sequence[str], *, field: str = "objects") -> list[str]:
        """Canonical names for a request's object list; checks the size limit and every name."""
        if len(names) > self.settings.max_objects:
            raise TooManyObjects(
                f"{field} has {len(names)} objects; this server accepts at most {self.settings.max_objects}"
            )
        return [self.resolve_one(name, field=f"{field}[{i}]") for i, name in enumerate(names)]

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

    # --- stateless planning -------------------------------------------------------------------------

    def planner(self, options: PlanOptions) -> Any:
        """A planner for these options (cached; the planner itself refuses a method the model lacks)."""
        from packseq.planning.planner import Planner

        options = self.normalise(options)
        with self._cache_lock:
            planner = self._planners.get(options)
        if planner is None:
            planner = Planner(self.model, options)
            with self._cache_lock:
                self._planners[options] = planner
                if len(self._planners) > _PLANNER_CACHE:
                    self._planners.popitem(last=False)
        return planner

    def predict(self, names: Sequence[str], options: PlanOptions) -> dict[str, Any]:
        """``POST /v1/predict``."""
        start = time.perf_counter()
        objects = self.resolve(names)
        key = self._result_key("predict", objects, options)
        result = self._cached(key)
        if result is None:
            result = {"sequence": list(self.planner(options).predict(objects))}
            self._keep(key, result)
        return {**result, "elapsed_ms": _ms(start)}

    def plan(self, names: Sequence[str], options: PlanOptions) -> dict[str, Any]:
        """``POST /v1/plan``."""
        start = time.perf_counter()
        objects = self.resolve(names)
        key = self._result_key("plan", objects, options)
        result = self._cached(key)
        if result is None:
            plan = self.planner(options).plan(objects)
            result = {
                "plan": list(plan.plan),
                "chunks": [list(c) for c in plan.chunks],
                "unreachable": list(plan.unreachable),
            }
            self._keep(key, result)
        return {**result, "elapsed_ms": _ms(start)}

    def normalise(self, options: PlanOptions) -> PlanOptions:
        """The options with ``method: null`` replaced by the model's default method."""
        if options.method is None:
            options = options.replace(method=self.model.default_method)
        return options

    def _result_key(self, route: str, objects: list[str], options: PlanOptions) -> tuple[Any, ...] | None:
        """Cache key of a request whose answer is fixed (the registry says so for this method); None otherwise."""
        options = self.normalise(options)
        if not options.method_for(self.model).is_deterministic(options):
            return None
        return (route, tuple(objects), options)

    def _cached(self, key: tuple[Any, ...] | None) -> dict[str, Any] | None:
        if key is None:
            return None
        with self._cache_lock:
            result = self._results.get(key)
            if result is not None:
                self._results.move_to_end(key)
        return result

    def _keep(self, key: tuple[Any, ...] | None, result: dict[str, Any]) -> None:
        if key is None:
            return
        with self._cache_lock:
            self._results[key] = result
            if len(self._results) > _RESULT_CACHE:
                self._results.popitem(last=False)

    # --- sessions -----------------------------------------------------------------------------------

    def start_session(self, names: Sequence[str], options: PlanOptions, client: str = "") -> dict[str, Any]:
        """``POST /v1/sessions``; the session gets a fixed seed so that every worker replays it identically.

        ``client`` (the caller's address) is what the per-client session limit counts.
        """
        objects = self.resolve(names)
        if options.seed is None:
            options = options.replace(seed=secrets.randbits(63))
        session = self.planner(options).start(objects)
        with self._sessions_lock:
            record = self.store.create(objects, options.to_dict(), client)
            self._remember(record.id, record.version, session)
            return self._public(record, session)

    def session(self, session_id: str) -> dict[str, Any]:
        """``GET /v1/sessions/{id}`` (marks the session used)."""
        with self._sessions_lock:
            record = self.store.get(session_id)
            return self._public(record, self._rebuild(record))

    def place(
        self,
        session_id: str,
        name: str,
        height: float | None,
        position: Sequence[float] | None = None,
        quaternion: Sequence[float] | None = None,
    ) -> dict[str, Any]:
        """``POST /v1/sessions/{id}/placed``: apply one placement atomically.

        The pose (where the object went, box frame) is the reported one, else the one the session suggested for
        that object, else none; it is stored with the placement and raises the session's height map.
        """
        mutated = False
        with self._sessions_lock:
            try:
                with self.store.update(session_id) as pending:
                    session = self._rebuild(pending.record)
                    obj = self.resolve_one(name, field="object")
                    if obj not in session.remaining:
                        left = ", ".join(sorted(set(session.remaining))) or "nothing (the session is done)"
                        raise NotInSession(f"object {obj!r} is not left in session {session_id!r}; left: {left}")
                    pose = self._pose(obj, position, quaternion)
                    if pose is None and session.next and session.next[0] == obj:
                        suggested = self._suggestion(pending.record, session)
                        if suggested is not None:
                            pose = {
                                "position": suggested["position"],
                                "quaternion": suggested["quaternion"],
                                "source": "suggested",
                            }
                    chunks_before = len(session.chunks)
                    mutated = True
                    session.placed(obj, height)
                    pending.place(obj, height, pose)
            except BaseException:
                if mutated:  # the cached state may be ahead of the database: rebuild it next time
                    self._live.pop(session_id, None)
                    self._boxes.pop(session_id, None)
                raise
            self._remember(session_id, pending.record.version, session)
            return {
                "next": session.next,
                "remaining": session.remaining,
                "done": session.done,
                "replanned": len(session.chunks) > chunks_before,
                "suggestion": self._suggestion(pending.record, session),
            }

    # --- poses --------------------------------------------------------------------------------------

    def _pose(
        self, obj: str, position: Sequence[float] | None, quaternion: Sequence[float] | None
    ) -> dict[str, Any] | None:
        """A reported pose, checked: both fields or neither, and the object's bounding box in the box."""
        if position is None and quaternion is None:
            return None
        if position is None or quaternion is None:
            missing = "position" if position is None else "quaternion"
            raise InvalidPose(f"{missing}: give both position and quaternion, or neither", field=missing)
        import numpy as np
        from scipy.spatial.transform import Rotation

        from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_WIDTH_M
        from packseq.data.faces import geometry

        rotation = Rotation.from_quat(np.asarray(quaternion, dtype=float)).as_matrix()
        centre = np.asarray(position, dtype=float)
        try:
            g = self.placement.geometry_of(obj) if self.placement is not None else geometry(obj)
            centre = centre + rotation @ np.asarray(g.centre_local_m)
        except UnknownObjectError:
            pass  # an object with no known size: its origin stands for it
        limits = (BOX_WIDTH_M / 2 + POSE_SLACK_M, BOX_LENGTH_M / 2 + POSE_SLACK_M)
        if (
            abs(centre[0]) > limits[0]
            or abs(centre[2]) > limits[1]
            or not (-POSE_SLACK_M <= centre[1] <= BOX_HEIGHT_M + POSE_ABOVE_M)
        ):
            raise InvalidPose(
                f"position: {obj} at {[round(float(v), 4) for v in position]} m puts its centre at "
                f"{[round(float(v), 4) for v in centre]} m, outside the box (|x| <= {limits[0]:.3f}, "
                f"|z| <= {limits[1]:.3f}, {-POSE_SLACK_M:g} <= y <= {BOX_HEIGHT_M + POSE_ABOVE_M:.3f}; box frame, m)"
            )
        return {
            "position": [float(v) for v in position],
            "quaternion": [float(v) for v in quaternion],
            "source": "reported",
        }

    def _box(self, record: SessionRecord) -> Any:
        """The session's box state (placed bounding boxes and height maps), caught up with the record."""
        from packseq.data.heightmap import BoxState, place

        cached = self._boxes.get(record.id)
        version, box = cached if cached is not None and cached[0] <= record.version else (0, BoxState())
        for obj, _, pose in record.placed[version:]:
            if pose is None:
                continue
            try:
                g = self.placement.geometry_of(obj)
            except UnknownObjectError:
                continue
            from scipy.spatial.transform import Rotation

            box.add(place(g, pose["position"], Rotation.from_quat(pose["quaternion"]).as_matrix()))
        self._boxes[record.id] = (record.version, box)
        self._boxes.move_to_end(record.id)
        while len(self._boxes) > self.settings.max_sessions:
            self._boxes.popitem(last=False)
        return box

    def _suggestion(self, record: SessionRecord, session: Any) -> dict[str, Any] | None:
        """``Suggestion.to_json()`` for ``next[0]``, or None (no placement model, nothing left, no size known)."""
        if self.placement is None or not session.next:
            return None
        try:
            found: dict[str, Any] = self.placement.suggest(session.next[0], self._box(record)).to_json()
        except UnknownObjectError:
            return None
        return found

    def delete_session(self, session_id: str) -> None:
        """Forget a session."""
        with self._sessions_lock:
            self._live.pop(session_id, None)
            self._boxes.pop(session_id, None)
            self.store.delete(session_id)

    def session_is_heavy(self, session_id: str) -> bool:
        """Whether requests on this session belong in the thread pool (from this process's cache)."""
        cached = self._live.get(session_id)
        if cached is None:
            return True  # a replay from scratch: unknown cost
        planner = cached[1].planner
        return is_heavy(len(cached[1].remaining) + len(cached[1].history), planner.options)

    def _public(self, record: SessionRecord, session: Any) -> dict[str, Any]:
        """The JSON shape of a session (read under the sessions lock, so it is one consistent state)."""
        return {
            "id": record.id,
            "next": list(session.next),
            "remaining": list(session.remaining),
            "done": bool(session.done),
            "placed": [
                {
                    "object": o,
                    "height": h,
                    "position": None if pose is None else pose["position"],
                    "quaternion": None if pose is None else pose["quaternion"],
                }
                for o, h, pose in record.placed
            ],
            "chunks": [list(c) for c in session.chunks],
            "options": record.options,
            "idle_timeout_s": self.settings.session_idle_s,
            "suggestion": self._suggestion(record, session),
        }

    def _rebuild(self, record: SessionRecord) -> Any:
        """The planning session for a record: from this process's cache, caught up, or replayed."""
        cached = self._live.get(record.id)
        if cached is not None and cached[0] <= record.version:
            version, session = cached
        else:
            options = PlanOptions.from_mapping(record.options, where=f"session {record.id}")
            version, session = 0, self.planner(options).start(list(record.objects))
        for obj, height, _ in record.placed[version:]:
            session.placed(obj, height)
        self._remember(record.id, record.version, session)
        return session

    def _remember(self, session_id: str, version: int, session: Any) -> None:
        self._live[session_id] = (version, session)
        self._live.move_to_end(session_id)
        while len(self._live) > self.settings.max_sessions:
            self._live.popitem(last=False)


def _ms(start: float) -> float:
    return round((time.perf_counter() - start) * 1000.0, 4)
