"""The map page: served by the app, driven end to end in headless Chromium (system package).

The browser test runs the real app under uvicorn on a free loopback port, clicks task points
on the SVG map, presses Solve (POST /route), checks the drawn route against the response,
downloads the WPL file (POST /web/export) and reads it back with pymavlink, and saves a
screenshot to docs/map_page.png. It skips only when Chromium is not installed.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import threading
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from service.api.app import create_app
from service.api.settings import Settings

REPO = Path(__file__).resolve().parents[1]
# The committed docs screenshot is refreshed only on request (UAV_ROUTE_SCREENSHOT=1), so a
# test run leaves the working tree clean.
SCREENSHOT = REPO / "docs" / "map_page.png"
CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
ORIGIN = {"lat": 47.3769, "lon": 8.5417}


# --- the web router, without a browser ---


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(degraded_ok=True))) as test_client:
        yield test_client


def test_page_and_assets_are_served_without_external_references(client):
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    texts = [page.text]
    for name, media in (("app.js", "text/javascript"), ("style.css", "text/css")):
        asset = client.get(f"/web/{name}")
        assert asset.status_code == 200 and asset.headers["content-type"].startswith(media)
        texts.append(asset.text)
    for text in texts:  # nothing outside the app: no CDN, no tiles, no fonts (the SVG namespace is a name)
        assert "://" not in text.replace("http://www.w3.org/2000/svg", ""), text[:200]
    for bad in ("/web/../api/web.py", "/web/.hidden.js", "/web/nothing.js", "/web/web.py"):
        assert client.get(bad).status_code == 404, bad
    assert "/web/export" not in client.get("/openapi.json").json()["paths"]


def xy_request(**changes):
    request = {
        "base": {"x": 0.0, "y": 0.0},
        "points": [{"x": 6000.0, "y": 6000.0}, {"x": -6000.0, "y": -6000.0}, {"x": 500.0, "y": -800.0}],
        "charger": {"max_charge_power_w": 87.6},
        "decoding": "greedy",
        "origin": dict(ORIGIN),
    }
    request.update(changes)
    return request


def test_export_renders_the_route_it_is_given(client):
    request = xy_request()
    solved = client.post("/route", json=request).json()
    payload = {
        "request": request,
        "route": solved["route"],
        "decoding": solved["decoding"],
        "model": solved["model"],
    }
    answer = client.post("/web/export?format=geojson", json=payload)
    assert answer.status_code == 200, answer.text
    assert 'filename="route.geojson"' in answer.headers["content-disposition"]
    doc = answer.json()
    assert doc["mission"]["route"] == solved["route"]
    assert doc["mission"]["mission_time_s"] == solved["mission_time_s"]
    # another valid route is rendered as given, not re-solved
    other = [0, 1, 0, 2, 0, 3, 0]
    doc = client.post("/web/export?format=geojson", json={**payload, "route": other}).json()
    assert doc["mission"]["route"] == other
    plan = client.post("/web/export?format=plan", json=payload)
    assert plan.status_code == 200 and plan.json()["fileType"] == "Plan"


def test_export_refusals_name_the_field(client):
    request = xy_request()
    bad_route = client.post("/web/export?format=wpl", json={"request": request, "route": [0, 1, 1, 0]})
    assert bad_route.status_code == 422 and bad_route.json()["field"] == "route"
    no_origin = {k: v for k, v in request.items() if k != "origin"}
    answer = client.post(
        "/web/export?format=wpl", json={"request": no_origin, "route": [0, 1, 0, 2, 0, 3, 0]}
    )
    assert answer.status_code == 422 and answer.json()["field"] == "origin"
    broken = client.post(
        "/web/export?format=plan", json={"request": {**request, "points": []}, "route": [0, 0]}
    )
    assert broken.status_code == 422 and broken.json()["field"].startswith("request")
    assert (
        client.post("/web/export?format=kml", json={"request": request, "route": [0, 1, 0]}).status_code
        == 422
    )


# --- end to end in Chromium ---


@pytest.fixture(scope="module")
def served_app():
    import uvicorn

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    config = uvicorn.Config(create_app(Settings(degraded_ok=True)), log_level="warning", lifespan="on")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(timeout=10)
    sock.close()


@pytest.mark.skipif(
    CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium chromium-driver)"
)
def test_map_page_end_to_end(served_app, tmp_path):
    from playwright.sync_api import sync_playwright
    from pymavlink import mavwp

    # map-relative click positions: two far corners cannot share a trip, so there are several
    clicks = [(0.12, 0.10), (0.30, 0.22), (0.88, 0.12), (0.72, 0.30), (0.80, 0.85), (0.62, 0.68), (0.15, 0.88),
              (0.35, 0.62), (0.55, 0.40)]  # fmt: skip
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 900}, accept_downloads=True)
            page.set_default_timeout(30_000)
            page_errors: list[str] = []
            page.on("pageerror", lambda err: page_errors.append(str(err)))
            page.goto(served_app + "/")
            page.fill("#origin-lat", str(ORIGIN["lat"]))
            page.fill("#origin-lon", str(ORIGIN["lon"]))
            box = page.locator("#map").bounding_box()
            for fx, fy in clicks:
                page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
            assert page.locator("#points tbody tr").count() == len(clicks) + 1  # the base and the points
            assert page.locator("#map circle.task").count() == len(clicks)

            with page.expect_response(
                lambda r: r.url.endswith("/route") and r.request.method == "POST"
            ) as info:
                page.click("#solve")
            response = info.value
            assert response.status == 200, response.text()
            body = response.json()
            sent = json.loads(response.request.post_data)
            n_trips = len(body["trips"])
            assert n_trips > 1
            page.wait_for_selector(f'#results[data-trips="{n_trips}"]')

            # the request carries the clicked points; the route visits each once
            assert len(sent["points"]) == len(clicks) and sent["origin"] == ORIGIN
            assert sorted(i for t in body["trips"] for i in t["points"]) == list(range(1, len(clicks) + 1))
            # one polyline per trip, in its own colour, through the base, its points in order, the base
            lines = page.locator("#map polyline.trip")
            assert lines.count() == n_trips
            colours = {lines.nth(k).get_attribute("stroke") for k in range(n_trips)}
            assert len(colours) == n_trips
            for k, trip in enumerate(body["trips"]):
                vertices = lines.nth(k).get_attribute("points").split()
                assert len(vertices) == len(trip["points"]) + 2
                assert vertices[0] == vertices[-1]  # starts and ends at the base
                for point, vertex in zip(trip["points"], vertices[1:-1]):
                    dot = page.locator(f'#map circle.task[data-index="{point}"]')
                    x, y = (float(v) for v in vertex.split(","))
                    assert abs(float(dot.get_attribute("cx")) - x) < 0.11
                    assert abs(float(dot.get_attribute("cy")) - y) < 0.11
            # SOC per point on the map, hover charging per trip in the table
            assert page.locator("#map text.soc-label").count() == len(clicks)
            assert page.locator("#trips tr.trip-row").count() == n_trips
            assert page.locator("#trips tr.hover-row").count() == n_trips
            assert page.locator("#trips tr.leg-row").count() == len(body["legs"])

            with page.expect_download() as download_info:
                page.click('#downloads button[data-format="wpl"]')
            download = download_info.value
            assert download.suggested_filename == "route.waypoints"
            path = tmp_path / "route.waypoints"
            download.save_as(path)
            loader = mavwp.MAVWPLoader()
            count = loader.load(str(path))
            commands = [loader.wp(i).command for i in range(count)]
            assert commands.count(19) == n_trips - 1  # a hover-charge loiter between trips
            assert commands[-1] == 20

            page.evaluate("document.getElementById('panel').scrollTop = 0")
            shot = SCREENSHOT if os.environ.get("UAV_ROUTE_SCREENSHOT") else tmp_path / "map_page.png"
            page.screenshot(path=str(shot))
            assert shot.stat().st_size > 10_000
            assert not page_errors, page_errors
        finally:
            browser.close()
