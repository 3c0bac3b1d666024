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
from pathlib import Path

import pytest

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


def open_map_page(browser, served_app: str):
    """The map page in a new browser page, the base's WGS84 position filled in: (page, the page's
    JavaScript errors as they come)."""
    page = browser.new_page(viewport={"width": 1400, "height": 900}, accept_downloads=True)
    page.set_default_timeout(30_000)
    page_errors: list[str] = []
    page.on("pageerror", lambda err: page_errors.append(str(err)))
    page.goto(served_app + "/")
    page.fill("#origin-lat", str(ORIGIN["lat"]))
    page.fill("#origin-lon", str(ORIGIN["lon"]))
    return page, page_errors


# --- the web router, without a browser ---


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
            page, page_errors = open_map_page(browser, served_app)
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


# --- the fleet view (issue #32) ---

FLEET_SCREENSHOT = REPO / "docs" / "map_page_fleet.png"
PANEL_UAV = {"speed_mps": 10.0, "battery_wh": 43.8, "soc_min": 0.2}
TRIP_FIELDS = {"points", "distance_m", "flight_s", "soc_at_return", "wait_s", "charge_start_s"}


def page_fleet_request(k=2, **changes):
    """The body the map page sends with k > 1 UAVs: `uavs` uav-1..uav-k with the panel's UAV fields."""
    request = xy_request(
        uavs=[{"id": f"uav-{u + 1}", **PANEL_UAV} for u in range(k)], pads=1, objective="makespan"
    )
    request["points"] = [
        {"x": 6000.0, "y": 6000.0},
        {"x": -6000.0, "y": -6000.0},
        {"x": 500.0, "y": -800.0},
        {"x": 3000.0, "y": -4000.0},
    ]
    request.update(changes)
    return request


def test_fleet_answer_has_what_the_map_page_reads(client):
    """The fields app.js draws a fleet from, and the GeoJSON export it posts for one."""
    request = page_fleet_request()
    answer = client.post("/route", json=request)
    assert answer.status_code == 200, answer.text
    body = answer.json()
    assert [u["uav"] for u in body["fleet"]] == ["uav-1", "uav-2"]
    for key in ("makespan_s", "total_time_s", "flight_time_s", "pads", "objective", "timeline", "decoding"):
        assert key in body, key
    served = []
    for entry in body["fleet"]:
        for key in ("route", "legs", "finish_s", "wait_s", "distance_m", "max_trip_distance_m"):
            assert key in entry, key
        assert all(0 <= i <= len(request["points"]) for i in entry["route"])  # no start, no sites
        for trip in entry["trips"]:
            assert set(trip) >= TRIP_FIELDS
            served += trip["points"]
    assert sorted(served) == [1, 2, 3, 4]
    uavs = {u["uav"] for u in body["fleet"]}
    for entry in body["timeline"]:
        assert entry["uav"] in uavs and entry["kind"] in ("flight", "wait", "charge")
        assert 0 <= entry["start_s"] <= entry["end_s"] <= body["makespan_s"] + 1e-6

    # the download buttons post the routes shown to /web/export: re-checked and rendered, not re-planned
    routes = [entry["route"] for entry in body["fleet"]]
    doc = client.post("/web/export?format=geojson", json={"request": request, "routes": routes})
    assert doc.status_code == 200, doc.text
    assert 'filename="fleet.geojson"' in doc.headers["content-disposition"]
    collection = doc.json()
    assert collection["type"] == "FeatureCollection"
    assert [u["route"] for u in collection["fleet"]["uavs"]] == routes
    assert collection["fleet"]["makespan_s"] == pytest.approx(body["makespan_s"], rel=1e-12)
    plan = client.post(
        "/web/export?format=plan", json={"request": request, "routes": routes, "uav_id": "uav-2"}
    )
    assert plan.status_code == 200 and 'filename="uav-2.plan"' in plan.headers["content-disposition"]
    assert plan.json()["fileType"] == "Plan"
    # refusals carry the message the page shows in its status line
    unnamed = client.post("/web/export?format=wpl", json={"request": request, "routes": routes})
    assert unnamed.status_code == 422 and unnamed.json()["field"] == "uav_id"
    broken = client.post("/web/export?format=geojson", json={"request": request, "routes": routes[::-1][:1]})
    assert broken.status_code == 422 and broken.json()["field"] == "routes"
    twice = client.post(
        "/web/export?format=geojson", json={"request": request, "routes": [routes[0], routes[0]]}
    )
    assert twice.status_code == 422 and twice.json()["field"] == "routes"  # points served twice
    no_origin = {k: v for k, v in request.items() if k != "origin"}
    refused = client.post("/web/export?format=geojson", json={"request": no_origin, "routes": routes})
    assert refused.status_code == 422 and refused.json()["field"] == "origin" and refused.json()["error"]
    far = page_fleet_request(points=request["points"] + [{"x": 90000.0, "y": 0.0}])
    unserved = client.post("/route", json=far)
    assert unserved.status_code == 422 and unserved.json()["point_indices"] == [5]


