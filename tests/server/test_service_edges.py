"""Edges of the service checked against a real ``packseq serve`` (issues 19 §3 and 12 §7): strict study bodies,
trial ids beyond int64, UTF-8 byte-order marks and UTF-16 bodies, and the study routes' documented statuses."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from packseq.server.encoding import body_encoding
from tests.fixtures.server_support import ServerProcess
from tests.fixtures.study_support import make_dataset, make_model, make_study

pytest.importorskip("uvicorn")

JSON = {"content-type": "application/json"}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    root = tmp_path_factory.mktemp("edges")
    dataset = make_dataset(root / "Dataset")
    store = make_study(root / "study.db", dataset, make_model(dataset, root / "model.json"), trials=4)
    with ServerProcess("--study", str(store.path)) as proc:
        yield proc


def _next(server: ServerProcess, participant: str) -> dict:
    response = httpx.get(f"{server.url}/v1/studies/study/next", params={"participant": participant})
    assert response.status_code == 200
    return response.json()


def test_study_bodies_are_strict(server: ServerProcess) -> None:
    trial = _next(server, "strict")["trial_id"]
    for body in (
        '{"judgement": "human", "participant": "strict", "amend": "yes"}',
        '{"judgement": "human", "participant": "strict", "amend": 1}',
        '{"judgement": "human", "participant": 5}',
        '{"judgement": "human", "participant": "strict", "extra": true}',
    ):
        response = httpx.post(f"{server.url}/v1/trials/{trial}/answer", content=body, headers=JSON)
        assert response.status_code == 422, body
        assert response.json()["error"]["code"] == "validation_error"
    ok = httpx.post(f"{server.url}/v1/trials/{trial}/answer", json={"judgement": "human", "participant": "strict"})
    assert ok.status_code == 200 and ok.json()["judgement"] == "human"


@pytest.mark.parametrize("trial", ["9223372036854775808", "-9223372036854775809", str(10**30), "0", "-1"])
@pytest.mark.parametrize("route", ["answer", "release"])
def test_trial_ids_out_of_range_are_422_not_500(server: ServerProcess, trial: str, route: str) -> None:
    response = httpx.post(
        f"{server.url}/v1/trials/{trial}/{route}", json={"judgement": "human"} if route == "answer" else None
    )
    assert response.status_code == 422
    assert response.json()["error"]["code"] == "validation_error"


@pytest.mark.parametrize("route", ["answer", "release"])
def test_the_largest_trial_id_is_an_unknown_trial(server: ServerProcess, route: str) -> None:
    response = httpx.post(f"{server.url}/v1/trials/9223372036854775807/{route}", json={"judgement": "human"})
    assert response.status_code == 404 and response.json()["error"]["code"] == "unknown_trial"


def test_a_utf8_byte_order_mark_is_ignored(server: ServerProcess) -> None:
    body = b'\xef\xbb\xbf{"objects": ["banana", "cracker box"]}'
    response = httpx.post(f"{server.url}/v1/plan", content=body, headers=JSON)
    assert response.status_code == 200
    assert sorted(response.json()["plan"]) == ["003 cracker box", "011 banana"]
    trial = _next(server, "bom")["trial_id"]
    answer = b'\xef\xbb\xbf{"judgement": "computer", "participant": "bom"}'
    response = httpx.post(f"{server.url}/v1/trials/{trial}/answer", content=answer, headers=JSON)
    assert response.status_code == 200 and response.json()["judgement"] == "computer"


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-le", "utf-16-be", "utf-32"])
@pytest.mark.parametrize("path", ["/v1/plan", "/v1/sessions", "/v1/trials/1/answer"])
def test_utf16_and_utf32_bodies_are_415(server: ServerProcess, encoding: str, path: str) -> None:
    body = '{"objects": ["banana"], "judgement": "human"}'.encode(encoding)
    response = httpx.post(f"{server.url}{path}", content=body, headers=JSON)
    assert response.status_code == 415
    error = response.json()["error"]
    assert error["code"] == "unsupported_media_type" and "UTF-8" in error["message"]


def test_every_study_status_is_documented(server: ServerProcess) -> None:
    schema = httpx.get(f"{server.url}/openapi.json").json()
    answer = schema["paths"]["/v1/trials/{trial_id}/answer"]["post"]["responses"]
    assert {"200", "400", "404", "409", "413", "415", "422"} <= set(answer)
    assert answer["200"]["content"]["application/json"]["schema"]["$ref"].endswith("/AnswerResponse")
    parameters = schema["paths"]["/v1/trials/{trial_id}/release"]["post"]["parameters"]
    assert parameters[0]["schema"]["maximum"] == 2**63 - 1


def test_body_encoding() -> None:
    assert body_encoding(b"\xef\xbb\xbf{") == "utf-8-sig"
    assert body_encoding('{"a": 1}'.encode("utf-16-le")) == "utf-16"
    assert body_encoding('{"a": 1}'.encode("utf-32-be")) == "utf-32"
    assert body_encoding(b'{"a": 1}') is None
    assert body_encoding(b"1") is None


def test_plan_describes_unreachable_objects_as_they_are(server: ServerProcess) -> None:
    schema = httpx.get(f"{server.url}/openapi.json").json()
    fields = schema["components"]["schemas"]["PlanResponse"]["properties"]
    assert "reachable object" not in fields["plan"]["description"].replace("unreachable", "")
    assert "`plan` too" in fields["unreachable"]["description"]
