"""Python clients for ``packseq serve`` (httpx), one method per route: :class:`Client` and :class:`AsyncClient`.

    from packseq.client import Client

    with Client("http://127.0.0.1:8000", token="s3cret") as api:
        session = api.start_session(["cracker box", "banana", "mug"], stack_height=0.8)
        while not session.done:
            obj = session.next[0]                     # pack it, measure its height in the box frame
            session = api.placed(session.id, obj, height=0.2)   # or height=None: not measured
        api.delete_session(session.id)

:class:`AsyncClient` has the same methods as coroutines (``async with AsyncClient(...) as api:
await api.plan(...)``).

A 4xx answer is raised as the packseq error its code stands for in the server's own table
(:data:`packseq.server.errors.ERROR_CODES`: ``UnknownObjectError`` with ``suggestions``, ``SessionNotFound``,
``NotInSession``, ``AlreadyAnsweredError``, ...); every raised error also carries ``status``, ``code`` and
``body`` (the server's ``error`` object). Anything else (5xx, no connection, a body that is not the
service's) is a :class:`ServiceError`.

Retries: a request that could not even connect (connection refused, connect timeout: nothing reached the
server) is retried for every route, up to ``retries`` times (3 by default) after ``backoff * 2**n`` seconds
(0.2, 0.4, 0.8 s by default; no wait longer than 5 s). A connection dropped after the request was sent is
retried only for calls that change nothing on the server (``GET`` routes, ``predict``, ``plan``); a session
POST or an answer is then raised, since the server may have applied it. Timeouts while waiting for an answer
are never retried.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import math
import threading
import time
from collections import Counter, OrderedDict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from packseq._extras import require

require("serve", "httpx", feature="packseq.client")
import httpx  # noqa: E402

from packseq.errors import InputError, PackseqError, UnknownObjectError  # noqa: E402
from packseq.server.errors import error_class  # noqa: E402

if TYPE_CHECKING:  # imported when a request is built: `import packseq.client` stays free of numpy and scipy
    from packseq.planning.options import PlanOptions

__all__ = [
    "DEFAULT_BACKOFF_S",
    "DEFAULT_RETRIES",
    "AsyncClient",
    "CatalogueEntry",
    "Client",
    "Health",
    "ModelInfo",
    "PlanResult",
    "Prediction",
    "ServiceError",
    "SessionState",
]

DEFAULT_RETRIES = 3
"""Retries of a request that failed to connect (or, for calls that change nothing, lost its connection)."""
DEFAULT_BACKOFF_S = 0.2
"""First retry delay; each further retry waits twice as long (0.2, 0.4, 0.8 s: 1.4 s in all by default)."""
_MAX_DELAY_S = 5.0
"""No single wait between retries is longer than this, however many retries are asked for."""

logger = logging.getLogger("packseq.client")

_NOT_SENT = (httpx.ConnectError, httpx.ConnectTimeout, httpx.PoolTimeout)
"""Failures before the request left: safe to retry for every route."""
_DROPPED = (httpx.ReadError, httpx.WriteError, httpx.RemoteProtocolError)
"""The connection broke mid-request: the server may have acted on it, so retried only for pure calls."""


class ServiceError(PackseqError, ConnectionError):
    """The service could not be reached, refused the token, or answered something unexpected."""

    def __init__(self, message: str, *, status: int | None = None, code: str | None = None) -> None:
        self.status = status
        self.code = code
        super().__init__(message)


# --- answers ---------------------------------------------------------------------------------------------


class _Record:
    """Dict-style reads (``info["vocabulary"]``, ``.get``, ``.keys``) on an answer dataclass.

    These answers were plain dicts before they were typed; scripts that index them keep working. Fields
    a newer server adds are kept in ``extra`` and readable the same way.
    """

    extra: dict[str, Any]

    @classmethod
    def _from_json(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            raise TypeError(f"expected an object, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls) if f.name != "extra"}  # type: ignore[arg-type]
        missing = names - set(data)
        if missing:
            raise KeyError(", ".join(sorted(missing)))
        known = {k: v for k, v in data.items() if k in names}
        return cls(**known, extra={k: v for k, v in data.items() if k not in names})  # type: ignore[call-arg]

    def to_dict(self) -> dict[str, Any]:
        """The answer as the server sent it."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "extra"}  # type: ignore[arg-type]
        return {**out, **self.extra}

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def __contains__(self, key: object) -> bool:
        return key in self.to_dict()

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_dict())

    def get(self, key: str, default: Any = None) -> Any:
        """As ``dict.get``."""
        return self.to_dict().get(key, default)

    def keys(self) -> list[str]:
        """As ``dict.keys``."""
        return list(self.to_dict())


