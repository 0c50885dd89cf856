"""A Python client for ``packseq serve`` (httpx), one method per route.

    from packseq.client import Client

    with Client("http://127.0.0.1:8000", token="s3cret") as api:
        session = api.start_session(["cracker box", "banana", "mug"])
        while not session.done:
            obj = session.next[0]                     # pack it, measure its height in the box frame
            session = api.placed(session.id, obj, height=0.2)
        api.delete_session(session.id)

A 4xx answer is raised as the packseq error its code stands for in the server's own table
(:data:`packseq.server.errors.ERROR_CODES`: ``UnknownObjectError`` with ``suggestions``, ``SessionNotFound``,
``NotInSession``, ``AlreadyAnsweredError``, ...); every raised error also carries ``status``, ``code`` and
``body`` (the server's ``error`` object). Anything else (5xx, no connection, a body that is not the
service's) is a :class:`ServiceError`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from packseq._extras import require

require("serve", "httpx", feature="packseq.client")
import httpx  # noqa: E402

from packseq.errors import InputError, PackseqError, UnknownObjectError  # noqa: E402
from packseq.server.errors import error_class  # noqa: E402

if TYPE_CHECKING:  # imported when a request is built: `import packseq.client` stays free of numpy and scipy
    from packseq.planning.options import PlanOptions

__all__ = ["Client", "PlanResult", "Prediction", "ServiceError", "SessionState"]


class ServiceError(PackseqError, ConnectionError):
    """The service could not be reached, refused the token, or answered something unexpected."""

    def __init__(self, message: str, *, status: int | None = None, code: str | None = None) -> None:
        self.status = status
        self.code = code
        super().__init__(message)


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
    """One episode as the server last described it (``placed`` and ``options`` only from create/get)."""

    id: str
    next: list[str]
    remaining: list[str]
    done: bool
    placed: list[tuple[str, float]] = field(default_factory=list)
    options: dict[str, Any] = field(default_factory=dict)
    replanned: bool = False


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


class Client:
    """Talks to one packseq server; reuses one connection (use it as a context manager, or call close)."""

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        token: str | None = None,
        *,
        timeout: float = 5.0,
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
        self.base_url = str(self._http.base_url)

    def __repr__(self) -> str:
        return f"Client({self.base_url!r})"

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection (only if this client opened it)."""
        if self._owned:
            self._http.close()

    def _request(self, method: str, path: str, body: dict[str, Any] | None = None) -> Any:
        try:
            response = self._http.request(method, path, json=body)
        except httpx.HTTPError as exc:
            raise ServiceError(f"{method} {self.base_url.rstrip('/')}{path}: {type(exc).__name__}: {exc}") from exc
        if response.status_code >= 400:
            raise _error_from(response)
        if response.status_code == 204 or not response.content:
            return None
        try:
            return response.json()
        except ValueError:
            raise ServiceError(f"{method} {path}: the server answered something that is not JSON") from None

    # --- routes -------------------------------------------------------------------------------------

    def health(self) -> dict[str, Any]:
        """``GET /healthz``."""
        return self._request("GET", "/healthz")

    def model(self) -> dict[str, Any]:
        """``GET /v1/model``: provenance, vocabulary, methods, defaults, limits."""
        return self._request("GET", "/v1/model")

    def objects(self) -> list[dict[str, Any]]:
        """``GET /v1/objects``: the catalogue entries."""
        return self._request("GET", "/v1/objects")["data"]

    def predict(self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any) -> Prediction:
        """``POST /v1/predict``: the next chunk (``options`` and keyword changes as for ``Planner``)."""
        data = self._request("POST", "/v1/predict", _body(objects, options, changes, session=False))
        return Prediction(data["sequence"], data["elapsed_ms"])

    def plan(self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any) -> PlanResult:
        """``POST /v1/plan``: a whole order."""
        data = self._request("POST", "/v1/plan", _body(objects, options, changes, session=False))
        return PlanResult(data["plan"], data["chunks"], data["unreachable"], data["elapsed_ms"])

    def start_session(self, objects: Sequence[str], options: PlanOptions | None = None, **changes: Any) -> SessionState:
        """``POST /v1/sessions``: start an episode (``stack_height`` is a session option)."""
        return _session(self._request("POST", "/v1/sessions", _body(objects, options, changes, session=True)))

    def placed(self, session_id: str, obj: str, height: float) -> SessionState:
        """``POST /v1/sessions/{id}/placed``: report one placement (box-normalised height)."""
        data = self._request("POST", f"/v1/sessions/{session_id}/placed", {"object": obj, "height": float(height)})
        return SessionState(
            session_id, data["next"], data["remaining"], data["done"], replanned=bool(data.get("replanned"))
        )

    def get_session(self, session_id: str) -> SessionState:
        """``GET /v1/sessions/{id}``."""
        return _session(self._request("GET", f"/v1/sessions/{session_id}"))

    def delete_session(self, session_id: str) -> None:
        """``DELETE /v1/sessions/{id}``."""
        self._request("DELETE", f"/v1/sessions/{session_id}")

    # --- study (when the server runs with --study) --------------------------------------------------

    def next_trial(self, study_id: str, **params: Any) -> dict[str, Any]:
        """``GET /v1/studies/{id}/next``: the next trial to show (query parameters as the study API takes)."""
        try:
            response = self._http.get(f"/v1/studies/{study_id}/next", params=params or None)
        except httpx.HTTPError as exc:
            raise ServiceError(f"GET /v1/studies/{study_id}/next: {type(exc).__name__}: {exc}") from exc
        if response.status_code >= 400:
            raise _error_from(response)
        return response.json()

    def answer(self, trial_id: str, **body: Any) -> dict[str, Any] | None:
        """``POST /v1/trials/{id}/answer`` with the fields the study API takes."""
        return self._request("POST", f"/v1/trials/{trial_id}/answer", body)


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


def _session(data: dict[str, Any]) -> SessionState:
    return SessionState(
        data["id"],
        data["next"],
        data["remaining"],
        data["done"],
        [(p["object"], p["height"]) for p in data.get("placed", [])],
        data.get("options", {}),
    )
