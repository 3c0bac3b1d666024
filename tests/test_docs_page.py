"""`/docs` and `/redoc` without internet: their assets come from the app, never from a CDN.

The pages and assets are checked through the app (TestClient); the browser test runs the app
under uvicorn on a free loopback port and opens /docs and /redoc in headless Chromium (system
package, like tests/test_map_page.py) with every request that leaves 127.0.0.1 refused, and
checks that Swagger UI renders the operations (the POST /route block) and ReDoc the API. It
skips only when Chromium is not installed.
"""

from __future__ import annotations

import re
from urllib.parse import urlparse

import pytest
from test_map_page import CHROMIUM, CHROMIUM_FLAGS

from service.api.docs import ASSETS_URL

REDOC_LOGO = "https://cdn.redoc.ly/redoc/logo-mini.svg"  # inside redoc.standalone.js (cosmetic)
EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?(?:https?:)?//""", re.I)


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_the_docs_pages_load_nothing_from_elsewhere(client, page):
    response = client.get(page)
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/html")
    assert not EXTERNAL.search(response.text), response.text
    assets = re.findall(rf"""["']({ASSETS_URL}/[\w.-]+)["']""", response.text)
    assert assets, response.text
    for url in assets:
        asset = client.get(url)
        assert asset.status_code == 200 and len(asset.content) > 1000, url
    assert "fonts.googleapis" not in response.text


def test_the_docs_are_not_part_of_the_api_schema(client):
    paths = client.get("/openapi.json").json()["paths"]
    assert not any(p.startswith(("/docs", "/redoc", ASSETS_URL)) for p in paths)


@pytest.mark.skipif(
    CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium chromium-driver)"
)
def test_docs_render_the_operations_with_no_network(served_app):
    from playwright.sync_api import sync_playwright

    refused: list[str] = []

    def loopback_only(route):
        if urlparse(route.request.url).hostname == "127.0.0.1":
            route.continue_()
        else:
            refused.append(route.request.url)
            route.abort("internetdisconnected")

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            context = browser.new_context(viewport={"width": 1400, "height": 900})
            context.route("**/*", loopback_only)
            page = context.new_page()
            page.set_default_timeout(30_000)
            errors: list[str] = []
            page.on("pageerror", lambda err: errors.append(str(err)))

            page.goto(f"{served_app}/docs")
            route_block = page.locator(".opblock.opblock-post", has_text="/route")
            route_block.wait_for(state="visible")
            assert "Plan a feasible route for one UAV" in route_block.inner_text()
            paths = page.locator(".opblock-summary-path").all_inner_texts()
            assert {"/route", "/healthz", "/readyz", "/metrics"} <= {p.strip() for p in paths}, paths
            route_block.locator(".opblock-summary").click()  # expands: the request body schema renders
            page.get_by_text("RouteRequest").first.wait_for(state="visible")
            assert page.locator(".swagger-ui .info .title").inner_text().startswith("uav-route")
            assert not refused, f"/docs asked for outside resources: {refused}"

            page.goto(f"{served_app}/redoc")
            page.get_by_text("Plan a feasible route for one UAV").first.wait_for(state="visible")
            assert not errors, errors
        finally:
            browser.close()
    # ReDoc renders offline too; only its "powered by" footer logo is an outside image
    assert set(refused) <= {REDOC_LOGO}, f"/redoc asked for outside resources: {refused}"