@dataclass(frozen=True)
class Health(_Record):
    """``GET /healthz``."""

    status: str
    version: str
    worker: int
    """Process id of the worker that answered."""
    extra: dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass(frozen=True)
class ModelInfo(_Record):
    """``GET /v1/model``: what the server serves and what requests may ask for."""

    provenance: dict[str, Any]
    vocabulary: list[str]
    names: str
    training: dict[str, Any]
    methods: list[str]
    defaults: dict[str, Any]
    limits: dict[str, Any]
    auth: bool
    extra: dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass(frozen=True)
class CatalogueEntry(_Record):
    """One entry of ``GET /v1/objects``."""

    key: str
    ycb: str
    name: str
    short: str
    aliases: list[str]
    in_model: bool
    extra: dict[str, Any] = field(default_factory=dict, repr=False)


@dataclass(frozen=True)
class Prediction:
    """``POST /v1/predict``."""

    sequence: list[str]
    elapsed_ms: float


@dataclass(frozen=True)
class PlanResult:
    """``POST /v1/plan``."""

    plan: list[str]
    chunks: list[list[str]]
    unreachable: list[str]
    elapsed_ms: float


@dataclass(frozen=True)
class SessionState:
    """One episode: what to pack next, what is left, and what was placed so far (canonical keys).

    ``placed`` and ``options`` are the server's: from ``start_session``/``get_session`` as answered, and
    after ``placed`` as this client last saw them plus the placement just made (the client reads the
    session back when it has not seen it before or another client moved it on in between).
    ``suggestion`` is the server's placement pose for ``next[0]`` (``Suggestion.to_json()``: ``object``,
    ``position``, ``quaternion``, ``face``, ``height``, ``feasible``), or None when the model has no
    placement section, nothing is left, or the server predates poses.
    """

    id: str
    next: list[str]
    remaining: list[str]
    done: bool
    placed: list[tuple[str, float | None]] = field(default_factory=list)
    options: dict[str, Any] = field(default_factory=dict)
    replanned: bool = False
    suggestion: dict[str, Any] | None = None


# --- requests --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Call:
    method: str
    path: str
    body: dict[str, Any] | None = None
    params: dict[str, Any] | None = None
    pure: bool = False
    """Changes nothing on the server: retried even when the connection dropped mid-request."""


def _error_from(response: httpx.Response) -> PackseqError:
    """The packseq error a non-2xx response stands for (the class is looked up by code in the server's table)."""
    status = response.status_code
    try:
        body = response.json()["error"]
        code, message = str(body["code"]), str(body["message"])
    except Exception:
        text = response.text[:200]
        return ServiceError(f"{response.request.method} {response.request.url}: HTTP {status}: {text}", status=status)
    cls = error_class(code) if status < 500 and status not in (401, 403) else None
    exc: PackseqError
    if cls is None:
        exc = ServiceError(f"HTTP {status} {code}: {message}", status=status, code=code)
    elif issubclass(cls, UnknownObjectError):
        exc = cls(str(body.get("name", "?")), body.get("suggestions") or ())
    else:
        exc = cls(message, **{k: body[k] for k in ("session_id", "limit") if k in body})
        if "field" in body:
            exc.field = body["field"]  # type: ignore[attr-defined]
    exc.status = status  # type: ignore[attr-defined]
    exc.code = code  # type: ignore[attr-defined]
    exc.body = body  # type: ignore[attr-defined]
    return exc


