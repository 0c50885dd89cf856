"""``Client`` and ``AsyncClient`` against a real ``packseq serve`` process: typed answers, the session state
after each placement, null heights, ``stack_height``, and the retry rule (a server that starts late, a
server that drops connections)."""

from __future__ import annotations

import asyncio
import logging
import socket
import threading
from pathlib import Path

import httpx
import pytest

from packseq.client import AsyncClient, CatalogueEntry, Client, Health, ModelInfo, ServiceError, SessionState
from packseq.errors import InputError, SessionError
from packseq.planning.planner import Planner
from tests.fixtures.server_support import OBJECTS, ServerProcess, free_port, make_model, write_model

TOKEN = "process-token"


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_model(tmp_path_factory.mktemp("client") / "model.json")


@pytest.fixture(scope="module")
def server(model_file: Path):
    with ServerProcess("--model", str(model_file), "--token", TOKEN) as process:
        yield process


@pytest.fixture()
def api(server: ServerProcess):
    with Client(server.url, token=TOKEN) as client:
        yield client


def test_typed_answers_keep_dict_reads(api: Client) -> None:
    health = api.health()
    assert isinstance(health, Health) and health.status == "ok" and health["status"] == "ok"
    assert isinstance(health.worker, int) and health.get("worker") == health.worker
    info = api.model()
    assert isinstance(info, ModelInfo)
    assert info.vocabulary == list(make_model().vocabulary) == info["vocabulary"]
    assert info.auth is True and "beam" in info.methods
    assert set(info.keys()) >= {"provenance", "vocabulary", "methods", "defaults", "limits", "auth"}
    assert info.to_dict()["limits"] == info.limits
    objects = api.objects()
    assert all(isinstance(o, CatalogueEntry) for o in objects)
    assert objects[0].key == objects[0]["key"] == "002 masterchef can"
    banana = next(o for o in objects if o.key == "011 banana")
    assert banana.in_model and "banana" in [a.lower() for a in banana.aliases] + [banana.short.lower()]
    with pytest.raises(KeyError):
        info["no such field"]


def test_placed_returns_the_servers_state(api: Client) -> None:
    """After every placement the state equals what GET /v1/sessions/{id} says (placed, options, next)."""
    session = api.start_session(OBJECTS, method="beam", max_length=2, stack_height=0.6)
    assert session.options["stack_height"] == 0.6 and session.options["max_length"] == 2
    assert session.suggestion is None  # the test model has no placement section
    heights = iter([0.1, None, 0.7, 0.2, None, 0.3])
    while not session.done:
        before = session
        session = api.placed(session.id, _alias(session.next[0]), next(heights))
        served = api.get_session(session.id)
        assert (session.placed, session.options) == (served.placed, served.options)
        assert (session.next, session.remaining, session.done) == (served.next, served.remaining, served.done)
        assert session.placed[:-1] == before.placed and session.placed[-1][0] == before.next[0]
    assert [h for _, h in session.placed] == [0.1, None, 0.7, 0.2, None, 0.3]
    api.delete_session(session.id)


def test_null_heights_and_stack_height_drive_replanning(api: Client, server: ServerProcess) -> None:
    model = make_model()
    replanned = {}
    for stack_height, height in [(0.3, 0.5), (0.9, 0.5), (0.3, None)]:
        session = api.start_session(OBJECTS, max_length=None, stack_height=stack_height, seed=3)
        reference = Planner(model, max_length=None, stack_height=stack_height, seed=3).start(OBJECTS)
        assert session.next == reference.next
        obj = session.next[0]
        chunks = len(reference.chunks)
        reference.placed(obj, height)
        state = api.placed(session.id, obj, height)
        assert state.replanned == (len(reference.chunks) > chunks)
        assert state.next == reference.next and state.placed == [(obj, height)]
        replanned[stack_height, height] = state.replanned
        api.delete_session(session.id)
    # the first chunk is longer than one object, so only the placement above stack_height replans
    assert replanned == {(0.3, 0.5): True, (0.9, 0.5): False, (0.3, None): False}


def test_placed_on_a_session_this_client_did_not_start(api: Client, server: ServerProcess) -> None:
    session = api.start_session(OBJECTS, seed=1)
    with Client(server.url, token=TOKEN) as other:
        state = other.placed(session.id, session.next[0], 0.2)  # unknown to `other`: read back
        assert state.placed == [(session.next[0], 0.2)] and state.options == session.options
        moved = other.placed(state.id, state.next[0], None)
    mine = api.placed(session.id, moved.next[0], 0.4)  # `api` missed two placements: read back too
    assert [o for o, _ in mine.placed] == [session.next[0], state.next[0], moved.next[0]]
    assert [h for _, h in mine.placed] == [0.2, None, 0.4]
    api.delete_session(session.id)


