"""``/docs`` works without internet (issue 12 §6): a real ``packseq serve`` and Debian's headless chromium with
every request that leaves 127.0.0.1 blocked; Swagger UI must still draw every route of the schema."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlsplit

import httpx
import pytest

from tests.fixtures.server_support import ServerProcess

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking", "--disable-sync"]

pytestmark = pytest.mark.browser
pytest.importorskip("uvicorn")


@pytest.fixture(scope="module")
def chromium() -> Path:
    if not CHROMIUM.exists():
        if os.environ.get("PACKSEQ_REQUIRE_DATA"):
            pytest.fail(f"{CHROMIUM} is missing but PACKSEQ_REQUIRE_DATA is set (CI installs chromium with apt)")
        pytest.skip(f"{CHROMIUM} is not installed")
    return CHROMIUM


@pytest.fixture(scope="module")
def server() -> Iterator[ServerProcess]:
    with ServerProcess("--token", "docs-token") as proc:
        yield proc


def test_the_docs_page_loads_only_local_assets(server: ServerProcess) -> None:
    page = httpx.get(f"{server.url}/docs")
    assert page.status_code == 200
    assert "cdn." not in page.text and "/docs/assets/swagger-ui-bundle.js" in page.text
    script = httpx.get(f"{server.url}/docs/assets/swagger-ui-bundle.js")
    assert script.status_code == 200 and len(script.content) > 100_000


def test_swagger_ui_draws_every_route_with_the_network_cut_off(chromium: Path, server: ServerProcess) -> None:
    from playwright.sync_api import Route, expect, sync_playwright

    schema = httpx.get(f"{server.url}/openapi.json").json()
    operations = sum(1 for item in schema["paths"].values() for verb in item if verb in ("get", "post", "delete"))
    outside: list[str] = []

    def only_local(route: Route) -> None:
        if urlsplit(route.request.url).hostname == "127.0.0.1":
            route.continue_()
        else:
            outside.append(route.request.url)
            route.abort()

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(chromium), args=ARGS)
        try:
            page = browser.new_page()
            page.route("**/*", only_local)
            page.goto(f"{server.url}/docs")
            expect(page.locator(".swagger-ui .info .title")).to_contain_text("packseq")
            expect(page.locator(".opblock")).to_have_count(operations)
            expect(page.locator(".opblock-summary-path", has_text="/v1/plan")).to_have_count(1)
        finally:
            browser.close()
    assert outside == []