def _decoded(call: _Call, response: httpx.Response) -> Any:
    if response.status_code >= 400:
        raise _error_from(response)
    if response.status_code == 204 or not response.content:
        return None
    try:
        return response.json()
    except ValueError:
        raise ServiceError(f"{call.method} {call.path}: the server answered something that is not JSON") from None


def _parsed(call: _Call, parse: Any, data: Any) -> Any:
    """``parse(data)``, with an answer of the wrong shape reported as a :class:`ServiceError`."""
    try:
        return parse(data)
    except (KeyError, TypeError, ValueError) as exc:
        raise ServiceError(f"{call.method} {call.path}: unexpected answer ({type(exc).__name__}: {exc})") from None


class _Routes:
    """What both clients share: settings, request bodies, answer parsing, the retry rule, the session cache."""

    MAX_KNOWN_SESSIONS: ClassVar[int] = 1024
    """Sessions whose state the client remembers (to fill ``placed``/``options`` after a placement)."""

    def _setup(self, base_url: str, retries: int, backoff: float) -> None:
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise InputError(f"retries must be an integer >= 0, got {retries!r}")
        if not isinstance(backoff, int | float) or not math.isfinite(backoff) or backoff < 0:
            raise InputError(f"backoff must be a number of seconds >= 0, got {backoff!r}")
        self.base_url = base_url
        self.retries = retries
        self.backoff = float(backoff)
        self._known: OrderedDict[str, SessionState] = OrderedDict()
        self._known_lock = threading.Lock()  # a Client may be shared by threads, as its httpx.Client can

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.base_url!r})"

    def _retry_delay(self, call: _Call, exc: httpx.HTTPError, attempt: int) -> float | None:
        """Seconds to wait before retrying ``call`` after ``exc`` on try ``attempt`` (0-based), or None."""
        if attempt >= self.retries:
            return None
        if not (isinstance(exc, _NOT_SENT) or (call.pure and isinstance(exc, _DROPPED))):
            return None
        delay = min(self.backoff * 2**attempt, _MAX_DELAY_S)
        name = type(exc).__name__
        logger.info("%s %s: %s; retry %d/%d in %.2f s", call.method, call.path, name, attempt + 1, self.retries, delay)
        return delay

    def _failed(self, call: _Call, exc: httpx.HTTPError, attempts: int) -> ServiceError:
        tries = f" (after {attempts} attempts)" if attempts > 1 else ""
        message = f"{call.method} {self.base_url.rstrip('/')}{call.path}: {type(exc).__name__}: {exc}{tries}"
        return ServiceError(message)

    # --- calls and answers, one pair per route --------------------------------------------------------

    @staticmethod
    def _objects_call(
        objects: Sequence[str], options: PlanOptions | None, changes: dict[str, Any], route: str
    ) -> _Call:
        session = route == "/v1/sessions"
        return _Call("POST", route, _body(objects, options, changes, session=session), pure=not session)

    def _remember(self, state: SessionState) -> SessionState:
        with self._known_lock:
            self._known[state.id] = state
            self._known.move_to_end(state.id)
            while len(self._known) > self.MAX_KNOWN_SESSIONS:
                self._known.popitem(last=False)
        return state

    def _forget(self, session_id: str) -> None:
        with self._known_lock:
            self._known.pop(session_id, None)

    def _session_from(self, data: Any) -> SessionState:
        return self._remember(_session(data))

    @staticmethod
    def _placed_call(
        session_id: str,
        obj: str,
        height: float | None,
        position: Sequence[float] | None,
        quaternion: Sequence[float] | None,
    ) -> _Call:
        if not isinstance(obj, str):
            raise InputError(f"object must be a name (a string), got {obj!r}")
        body: dict[str, Any] = {"object": obj, "height": _number_or_none(height, "height")}
        if position is not None:
            body["position"] = _vector(position, 3, "position")
        if quaternion is not None:
            body["quaternion"] = _vector(quaternion, 4, "quaternion")
        return _Call("POST", f"/v1/sessions/{session_id}/placed", body)

    def _after_placed(self, session_id: str, height: float | None, data: Any) -> SessionState | None:
        """The state after a placement from the last state seen, or None if it must be read back."""
        with self._known_lock:
            before = self._known.get(session_id)
        if before is None:
            return None
        left = Counter(before.remaining)
        left.subtract(Counter(data["remaining"]))
        gone = [key for key, n in left.items() for _ in range(n) if n > 0]
        if len(gone) != 1 or any(n < 0 for n in left.values()):
            return None  # another client placed something in between: read the session back
        return self._remember(
            SessionState(
                session_id,
                list(data["next"]),
                list(data["remaining"]),
                bool(data["done"]),
                [*before.placed, (gone[0], None if height is None else float(height))],
                before.options,
                replanned=bool(data.get("replanned")),
                suggestion=data.get("suggestion"),
            )
        )

    @staticmethod
    def _with_reply(state: SessionState, data: Any) -> SessionState:
        """A session read back after a placement, with what only the placement's answer says."""
        return dataclasses.replace(state, replanned=bool(data.get("replanned")))