def test_poses_are_sent_only_when_given(api: Client) -> None:
    session = api.start_session(["banana", "mug"])
    with pytest.raises(InputError, match="position must be a list of 3 finite numbers"):
        api.placed(session.id, "banana", 0.1, position=[0.0, 0.1])
    with pytest.raises(InputError, match="quaternion must be a list of 4 finite numbers"):
        api.placed(session.id, "banana", 0.1, quaternion=[0, 0, 0, float("nan")])
    with pytest.raises(InputError, match="quaternion") as info:  # a server with poses refuses a non-unit one
        api.placed(session.id, "banana", 0.1, quaternion=[0.0, 0.0, 0.0, 2.0])
    assert info.value.status == 422  # type: ignore[attr-defined]
    state = api.placed(session.id, "banana")  # no pose, no height: what every server accepts
    assert state.placed == [("011 banana", None)]
    api.delete_session(session.id)


def test_async_client_matches_the_sync_client(server: ServerProcess) -> None:
    async def run() -> None:
        async with AsyncClient(server.url, token=TOKEN) as aapi:
            health, info, objects = await asyncio.gather(aapi.health(), aapi.model(), aapi.objects())
            assert isinstance(health, Health) and isinstance(info, ModelInfo) and len(objects) >= 24
            plans = await asyncio.gather(*(aapi.plan(OBJECTS, method="beam", beam_width=w) for w in (1, 2, 5)))
            with Client(server.url, token=TOKEN) as api:
                assert [p.plan for p in plans] == [api.plan(OBJECTS, beam_width=w).plan for w in (1, 2, 5)]
            prediction = await aapi.predict(OBJECTS, max_length=2)
            assert prediction.sequence == Planner(make_model(), max_length=2).predict(OBJECTS)
            session = await aapi.start_session(OBJECTS, stack_height=0.5, seed=2)
            assert isinstance(session, SessionState) and session.options["stack_height"] == 0.5
            while not session.done:
                session = await aapi.placed(session.id, session.next[0], None)
            served = await aapi.get_session(session.id)
            assert session.placed == served.placed and len(served.placed) == len(OBJECTS)
            await aapi.delete_session(session.id)
            with pytest.raises(SessionError, match="unknown session"):
                await aapi.placed(session.id, "banana")

    asyncio.run(run())


# --- retries ---------------------------------------------------------------------------------------------


def _late_server(process: ServerProcess, delay: float) -> threading.Thread:
    def start() -> None:
        threading.Event().wait(delay)
        process.__enter__()

    thread = threading.Thread(target=start, daemon=True)
    thread.start()
    return thread


def test_a_server_that_starts_late_is_retried(model_file: Path, caplog: pytest.LogCaptureFixture) -> None:
    late = ServerProcess("--model", str(model_file))
    caplog.set_level(logging.INFO, logger="packseq.client")
    thread = _late_server(late, 0.3)
    try:
        with Client(late.url, retries=15, backoff=0.1) as api:  # waits up to 51 s in all (5 s at most each)
            assert api.health().status == "ok"
            assert api.start_session(["banana"]).remaining == ["011 banana"]
    finally:
        thread.join(60)
        late.__exit__()
    retries = [r.getMessage() for r in caplog.records if r.name == "packseq.client"]
    assert retries and retries[0].startswith("GET /healthz: ConnectError; retry 1/15 in 0.10 s"), retries


def test_the_async_client_retries_a_late_server(model_file: Path, caplog: pytest.LogCaptureFixture) -> None:
    late = ServerProcess("--model", str(model_file))
    caplog.set_level(logging.INFO, logger="packseq.client")

    async def run() -> list[str]:
        async with AsyncClient(late.url, retries=15, backoff=0.1) as api:
            return (await api.plan(["banana", "cracker box"])).plan

    thread = _late_server(late, 0.3)
    try:
        assert asyncio.run(run()) == Planner(make_model()).plan(["banana", "cracker box"]).plan
    finally:
        thread.join(60)
        late.__exit__()
    assert any("POST /v1/plan: ConnectError; retry 1/15" in r.getMessage() for r in caplog.records)


def test_no_retries_when_asked_and_the_count_is_stated() -> None:
    url = f"http://127.0.0.1:{free_port()}"
    with Client(url, retries=0) as api, pytest.raises(ServiceError) as once:
        api.health()
    assert "ConnectError" in str(once.value) and "attempts" not in str(once.value)
    with Client(url, retries=2, backoff=0.01) as api, pytest.raises(ServiceError, match=r"after 3 attempts"):
        api.plan(["banana"])
    with pytest.raises(InputError, match="retries must be an integer >= 0"):
        Client(url, retries=-1)


