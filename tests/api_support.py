"""Independent checks of a POST /route answer: rebuild the instance from the request JSON
(not through service.api.convert), re-evaluate the route with the core evaluator, and
recompute every leg's figures by hand from the coordinates.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from geographiclib.geodesic import Geodesic

from service.core.charging import ChargerParams
from service.core.evaluate import evaluate_route
from service.core.geo import wgs84_to_local_m
from service.core.instance import Instance
from service.core.physics import RotorParams
from service.core.uav import UavParams

REPO = Path(__file__).resolve().parents[1]
EXAMPLE_REQUEST = json.loads((REPO / "examples" / "request.json").read_text())
ROTOR_KEYS = set(RotorParams.__dataclass_fields__)
RTOL = 1e-6


def example(**changes: Any) -> dict[str, Any]:
    payload = copy.deepcopy(EXAMPLE_REQUEST)
    payload.update(changes)
    return payload


def xy_request(points_xy, **changes: Any) -> dict[str, Any]:
    return example(points=[{"x": float(x), "y": float(y)} for x, y in points_xy], **changes)


def instance_from_payload(payload: dict[str, Any]) -> Instance:
    nodes = [payload["base"], *payload["points"]]
    if "lat" in payload["base"]:
        lat = np.array([p["lat"] for p in nodes])
        lon = np.array([p["lon"] for p in nodes])
        xy = wgs84_to_local_m(lat, lon, lat[0], lon[0])
    else:
        xy = np.array([[p["x"], p["y"]] for p in nodes], dtype=float)
    spec = dict(payload.get("uav") or {})
    rotor = RotorParams(**{k: v for k, v in spec.items() if k in ROTOR_KEYS})
    uav = UavParams(
        speed_mps=spec.get("speed_mps", 10.0),
        battery_wh=spec.get("battery_wh", 43.8),
        soc_min=spec.get("soc_min", 0.2),
        rotor=rotor,
        flight_power_override_w=spec.get("flight_power_w"),
        hover_power_override_w=spec.get("hover_power_w"),
    )
    charger = ChargerParams(**(payload.get("charger") or {}))
    return Instance.build(
        xy[0],
        xy[1:],
        uav=uav,
        charger=charger,
        recharge_after_last_trip=payload.get("recharge_after_last_trip", False),
        max_points=10**6,
    )


def close(a: float, b: float, rtol: float = RTOL, atol: float = 1e-9) -> bool:
    return math.isclose(a, b, rel_tol=rtol, abs_tol=atol)


def check_route_response(payload: dict[str, Any], body: dict[str, Any]) -> Instance:
    """Assert the answer is feasible and every reported number agrees with a recomputation."""
    instance = instance_from_payload(payload)
    n = instance.n_points
    route = body["route"]
    assert route[0] == 0 and route[-1] == 0
    assert sorted(p for p in route if p != 0) == list(range(1, n + 1)), "every point exactly once"
    assert all(not (a == 0 and b == 0) for a, b in zip(route, route[1:])), "no empty trip"
    evaluation = evaluate_route(instance, route)  # raises InfeasibleRouteError

    speed = instance.speed_mps
    joules_per_m = instance.flight_power_w / speed
    e_full = instance.battery_j
    xy = instance.coords_m
    legs = body["legs"]
    assert len(legs) == len(route) - 1
    energy = e_full
    trip_m = 0.0
    trip_rows = []
    for k, leg in enumerate(legs):
        a, b = route[k], route[k + 1]
        assert (leg["from"], leg["to"]) == (a, b)
        d = math.hypot(xy[b, 0] - xy[a, 0], xy[b, 1] - xy[a, 1])
        assert close(leg["distance_m"], d), (k, leg["distance_m"], d)
        assert close(leg["flight_s"], d / speed)
        if a == 0:
            energy, trip_m = e_full, 0.0
        assert close(leg["soc_depart"], energy / e_full)
        trip_m += d
        no_harvest = energy - joules_per_m * d
        harvested = 0.0
        if b == 0:
            harvested = min(
                float(instance.charger.approach_harvest_j(d, instance.speed_mps, instance.flight_power_w)),
                e_full - no_harvest,
            )
            trip_rows.append((trip_m, no_harvest + harvested))
        assert close(leg["harvested_j"], harvested), (k, leg["harvested_j"], harvested)
        energy = no_harvest + harvested
        assert close(leg["soc_arrive"], energy / e_full), (k, leg["soc_arrive"], energy / e_full)
        assert leg["soc_arrive"] >= instance.uav.soc_min - 1e-9 or b == 0

    assert len(body["trips"]) == len(trip_rows)
    hover = []
    for trip, (dist, arrive_j) in zip(body["trips"], trip_rows):
        assert trip["distance_m"] <= instance.max_trip_distance_m * (1 + 1e-9), "safety constraint"
        assert close(trip["distance_m"], dist)
        assert close(trip["flight_s"], dist / speed)
        assert close(trip["soc_at_return"], arrive_j / e_full)
        hover_s = (e_full - arrive_j) / instance.hover_charge_rate_w
        assert close(trip["hover_charge_s"], hover_s, atol=1e-6)
        hover.append(hover_s)
    total_m = sum(leg["distance_m"] for leg in legs)
    counted = sum(hover) if instance.recharge_after_last_trip else sum(hover[:-1])
    assert close(body["distance_m"], total_m)
    assert close(body["flight_time_s"], total_m / speed)
    assert close(body["final_recharge_s"], hover[-1], atol=1e-6)
    assert close(body["hover_charge_time_s"], counted, atol=1e-6)
    assert close(body["mission_time_s"], body["flight_time_s"] + body["hover_charge_time_s"])
    assert close(body["mission_time_s"], evaluation.mission_time_s)
    assert close(body["max_trip_distance_m"], instance.max_trip_distance_m)
    for key in ("strategy", "compute_ms", "budget_ms", "fallback"):
        assert key in body["decoding"]
    assert {"name", "version", "sha256"} <= set(body["model"])
    return instance


def check_geodesic_legs(payload: dict[str, Any], body: dict[str, Any], rtol: float = 1e-3) -> None:
    """WGS84 requests: every leg within 0.1 % of the geodesic distance."""
    nodes = [payload["base"], *payload["points"]]
    for leg in body["legs"]:
        p, q = nodes[leg["from"]], nodes[leg["to"]]
        geodesic_m = Geodesic.WGS84.Inverse(p["lat"], p["lon"], q["lat"], q["lon"])["s12"]
        assert math.isclose(leg["distance_m"], geodesic_m, rel_tol=rtol), (leg, geodesic_m)


# --- a real `uav-route serve` on a free loopback port (the shipped model in checkpoints/) ---


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@contextlib.contextmanager
def live_server(log_dir: Path, *flags: str, timeout_s: float = 120.0) -> Iterator[str]:
    """`uav-route serve` in a subprocess on 127.0.0.1 and a free port, UAV_ROUTE_* variables cleared;
    yields its base URL once /readyz answers 200; SIGTERM on exit. Its output is in log_dir."""
    import httpx

    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("UAV_ROUTE_")}
    env["PYTHONPATH"] = str(REPO)
    log_path = log_dir / f"server-{port}.log"
    command = [
        sys.executable,
        "-m",
        "service.cli",
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        *flags,
    ]
    with log_path.open("w") as log:
        proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=REPO)
        url = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + timeout_s
            while True:
                assert proc.poll() is None, f"server exited early:\n{log_path.read_text()}"
                assert time.monotonic() < deadline, (
                    f"server not ready in {timeout_s} s:\n{log_path.read_text()}"
                )
                with contextlib.suppress(httpx.HTTPError):
                    if httpx.get(f"{url}/readyz", timeout=2.0).status_code == 200:
                        break
                time.sleep(0.1)
            yield url
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
