"""The study routes, on a bare FastAPI app and mounted by the server's app factory."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from fastapi.testclient import TestClient

from packseq.errors import PackseqError
from packseq.server.errors import status_and_code
from packseq.server.routes.study import create_router
from packseq.study import StudyStore
from tests.fixtures.study_support import make_study


@pytest.fixture
def db(tmp_path: Path, data: tuple[Path, Path]) -> Path:
    path = tmp_path / "lab-1.db"
    make_study(path, *data)
    return path


def bare_app(db: Path) -> FastAPI:
    """The router alone, with a minimal error handler reading the server's one status/code table."""
    app = FastAPI()

    @app.exception_handler(PackseqError)
    async def handler(request: Request, exc: PackseqError) -> JSONResponse:
        status, code = status_and_code(exc)
        return JSONResponse({"error": {"code": code, "message": str(exc)}}, status)

    app.include_router(create_router(db))
    return app


@pytest.fixture
def client(db: Path) -> TestClient:
    with TestClient(bare_app(db)) as c:
        yield c


def test_list_and_status(client: TestClient) -> None:
    listing = client.get("/v1/studies").json()
    assert listing["count"] == 1 and listing["data"][0]["id"] == "lab-1" and listing["data"][0]["trials"] == 16
    status = client.get("/v1/studies/lab-1/status").json()
    assert status["trials"] == 16 and status["answered"] == 0
    assert "conditions" not in status  # per-condition numbers would unblind the experimenter


def test_next_answer_flow(client: TestClient, db: Path) -> None:
    first = client.get("/v1/studies/lab-1/next", params={"participant": "P1"})
    assert first.status_code == 200
    body = first.json()
    assert set(body) >= {"trial_id", "objects", "order"} and "condition" not in body
    assert sorted(body["order"]) == body["objects"]
    again = client.get("/v1/studies/lab-1/next", params={"participant": "P1"}).json()
    assert again["trial_id"] == body["trial_id"] and again["resumed"]

    url = f"/v1/trials/{body['trial_id']}/answer"
    ok = client.post(url, json={"judgement": "human", "participant": "P1"})
    assert ok.status_code == 200 and ok.json()["judgement"] == "human" and ok.json()["revision"] == 1
    assert StudyStore(db).trial(body["trial_id"])["judgement"] == "human"  # committed before the 200

    twice = client.post(url, json={"judgement": "computer", "participant": "P1"})
    assert twice.status_code == 409 and twice.json()["error"]["code"] == "already_answered"
    unnamed = client.post(url, json={"answer": "computer", "amend": True})
    assert unnamed.status_code == 409 and unnamed.json()["error"]["code"] == "handed_to_other"
    assert '"participant": "P1"' in unnamed.json()["error"]["message"]
    amended = client.post(url, json={"answer": "computer", "participant": "P1", "amend": True})
    assert amended.status_code == 200 and amended.json()["revision"] == 2 and amended.json()["amended"]
    assert StudyStore(db).export()["audit"][0]["judgement"] == "human"

    following = client.get("/v1/studies/lab-1/next", params={"participant": "P1"}).json()
    assert following["trial_id"] != body["trial_id"]


@pytest.mark.parametrize(
    ("method", "url", "payload", "status", "code"),
    [
        ("get", "/v1/studies/nope/next", None, 404, "unknown_study"),
        ("post", "/v1/trials/999/answer", {"judgement": "human"}, 404, "unknown_trial"),
        ("post", "/v1/trials/3/answer", {"judgement": "human"}, 409, "not_handed_out"),
        ("post", "/v1/trials/3/release", None, 409, "not_handed_out"),
    ],
)
def test_errors(client: TestClient, method: str, url: str, payload: dict | None, status: int, code: str) -> None:
    response = client.request(method.upper(), url, json=payload)
    assert response.status_code == status
    assert response.json()["error"]["code"] == code


def test_bad_bodies(client: TestClient) -> None:
    trial = client.get("/v1/studies/lab-1/next").json()["trial_id"]
    assert client.post(f"/v1/trials/{trial}/answer", json={"judgement": "robot"}).status_code == 422
    assert client.post(f"/v1/trials/{trial}/answer", json={"judgement": "human", "x": 1}).status_code == 422
    form = client.post(f"/v1/trials/{trial}/answer", content="judgement=human", headers={"Content-Type": "text/plain"})
    assert form.status_code == 415 and form.json()["error"]["code"] == "unsupported_media_type"
    other = client.get("/v1/studies/lab-1/next", params={"participant": "P2"}).json()["trial_id"]
    wrong = client.post(f"/v1/trials/{other}/answer", json={"judgement": "human", "participant": "P3"})
    assert wrong.status_code == 409 and wrong.json()["error"]["code"] == "handed_to_other"


def test_release_route(client: TestClient) -> None:
    trial = client.get("/v1/studies/lab-1/next", params={"participant": "gone"}).json()["trial_id"]
    released = client.post(f"/v1/trials/{trial}/release").json()
    assert released == {"trial_id": trial, "released": True, "previous": "gone"}
    assert client.get("/v1/studies/lab-1/next", params={"participant": "new"}).json()["trial_id"] == trial


def test_report_route(client: TestClient) -> None:
    for _ in range(16):
        trial = client.get("/v1/studies/lab-1/next").json()["trial_id"]
        assert client.post(f"/v1/trials/{trial}/answer", json={"judgement": "human"}).status_code == 200
    done = client.get("/v1/studies/lab-1/next").json()
    assert done["trial_id"] is None and done["done"]
    report = client.get("/v1/studies/lab-1/report", params={"alternative": "greater", "pair": ["beam-3:beam-n"]}).json()
    assert report["conditions"]["real"] == {
        "human": 4,
        "computer": 0,
        "n": 4,
        "human_pct": 100.0,
        "computer_pct": 0.0,
        "scheduled": 4,
    }
    assert [(c["a"], c["b"]) for c in report["comparisons"]] == [("beam-3", "beam-n")]
    assert report["comparisons"][0]["boschloo_p"] == pytest.approx(1.0)
    assert client.get("/v1/studies/lab-1/report", params={"alpha": 2}).status_code == 422


def test_page(client: TestClient) -> None:
    page = client.get("/study")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert 'const STUDY_ID = "lab-1";' in page.text
    assert 'id="answer-human"' in page.text and 'id="answer-computer"' in page.text


def test_router_fails_at_start_for_a_missing_database(tmp_path: Path) -> None:
    from packseq.study.errors import StudyNotFoundError

    with pytest.raises(StudyNotFoundError):
        create_router(tmp_path / "absent.db")


def test_mounted_by_the_server(db: Path, data: tuple[Path, Path]) -> None:
    from packseq.modelfile import load_model
    from packseq.server import Settings, create_app

    app = create_app(load_model(data[1]), settings=Settings(study_db=db))
    with TestClient(app) as client:
        trial = client.get("/v1/studies/lab-1/next", params={"participant": "S"}).json()["trial_id"]
        answer = {"judgement": "computer", "participant": "S"}
        assert client.post(f"/v1/trials/{trial}/answer", json=answer).status_code == 200
        again = client.post(f"/v1/trials/{trial}/answer", json=answer)
        assert again.status_code == 409
        assert again.json()["error"]["code"] == "already_answered"
        assert client.get("/study").status_code == 200