class _Dropper:
    """A TCP listener that accepts each connection, reads the request and closes without answering.

    The close may land while the client still writes (a reset) or after (a protocol error): both are drops.
    """

    def __init__(self) -> None:
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}"
        self.sock.settimeout(0.1)
        self.accepted = 0
        self.stopped = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while not self.stopped.is_set():
            try:
                conn, _ = self.sock.accept()
            except TimeoutError:
                continue
            self.accepted += 1
            with conn:
                conn.recv(65536)

    def close(self) -> None:
        self.stopped.set()
        self.thread.join(5)
        self.sock.close()


def test_a_dropped_connection_is_retried_only_for_pure_calls() -> None:
    """plan/predict/GET change nothing, so they are sent again; a placement may have been applied: it is not."""
    dropper = _Dropper()
    try:
        with Client(dropper.url, retries=2, backoff=0.01) as api:
            with pytest.raises(ServiceError, match=r"(RemoteProtocolError|ReadError|WriteError).*after 3 attempts"):
                api.plan(["banana"])
            assert dropper.accepted == 3
            with pytest.raises(ServiceError, match=r"RemoteProtocolError|ReadError|WriteError") as info:
                api.placed("some-session", "banana", 0.2)
            assert "attempts" not in str(info.value) and dropper.accepted == 4
            with pytest.raises(ServiceError):
                api.start_session(["banana"])
            assert dropper.accepted == 5

        async def run() -> None:
            async with AsyncClient(dropper.url, retries=1, backoff=0.01) as aapi:
                with pytest.raises(ServiceError, match="after 2 attempts"):
                    await aapi.get_session("x")
                with pytest.raises(ServiceError):
                    await aapi.answer("1", choice="a")

        asyncio.run(run())
        assert dropper.accepted == 8
    finally:
        dropper.close()


def _alias(key: str) -> str:
    """A spelling other than the canonical key ("003 cracker box" -> "cracker box")."""
    return key.split(" ", 1)[1]


# --- placement poses (CONTRACT.md): the client mirrors whatever the server answers --------------------------


@pytest.fixture(scope="module")
def placement_server(tmp_path_factory: pytest.TempPathFactory):
    """A server on a model file with a placement section, trained on synthetic scenes."""
    import numpy as np

    from packseq.cli.main import main
    from packseq.data.boxframe import BOX_ROTATION_WORLD
    from packseq.data.faces import face_rotation
    from tests.fixtures.factories import write_scene

    root = tmp_path_factory.mktemp("placements")
    up = BOX_ROTATION_WORLD @ face_rotation("+y", 0.0)
    rng = np.random.default_rng(0)
    for p in range(1, 5):
        for s in (1, 2):
            places = [([rng.uniform(-0.5, 0.5), 0.0, rng.uniform(-0.5, 0.5)], up) for _ in range(3)]
            write_scene(root, p, s, order=["003 cracker box", "013 apple", "004 sugar box"], places=places)
    model = root / "model.json"
    assert main(["train", str(root), "-o", str(model), "--families", "none", "--placements", "--json"]) == 0
    with ServerProcess("--model", str(model)) as process:
        yield process


def test_suggestions_and_poses_follow_the_server(placement_server: ServerProcess) -> None:
    """Before the service has placement poses, `.suggestion` is None and a pose is refused (422, extra field);
    once it has them, `.suggestion` is the server's for next[0] and a unit quaternion is accepted."""
    raw = httpx.Client(base_url=placement_server.url)
    with Client(placement_server.url) as api:
        session = api.start_session(["cracker box", "apple", "sugar box"], method="greedy")
        served = raw.get(f"/v1/sessions/{session.id}").json()
        has_poses = "suggestion" in served
        assert session.suggestion == served.get("suggestion") == api.get_session(session.id).suggestion
        if has_poses and session.suggestion is not None:
            assert session.suggestion["object"] == session.next[0]
            assert len(session.suggestion["position"]) == 3 and len(session.suggestion["quaternion"]) == 4
        pose = {"position": [0.05, 0.0, -0.03], "quaternion": [0.0, 0.0, 0.0, 1.0]}
        if has_poses:
            state = api.placed(session.id, session.next[0], 0.1, **pose)
            assert state.suggestion == raw.get(f"/v1/sessions/{session.id}").json().get("suggestion")
        else:
            with pytest.raises(InputError, match="Extra inputs are not permitted") as info:
                api.placed(session.id, session.next[0], 0.1, **pose)
            assert info.value.status == 422  # type: ignore[attr-defined]
        api.delete_session(session.id)
    raw.close()