class Client(_Routes):
    """Talks to one packseq server; reuses one connection (use it as a context manager, or call close).

    ``http``: an ``httpx.Client`` to use instead (e.g. a starlette ``TestClient``); ``retries``/``backoff``:
    see the module docstring (``retries=0`` turns retrying off).
    """

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        token: str | None = None,
        *,
        timeout: float = 5.0,
        retries: int = DEFAULT_RETRIES,
        backoff: float = DEFAULT_BACKOFF_S,
        http: httpx.Client | None = None,
    ) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        if http is None:
            self._http = httpx.Client(base_url=base_url, timeout=timeout, headers=headers)
            self._owned = True
        else:  # e.g. a starlette TestClient
            http.headers.update(headers)
            self._http = http
            self._owned = False
        self._setup(str(self._http.base_url), retries, backoff)

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection (only if this client opened it)."""
        if self._owned:
            self._http.close()

    def _send(self, call: _Call) -> Any:
        attempt = 0
        while True:
            try:
                response = self._http.request(call.method, call.path, json=call.body, params=call.params)
            except httpx.HTTPError as exc:
                delay = self._retry_delay(call, exc, attempt)
                if delay is None:
                    raise self._failed(call, exc, attempt + 1) from exc
                time.sleep(delay)
                attempt += 1
                continue
            return _decoded(call, response)

    def _get(self, call: _Call, parse: Any) -> Any:
        return _parsed(call, parse, self._send(call))

    # --- routes -------------------------------------------------------------------------------------

    def health(self) -> Health:
        """``GET /healthz``."""
        return self._get(_Call("GET", "/healthz", pure=True), Health._from_json)

    def model(self) -> ModelInfo:
        """``GET /v1/model``: provenance, vocabulary, methods, defaults, limits."""
        return self._get(_Call("GET", "/v1/model", pure=True), ModelInfo._from_json)

    def objects(self) -> list[CatalogueEntry]:
        """``GET /v1/objects``: the catalogue entries."""
        return self._get(_Call("GET", "/v1/objects", pure=True), _catalogue)

    def predict(self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any) -> Prediction:
        """``POST /v1/predict``: the next chunk (``options`` and keyword changes as for ``Planner``)."""
        return self._get(self._objects_call(objects, options, changes, "/v1/predict"), _prediction)

    def plan(self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any) -> PlanResult:
        """``POST /v1/plan``: a whole order."""
        return self._get(self._objects_call(objects, options, changes, "/v1/plan"), _plan)

    def start_session(self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any) -> SessionState:
        """``POST /v1/sessions``: start an episode (``stack_height=`` and every ``PlanOptions`` field as keywords)."""
        return self._get(self._objects_call(objects, options, changes, "/v1/sessions"), self._session_from)

    def placed(
        self,
        session_id: str,
        obj: str,
        height: float | None = None,
        *,
        position: Sequence[float] | None = None,
        quaternion: Sequence[float] | None = None,
    ) -> SessionState:
        """``POST /v1/sessions/{id}/placed``: report one placement.

        ``height``: box-normalised (0 floor, 1 rim) or None (not measured: no stack detection for it);
        ``position`` ``[x, y, z]`` (box frame, m) and ``quaternion`` ``[x, y, z, w]``: where it went, sent
        only when given (servers without placement poses refuse them).
        """
        call = self._placed_call(session_id, obj, height, position, quaternion)
        data = self._send(call)
        state = _parsed(call, lambda d: self._after_placed(session_id, height, d), data)
        return state if state is not None else self._with_reply(self.get_session(session_id), data)

    def get_session(self, session_id: str) -> SessionState:
        """``GET /v1/sessions/{id}``."""
        return self._get(_Call("GET", f"/v1/sessions/{session_id}", pure=True), self._session_from)

    def delete_session(self, session_id: str) -> None:
        """``DELETE /v1/sessions/{id}``."""
        self._forget(session_id)
        self._send(_Call("DELETE", f"/v1/sessions/{session_id}"))

    # --- study (when the server runs with --study) --------------------------------------------------

    def next_trial(self, study_id: str, **params: Any) -> dict[str, Any]:
        """``GET /v1/studies/{id}/next``: the next trial to show (query parameters as the study API takes)."""
        return self._send(_Call("GET", f"/v1/studies/{study_id}/next", params=params or None, pure=True))

    def answer(self, trial_id: str, **body: Any) -> dict[str, Any] | None:
        """``POST /v1/trials/{id}/answer`` with the fields the study API takes."""
        return self._send(_Call("POST", f"/v1/trials/{trial_id}/answer", body))


class AsyncClient(_Routes):
    """:class:`Client`'s methods as coroutines over one ``httpx.AsyncClient`` (``async with``, or ``await close()``)."""

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        token: str | None = None,
        *,
        timeout: float = 5.0,
        retries: int = DEFAULT_RETRIES,
        backoff: float = DEFAULT_BACKOFF_S,
        http: httpx.AsyncClient | None = None,
    ) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        if http is None:
            self._http = httpx.AsyncClient(base_url=base_url, timeout=timeout, headers=headers)
            self._owned = True
        else:  # e.g. httpx.AsyncClient(transport=httpx.ASGITransport(app))
            http.headers.update(headers)
            self._http = http
            self._owned = False
        self._setup(str(self._http.base_url), retries, backoff)

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def close(self) -> None:
        """Close the connections (only if this client opened them)."""
        if self._owned:
            await self._http.aclose()

    async def _send(self, call: _Call) -> Any:
        attempt = 0
        while True:
            try:
                response = await self._http.request(call.method, call.path, json=call.body, params=call.params)
            except httpx.HTTPError as exc:
                delay = self._retry_delay(call, exc, attempt)
                if delay is None:
                    raise self._failed(call, exc, attempt + 1) from exc
                await asyncio.sleep(delay)
                attempt += 1
                continue
            return _decoded(call, response)

    async def _get(self, call: _Call, parse: Any) -> Any:
        return _parsed(call, parse, await self._send(call))

    # --- routes (as Client's) -----------------------------------------------------------------------

    async def health(self) -> Health:
        """``GET /healthz``."""
        return await self._get(_Call("GET", "/healthz", pure=True), Health._from_json)

    async def model(self) -> ModelInfo:
        """``GET /v1/model``: provenance, vocabulary, methods, defaults, limits."""
        return await self._get(_Call("GET", "/v1/model", pure=True), ModelInfo._from_json)

    async def objects(self) -> list[CatalogueEntry]:
        """``GET /v1/objects``: the catalogue entries."""
        return await self._get(_Call("GET", "/v1/objects", pure=True), _catalogue)

    async def predict(self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any) -> Prediction:
        """``POST /v1/predict``: the next chunk (``options`` and keyword changes as for ``Planner``)."""
        return await self._get(self._objects_call(objects, options, changes, "/v1/predict"), _prediction)

    async def plan(self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any) -> PlanResult:
        """``POST /v1/plan``: a whole order."""
        return await self._get(self._objects_call(objects, options, changes, "/v1/plan"), _plan)

    async def start_session(
        self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any
    ) -> SessionState:
        """``POST /v1/sessions``: start an episode (``stack_height=`` and every ``PlanOptions`` field as keywords)."""
        return await self._get(self._objects_call(objects, options, changes, "/v1/sessions"), self._session_from)

    async def placed(
        self,
        session_id: str,
        obj: str,
        height: float | None = None,
        *,
        position: Sequence[float] | None = None,
        quaternion: Sequence[float] | None = None,
    ) -> SessionState:
        """``POST /v1/sessions/{id}/placed``: report one placement (as :meth:`Client.placed`)."""
        call = self._placed_call(session_id, obj, height, position, quaternion)
        data = await self._send(call)
        state = _parsed(call, lambda d: self._after_placed(session_id, height, d), data)
        return state if state is not None else self._with_reply(await self.get_session(session_id), data)

    async def get_session(self, session_id: str) -> SessionState:
        """``GET /v1/sessions/{id}``."""
        return await self._get(_Call("GET", f"/v1/sessions/{session_id}", pure=True), self._session_from)

    async def delete_session(self, session_id: str) -> None:
        """``DELETE /v1/sessions/{id}``."""
        self._forget(session_id)
        await self._send(_Call("DELETE", f"/v1/sessions/{session_id}"))

    async def next_trial(self, study_id: str, **params: Any) -> dict[str, Any]:
        """``GET /v1/studies/{id}/next``: the next trial to show."""
        return await self._send(_Call("GET", f"/v1/studies/{study_id}/next", params=params or None, pure=True))

    async def answer(self, trial_id: str, **body: Any) -> dict[str, Any] | None:
        """``POST /v1/trials/{id}/answer`` with the fields the study API takes."""
        return await self._send(_Call("POST", f"/v1/trials/{trial_id}/answer", body))


