"""``packseq serve --study``: the study routes mounted by the app factory, behind the token, and the client."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from packseq.client import Client, ServiceError
from packseq.errors import StudyError
from packseq.modelfile import load_model
from packseq.server import Settings, create_app
from tests.fixtures.study_support import make_dataset, make_model, make_study

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

TOKEN = "study-token"


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("serve-study")
    dataset = make_dataset(root / "Dataset")
    model = make_model(dataset, root / "model.json")
    db = root / "study.db"
    make_study(db, dataset, model)
    return db, model


def test_study_api_needs_the_token_but_the_page_does_not(study) -> None:
    db, model = study
    app = create_app(load_model(model), settings=Settings(token=TOKEN, study_db=db))
    with TestClient(app) as http:
        assert http.get("/study").status_code == 200
        response = http.get("/v1/studies")
        assert response.status_code == 401
        assert response.json()["error"]["code"] == "unauthorized"
        ok = http.get("/v1/studies", headers={"Authorization": f"Bearer {TOKEN}"})
        assert ok.status_code == 200
        paths = http.get("/openapi.json").json()["paths"]
        assert "/v1/studies/{study_id}/next" in paths and "/v1/trials/{trial_id}/answer" in paths


def test_client_study_calls_and_errors(study) -> None:
    db, model = study
    app = create_app(load_model(model), settings=Settings(token=TOKEN, study_db=db))
    with TestClient(app) as http, Client(token=TOKEN, http=http) as api:
        study_id = http.get("/v1/studies").json()["data"][0]["id"]
        trial = api.next_trial(study_id, participant="P1")
        assert trial["objects"]
        answered = api.answer(trial["trial_id"], judgement="human", participant="P1")
        assert answered is not None
        with pytest.raises(StudyError) as info:
            api.answer(trial["trial_id"], judgement="human", participant="P1")
        assert info.value.status == 409 and info.value.code == "already_answered"
        with pytest.raises(StudyError) as unknown:
            api.next_trial("no-such-study")
        assert unknown.value.status == 404
    with TestClient(app) as http, Client(token="wrong", http=http) as api, pytest.raises(ServiceError):
        api.next_trial(study_id)