def test_page_has_the_fleet_controls(client):
    page = client.get("/").text
    for needle in ('id="fleet-uavs"', 'id="fleet-pads"', 'id="fleet-objective"', 'id="timeline-wrap"'):
        assert needle in page, needle
    script = client.get("/web/app.js").text
    assert "uav_id" in script and 'id: "timeline"' in script
    assert 'id="export-uav"' in page


@pytest.mark.skipif(
    CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium chromium-driver)"
)
def test_map_page_fleet_end_to_end(served_app, tmp_path):
    from playwright.sync_api import sync_playwright

    clicks = [(0.12, 0.10), (0.30, 0.22), (0.88, 0.12), (0.72, 0.30), (0.80, 0.85), (0.62, 0.68), (0.15, 0.88),
              (0.35, 0.62)]  # fmt: skip
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            page, page_errors = open_map_page(browser, served_app)
            assert page.is_disabled("#fleet-pads")  # one UAV: no pads to set
            page.fill("#fleet-uavs", "2")
            page.fill("#fleet-pads", "1")
            box = page.locator("#map").bounding_box()
            for fx, fy in clicks:
                page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
            assert page.locator("#map circle.task").count() == len(clicks)

            def solve():
                with page.expect_response(
                    lambda r: r.url.endswith("/route") and r.request.method == "POST"
                ) as info:
                    page.click("#solve")
                return info.value

            response = solve()
            assert response.status == 200, response.text()
            body = response.json()
            sent = json.loads(response.request.post_data)
            assert "uav" not in sent and sent["pads"] == 1 and sent["origin"] == ORIGIN
            assert [u["id"] for u in sent["uavs"]] == ["uav-1", "uav-2"]
            assert all(u["battery_wh"] == 43.8 and u["speed_mps"] == 10 for u in sent["uavs"])
            assert len(sent["points"]) == len(clicks)
            page.wait_for_selector('#results[data-uavs="2"]')

            # each UAV's trips: polylines in its own colour through the base and its points in order
            served = {}
            colours = []
            for entry in body["fleet"]:
                lines = page.locator(f'#map polyline.trip[data-uav="{entry["uav"]}"]')
                assert lines.count() == len(entry["trips"])
                colours.append({lines.nth(k).get_attribute("stroke") for k in range(lines.count())})
                for k, trip in enumerate(entry["trips"]):
                    vertices = lines.nth(k).get_attribute("points").split()
                    assert len(vertices) == len(trip["points"]) + 2
                    assert vertices[0] == vertices[-1]
                    for point, vertex in zip(trip["points"], vertices[1:-1]):
                        dot = page.locator(f'#map circle.task[data-index="{point}"]')
                        x, y = (float(v) for v in vertex.split(","))
                        assert abs(float(dot.get_attribute("cx")) - x) < 0.11
                        assert abs(float(dot.get_attribute("cy")) - y) < 0.11
                        served[point] = entry["uav"]
            assert page.locator("#map polyline.trip").count() == sum(len(u["trips"]) for u in body["fleet"])
            assert all(len(c) == 1 for c in colours) and len(set.union(*colours)) == len(colours)
            assert sorted(served) == list(range(1, len(clicks) + 1))
            for point, uav in served.items():  # the dots say which UAV serves them
                assert page.get_attribute(f'#map circle.task[data-index="{point}"]', "data-uav") == uav

            # the timeline: one rect per entry, in order, x and width in proportion to the times
            rects = page.locator("#timeline rect")
            assert rects.count() == len(body["timeline"])
            scale = float(page.get_attribute("#timeline", "data-scale"))
            x0 = None
            for k, entry in enumerate(body["timeline"]):
                rect = rects.nth(k)
                assert rect.get_attribute("data-kind") == entry["kind"]
                assert rect.get_attribute("class") == entry["kind"]
                assert rect.get_attribute("data-uav") == entry["uav"]
                width = float(rect.get_attribute("width"))
                assert abs(width - (entry["end_s"] - entry["start_s"]) * scale) < 0.01
                x = float(rect.get_attribute("x")) - entry["start_s"] * scale
                x0 = x if x0 is None else x0
                assert abs(x - x0) < 0.01
                assert "min" in rect.locator("title").text_content() or entry["end_s"] < 60
            # the results: makespan, total time, per UAV trips, finish and pad waits
            summary = page.inner_text("#summary")
            assert "makespan" in summary and "total time" in summary
            n_trips = sum(len(u["trips"]) for u in body["fleet"])
            assert page.locator("#trips tr.uav-row").count() == 2
            assert page.locator("#trips tr.fleet-trip-row").count() == n_trips

            # exports: GeoJSON for the fleet, .plan / .waypoints for the UAV chosen
            page.select_option("#export-uav", "uav-2")
            with page.expect_download() as download_info:
                page.click('#downloads button[data-format="plan"]')
            assert download_info.value.suggested_filename == "uav-2.plan"
            plan_path = tmp_path / "uav-2.plan"
            download_info.value.save_as(plan_path)
            assert json.loads(plan_path.read_text())["fileType"] == "Plan"
            with page.expect_download() as download_info:
                page.click('#downloads button[data-format="geojson"]')
            download = download_info.value
            assert download.suggested_filename == "fleet.geojson"
            path = tmp_path / "fleet.geojson"
            download.save_as(path)
            doc = json.loads(path.read_text())
            assert doc["type"] == "FeatureCollection"
            assert [u["uav"] for u in doc["fleet"]["uavs"]] == ["uav-1", "uav-2"]

            page.evaluate("document.getElementById('fleet-uavs').scrollIntoView({block: 'center'})")
            shot = FLEET_SCREENSHOT if os.environ.get("UAV_ROUTE_SCREENSHOT") else tmp_path / "fleet.png"
            page.screenshot(path=str(shot))
            assert shot.stat().st_size > 10_000
            assert shot != FLEET_SCREENSHOT or shot.stat().st_size < 250_000  # the docs image stays small

            # a point no UAV can serve: the API's 422 in the status line, the point marked
            page.locator("#points tbody tr").nth(1).locator("input").nth(1).fill("90000")
            page.locator("#points tbody tr").nth(1).locator("input").nth(1).dispatch_event("change")
            refused = solve()
            assert refused.status == 422
            page.wait_for_selector("#status.error")
            assert refused.json()["error"] in page.inner_text("#status")
            assert page.locator("#map circle.task.bad").count() == 1

            # the GeoJSON of an x/y fleet without `origin` is refused: the message under the buttons
            page.locator("#points tbody tr").nth(1).locator("input").nth(1).fill("100")
            page.locator("#points tbody tr").nth(1).locator("input").nth(1).dispatch_event("change")
            page.fill("#origin-lat", "")
            page.fill("#origin-lon", "")
            assert solve().status == 200
            page.wait_for_selector("#status.ok")
            with page.expect_response(lambda r: "format=geojson" in r.url) as info:
                page.click('#downloads button[data-format="geojson"]')
            assert info.value.status == 422
            page.wait_for_function(
                "document.getElementById('download-status').textContent.includes('origin')"
            )
            assert not page_errors, page_errors
        finally:
            browser.close()