# --- bodies and answers ----------------------------------------------------------------------------------

_SESSION_ONLY = ("stack_height",)
"""PlanOptions fields only ``/v1/sessions`` takes (stack detection needs placements)."""


def _body(
    objects: Sequence[str], options: PlanOptions | None, changes: dict[str, Any], *, session: bool
) -> dict[str, Any]:
    """The request body: the objects and every option, checked here by PlanOptions before anything is sent."""
    from packseq.planning.options import PlanOptions

    if isinstance(objects, str):
        raise InputError(f"objects must be a list of names, not the string {objects!r}")
    options = options or PlanOptions()
    if changes:
        options = options.replace(**changes)
    if not session and set(changes) & set(_SESSION_ONLY):
        raise InputError("stack_height is an option of sessions (start_session), not of predict or plan")
    body = options.to_dict()
    if not session:
        for name in _SESSION_ONLY:
            body.pop(name)
    return {"objects": list(objects), **body}


def _number_or_none(value: Any, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{name} must be a finite number or None, got {value!r}")
    return float(value)


def _vector(value: Any, n: int, name: str) -> list[float]:
    numbers = isinstance(value, Sequence) and not isinstance(value, str | bytes) and len(value) == n
    if not numbers or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) for v in value):
        raise InputError(f"{name} must be a list of {n} finite numbers, got {value!r}")
    return [float(v) for v in value]


def _prediction(data: Any) -> Prediction:
    return Prediction(data["sequence"], data["elapsed_ms"])


def _plan(data: Any) -> PlanResult:
    return PlanResult(data["plan"], data["chunks"], data["unreachable"], data["elapsed_ms"])


def _catalogue(data: Any) -> list[CatalogueEntry]:
    return [CatalogueEntry._from_json(entry) for entry in data["data"]]


def _session(data: Any) -> SessionState:
    return SessionState(
        data["id"],
        data["next"],
        data["remaining"],
        data["done"],
        [(p["object"], p["height"]) for p in data.get("placed", [])],
        data.get("options", {}),
        suggestion=data.get("suggestion"),
    )
