"""The experimenter's page in a real headless chromium (Debian's), against a real uvicorn on localhost."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from packseq.study import StudyStore
from tests.fixtures.study_support import make_dataset, make_model, make_study

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

pytestmark = pytest.mark.browser

# A bare app with the study router and a minimal error handler: the page needs nothing else.
SERVER = """
import sys
import uvicorn
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from packseq.errors import PackseqError
from packseq.server.errors import status_and_code
from packseq.server.routes.study import create_router

app = FastAPI()

@app.exception_handler(PackseqError)
async def handler(request: Request, exc: PackseqError) -> JSONResponse:
    status, code = status_and_code(exc)
    return JSONResponse({"error": {"code": code, "message": str(exc)}}, status)

app.include_router(create_router(sys.argv[1]))
uvicorn.run(app, host="127.0.0.1", port=int(sys.argv[2]), log_level="warning")
"""


@pytest.fixture(scope="module")
def chromium() -> Path:
    if not CHROMIUM.exists():
        if os.environ.get("PACKSEQ_REQUIRE_DATA"):
            pytest.fail(f"{CHROMIUM} is missing but PACKSEQ_REQUIRE_DATA is set (CI installs chromium with apt)")
        pytest.skip(f"{CHROMIUM} is not installed")
    return CHROMIUM


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path]:
    """One server for the module; each test uses its own participant."""
    tmp_path = tmp_path_factory.mktemp("browser")
    dataset = make_dataset(tmp_path / "Dataset")
    db = tmp_path / "browser.db"
    make_study(db, dataset, make_model(dataset, tmp_path / "model.json"), conditions="real,random", trials=4)
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2] / "src"))
    proc = subprocess.Popen(
        [sys.executable, "-c", SERVER, str(db), str(port)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                if httpx.get(base + "/v1/studies", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                _, err = proc.communicate(timeout=5)
                pytest.fail(f"study server did not start: {err.decode(errors='replace')[-2000:]}")
            time.sleep(0.1)
        yield base, db
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_page_records_an_answer_with_one_click(chromium: Path, server: tuple[str, Path]) -> None:
    from playwright.sync_api import expect, sync_playwright

    base, db = server
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(chromium), args=ARGS)
        try:
            page = browser.new_page()
            page.goto(base + "/study")
            expect(page.locator("#trial")).to_be_hidden()  # a first visit claims nothing
            page.fill("#participant", "P07")
            page.click("#load")
            expect(page.locator("#trial-id")).to_have_text(re.compile(r"^\d+$"))
            first = int(page.locator("#trial-id").inner_text())
            expect(page.locator("#order li")).to_have_count(len(StudyStore(db).trial(first)["order"]))
            assert page.locator("#order li").all_inner_texts() == StudyStore(db).trial(first)["order"]

            page.click("#answer-human")
            expect(page.locator("#message")).to_have_text(f"Recorded trial {first}: human.")
            stored = StudyStore(db).trial(first)
            assert (stored["judgement"], stored["participant"]) == ("human", "P07")
            expect(page.locator("#trial-id")).not_to_have_text(str(first))  # the next trial comes up by itself
            second = int(page.locator("#trial-id").inner_text())

            page.click("#answer-computer")
            expect(page.locator("#message")).to_have_text(f"Recorded trial {second}: computer.")
            assert StudyStore(db).trial(second)["judgement"] == "computer"

            page.click("#amend")  # a mis-click corrected: the old answer goes to the audit table
            expect(page.locator("#message")).to_have_text(f"Amended trial {second}: human.")
            assert StudyStore(db).trial(second)["judgement"] == "human"
            assert [a["judgement"] for a in StudyStore(db).export()["audit"] if a["trial_id"] == second] == ["computer"]

            third = int(page.locator("#trial-id").inner_text())
            page.reload()  # the participant id is remembered and the current trial resumes
            expect(page.locator("#participant")).to_have_value("P07")
            expect(page.locator("#trial-id")).to_have_text(f"{third} (resumed)")
            page.screenshot(path=str(db.parent / "study-page.png"), full_page=True)
        finally:
            browser.close()


def test_page_shows_a_refusal(chromium: Path, server: tuple[str, Path]) -> None:
    from playwright.sync_api import expect, sync_playwright

    base, db = server
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(chromium), args=ARGS)
        try:
            page = browser.new_page()
            page.goto(base + "/study")
            page.fill("#participant", "R1")
            page.click("#load")
            expect(page.locator("#trial-id")).to_have_text(re.compile(r"^\d+$"))
            trial = int(page.locator("#trial-id").inner_text())
            StudyStore(db).answer(trial, "computer", participant="R1")  # recorded elsewhere first (e.g. the CLI)
            page.click("#answer-human")
            expect(page.locator("#message")).to_contain_text("already answered")
            assert StudyStore(db).trial(trial)["judgement"] == "computer"
        finally:
            browser.close()
