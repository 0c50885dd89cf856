"""Sessions carry placement poses (/work CONTRACT, docs/placements.md): a real `packseq serve` with a model file
trained with `--placements`, on the SQLite store and on Redis."""

from __future__ import annotations

import math
from pathlib import Path

import httpx
import numpy as np
import pytest

from packseq.cli.main import main
from packseq.data.boxframe import BOX_HEIGHT_M, BOX_LENGTH_M, BOX_ROTATION_WORLD, BOX_WIDTH_M
from packseq.data.faces import face_rotation
from tests.fixtures.factories import write_scene
from tests.fixtures.server_support import ServerProcess

ORDER = ["003 cracker box", "004 sugar box", "025 mug", "013 apple", "011 banana"]
UP = BOX_ROTATION_WORLD @ face_rotation("+y", 0.0)
HTTP = httpx.Client(timeout=60.0)
"""Generous timeouts: the first suggestion of a fresh server imports scipy, and CI machines may be busy."""


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model trained with --placements on synthetic people who pack five objects along the box."""
    root = tmp_path_factory.mktemp("poses")
    rng = np.random.default_rng(3)
    for p in range(1, 7):
        for s in (1, 2):
            places = [([-0.7 + 0.35 * k + rng.normal(0, 0.03), 0.0, rng.normal(0, 0.2)], UP) for k in range(5)]
            write_scene(root, p, s, order=ORDER, places=places)
    out = root / "model.json"
    assert main(["train", str(root), "-o", str(out), "--families", "none", "--placements"]) == 0
    return out


@pytest.fixture(scope="module")
def sqlite_server(model_file: Path, tmp_path_factory: pytest.TempPathFactory):
    db = tmp_path_factory.mktemp("db") / "sessions.sqlite"
    with ServerProcess("--model", str(model_file), "--session-db", str(db)) as server:
        yield server


def _start(url: str) -> dict:
    r = HTTP.post(f"{url}/v1/sessions", json={"objects": ORDER, "method": "greedy"})
    assert r.status_code == 201, r.text
    return r.json()


def _check_suggestion(s: dict, obj: str) -> None:
    assert s["object"] == obj and s["feasible"] is True
    x, _, z = s["position"]
    assert abs(x) <= BOX_WIDTH_M / 2 + 0.2 and abs(z) <= BOX_LENGTH_M / 2 + 0.2  # mesh origin, near the box
    assert math.isclose(math.fsum(v * v for v in s["quaternion"]), 1.0, abs_tol=1e-4)
    assert 0 < s["height"] <= BOX_HEIGHT_M + 0.1


def _episode(url: str) -> None:
    body = _start(url)
    sid = body["id"]
    _check_suggestion(body["suggestion"], body["next"][0])
    assert HTTP.get(f"{url}/v1/sessions/{sid}").json()["suggestion"] == body["suggestion"]

    # 1. no pose: the service assumes its suggestion, and says so in the session's record
    first = body["suggestion"]
    r = HTTP.post(f"{url}/v1/sessions/{sid}/placed", json={"object": first["object"]})
    assert r.status_code == 200, r.text
    after_first = r.json()
    state = HTTP.get(f"{url}/v1/sessions/{sid}").json()
    assert state["placed"][0]["position"] == first["position"]
    assert state["placed"][0]["quaternion"] == first["quaternion"]
    _check_suggestion(after_first["suggestion"], after_first["next"][0])

    # 2. a reported pose: where the suggestion says the next object should go, it now goes on top of it
    nxt = after_first["suggestion"]
    reported = [nxt["position"][0], nxt["position"][1], nxt["position"][2]]
    r = HTTP.post(
        f"{url}/v1/sessions/{sid}/placed",
        json={"object": nxt["object"], "height": 0.2, "position": reported, "quaternion": nxt["quaternion"]},
    )
    assert r.status_code == 200, r.text
    state = HTTP.get(f"{url}/v1/sessions/{sid}").json()
    assert state["placed"][1]["position"] == reported
    third = r.json()["suggestion"]
    # the height map holds both objects: the fill height after the third is at least the second's top
    assert third["height"] >= nxt["height"] - 1e-6

    # the box state really follows the reported pose: the same object reported elsewhere changes the next pose
    other = _start(url)
    HTTP.post(f"{url}/v1/sessions/{other['id']}/placed", json={"object": first["object"]}).raise_for_status()
    # 12 cm along the width towards (and past) the middle: the centre, not only the mesh origin, stays inside
    shift = -0.12 if nxt["position"][0] > 0 else 0.12
    moved = [nxt["position"][0] + shift, *nxt["position"][1:]]
    r2 = HTTP.post(
        f"{url}/v1/sessions/{other['id']}/placed",
        json={"object": nxt["object"], "position": moved, "quaternion": nxt["quaternion"]},
    )
    assert r2.status_code == 200, r2.text
    assert r2.json()["next"][:1] == r.json()["next"][:1]
    assert r2.json()["suggestion"] != third

    # 3. bad poses: 422 naming the field, nothing written
    obj = r.json()["next"][0]
    for bad, field in (
        ('"position": [0.0, 0.0, 0.0], "quaternion": [0.0, 0.0, 0.0, 2.0]', "quaternion"),
        ('"position": [0.0, 0.0], "quaternion": [0.0, 0.0, 0.0, 1.0]', "position"),
        ('"position": [0.0, 0.0, NaN], "quaternion": [0.0, 0.0, 0.0, 1.0]', "position"),
        ('"position": [0.9, 0.0, 0.0], "quaternion": [0.0, 0.0, 0.0, 1.0]', "position"),
        ('"position": [0.0, 0.05, 0.0]', "quaternion"),
    ):
        resp = HTTP.post(
            f"{url}/v1/sessions/{sid}/placed",
            content=("{" + f'"object": "{obj}", {bad}' + "}").encode(),
            headers={"content-type": "application/json"},
        )
        assert resp.status_code in (400, 422), (bad, resp.text)
        assert field in resp.text, (bad, resp.text)
    assert len(HTTP.get(f"{url}/v1/sessions/{sid}").json()["placed"]) == 2

    # 4. an unknown object is refused by name
    resp = HTTP.post(f"{url}/v1/sessions/{sid}/placed", json={"object": "spaceship", "position": [0, 0, 0]})
    assert resp.status_code == 422 and "spaceship" in resp.text


def test_sessions_carry_poses_sqlite(sqlite_server) -> None:
    _episode(sqlite_server.url)


def test_poses_survive_a_restart(model_file: Path, tmp_path: Path) -> None:
    """The SQLite file keeps the reported poses: a new server rebuilds the same box and suggests the same pose."""
    db = tmp_path / "s.sqlite"
    with ServerProcess("--model", str(model_file), "--session-db", str(db)) as a:
        body = _start(a.url)
        pose = {"position": [0.05, 0.0, 0.02], "quaternion": body["suggestion"]["quaternion"]}
        r = HTTP.post(f"{a.url}/v1/sessions/{body['id']}/placed", json={"object": body["next"][0], **pose})
        assert r.status_code == 200, r.text
        before = r.json()["suggestion"]
    with ServerProcess("--model", str(model_file), "--session-db", str(db)) as b:
        state = HTTP.get(f"{b.url}/v1/sessions/{body['id']}").json()
        assert state["placed"][0]["position"] == pose["position"]
        assert state["suggestion"] == before


def test_model_without_placements_suggests_nothing(tmp_path: Path) -> None:
    from packseq.modelfile import save_model
    from tests.fixtures.server_support import make_model

    path = save_model(make_model(), tmp_path / "plain.json")
    with ServerProcess("--model", str(path)) as server:
        body = HTTP.post(f"{server.url}/v1/sessions", json={"objects": ["cracker box", "banana"]}).json()
        assert body["suggestion"] is None
        r = HTTP.post(
            f"{server.url}/v1/sessions/{body['id']}/placed",
            json={"object": body["next"][0], "position": [0.0, 0.02, 0.0], "quaternion": [0.0, 0.0, 0.0, 1.0]},
        )
        assert r.status_code == 200 and r.json()["suggestion"] is None
        assert HTTP.get(f"{server.url}/v1/sessions/{body['id']}").json()["placed"][0]["position"] == [0.0, 0.02, 0.0]


def test_sessions_carry_poses_redis(model_file: Path) -> None:
    pytest.importorskip("redis")
    from tests.fixtures.redis_support import RedisProcess

    redis = RedisProcess().start()
    try:
        args = ("--model", str(model_file), "--sessions", redis.url)
        with ServerProcess(*args) as a, ServerProcess(*args) as b:
            _episode(a.url)
            # a pose reported to one server is in the box state the other one suggests on
            body = _start(a.url)
            pose = {"position": [0.04, 0.0, -0.03], "quaternion": body["suggestion"]["quaternion"]}
            r = HTTP.post(f"{a.url}/v1/sessions/{body['id']}/placed", json={"object": body["next"][0], **pose})
            assert r.status_code == 200, r.text
            state = HTTP.get(f"{b.url}/v1/sessions/{body['id']}").json()
            assert state["placed"][0]["position"] == pose["position"]
            assert state["suggestion"] == r.json()["suggestion"]
    finally:
        redis.close()
