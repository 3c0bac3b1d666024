"""Property tests through the real app: random valid requests, every answer re-derived by hand.

Requests: x/y or lat/lon, 1-60 points within 0.45 R of the base (so every one is routable),
random UAV (rotor parameters or explicit powers, speed, battery, soc_min) and charger (paper,
the `limited` C = 87.6 W, other caps, heights, powers), `recharge_after_last_trip`, every
decoding with small widths. Every answer must be a 200 whose route is feasible and whose every
number agrees to 1e-6 relative with a recomputation written here from docs/PROBLEM.md alone;
nothing below calls the service's physics, charging or evaluator code.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import pytest
from geographiclib.geodesic import Geodesic
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

G = 9.8
JOULES_PER_WH = 3600.0
RTOL = 1e-6
EXAMPLES = int(os.environ.get("UAV_ROUTE_PROPERTY_EXAMPLES", "60"))
SLACK = 1e-9  # PROBLEM.md section 4: comparisons allow 1e-9 relative for summation order
ROTOR_DEFAULTS = {
    "mass_kg": 1.0,
    "air_density": 1.225,
    "rotor_radius_m": 0.25,
    "rotor_solidity": 0.0998,
    "profile_drag_coef": 0.012,
    "blade_angular_velocity": 400.0,
    "induced_power_factor": 0.05,
    "fuselage_flat_plate_m2": 0.0079,
}
CHARGER_DEFAULTS = {
    "tx_power_dbw": 58.0,
    "tx_gain_dbi": 58.0,
    "rx_gain_dbi": 0.0,
    "frequency_hz": 915e6,
    "rf_dc_efficiency": 0.6,
    "activation_power_dbw": 17.0,
    "hover_height_m": 10.0,
    "max_charge_power_w": None,
}


# --- PROBLEM.md, section by section ---


def rotor_power_w(speed: float, p: dict) -> float:
    """Section 2, eq. 1-5 (Zeng et al.), A = pi R^2 exactly, W = m g with g = 9.8."""
    rho, radius, solidity = p["air_density"], p["rotor_radius_m"], p["rotor_solidity"]
    omega, area = p["blade_angular_velocity"], math.pi * p["rotor_radius_m"] ** 2
    weight = p["mass_kg"] * G
    p0 = p["profile_drag_coef"] / 8.0 * rho * solidity * area * omega**3 * radius**3
    pi_ = (1.0 + p["induced_power_factor"]) * weight**1.5 / math.sqrt(2.0 * rho * area)
    v0 = math.sqrt(weight / (2.0 * rho * area))
    u_tip = omega * radius
    d0 = p["fuselage_flat_plate_m2"] / (solidity * area)
    induced = math.sqrt(math.sqrt(1.0 + speed**4 / (4.0 * v0**4)) - speed**2 / (2.0 * v0**2))
    return (
        p0 * (1.0 + 3.0 * speed**2 / u_tip**2) + pi_ * induced + 0.5 * d0 * rho * solidity * area * speed**3
    )


@dataclass(frozen=True)
class Physics:
    speed: float  # V, m/s
    flight_w: float  # P(V)
    hover_w: float  # P(0)
    e_full: float  # J
    soc_min: float
    kc: float  # W m^2
    d_act: float  # m
    dh: float  # m
    cap_w: float | None  # C

    @classmethod
    def of(cls, payload: dict) -> Physics:
        uav = payload.get("uav") or {}
        speed = uav.get("speed_mps", 10.0)
        if "flight_power_w" in uav:
            flight_w, hover_w = uav["flight_power_w"], uav["hover_power_w"]
        else:
            rotor = {**ROTOR_DEFAULTS, **{k: v for k, v in uav.items() if k in ROTOR_DEFAULTS}}
            flight_w, hover_w = rotor_power_w(speed, rotor), rotor_power_w(0.0, rotor)
        c = {**CHARGER_DEFAULTS, **(payload.get("charger") or {})}
        omega_c = (
            c["tx_power_dbw"]
            + c["tx_gain_dbi"]
            + c["rx_gain_dbi"]
            - 20.0 * math.log10(c["frequency_hz"])
            + 147.55
        )
        return cls(
            speed=speed,
            flight_w=flight_w,
            hover_w=hover_w,
            e_full=uav.get("battery_wh", 43.8) * JOULES_PER_WH,
            soc_min=uav.get("soc_min", 0.2),
            kc=c["rf_dc_efficiency"] * 10.0 ** (omega_c / 10.0),
            d_act=10.0 ** ((omega_c - c["activation_power_dbw"]) / 20.0),
            dh=c["hover_height_m"],
            cap_w=c["max_charge_power_w"],
        )

    @property
    def max_trip_m(self) -> float:
        """Section 4: R = (1 - soc_min) E_full V / P(V)."""
        return (1.0 - self.soc_min) * self.e_full * self.speed / self.flight_w

    @property
    def x_act(self) -> float:
        return math.sqrt(self.d_act**2 - self.dh**2) if self.d_act > self.dh else 0.0

    @property
    def hover_rate_w(self) -> float:
        """Section 3: r_h = min(h(dH) - P(0), C), h(d) = Kc / d^2."""
        rate = self.kc / self.dh**2 - self.hover_w
        return rate if self.cap_w is None else min(rate, self.cap_w)

    @property
    def can_recharge(self) -> bool:
        return self.hover_rate_w > 0 and self.d_act >= self.dh

    def e_fly(self, leg_m: float) -> float:
        """Section 3: (1/V) * integral_0^x0 min(Kc / (x^2 + dH^2), P(V) + C) dx, x0 = min(L, x_act)."""
        x0 = min(leg_m, self.x_act)
        dh, kc = self.dh, self.kc
        if self.cap_w is None:
            return kc / (self.speed * dh) * math.atan(x0 / dh)
        limit = self.flight_w + self.cap_w
        x_c = math.sqrt(max(0.0, kc / limit - dh**2))  # the cap binds for x <= x_c
        capped = min(x0, x_c)
        tail = kc / dh * (math.atan(x0 / dh) - math.atan(capped / dh))
        return (limit * capped + tail) / self.speed


def test_the_recomputation_reproduces_problem_md_test_vectors():
    rotor = dict(ROTOR_DEFAULTS)
    assert math.isclose(rotor_power_w(10.0, rotor), 62.48247, rel_tol=1e-6)
    assert math.isclose(rotor_power_w(0.0, rotor), 82.45116, rel_tol=1e-6)
    paper = Physics.of({})
    assert math.isclose(paper.kc, 1.62296e8, rel_tol=1e-5)
    assert math.isclose(paper.d_act, 2323.16, rel_tol=1e-6)
    assert math.isclose(paper.kc / paper.dh**2, 1.62296e6, rel_tol=1e-5)
    assert math.isclose(paper.max_trip_m, 20188.7, rel_tol=1e-5)
    assert math.isclose(paper.e_fly(1000.0), 2.5331e6, rel_tol=1e-4)
    limited = Physics.of({"charger": {"max_charge_power_w": 87.6}})
    assert math.isclose(limited.e_fly(1000.0), 15008.2, rel_tol=1e-5)  # (P(V) + C) L / V: the cap binds
    # the capped closed form is the integral: check it by quadrature where both regimes occur
    n, x0 = 200_000, min(2000.0, limited.x_act)
    h = x0 / n
    integrand = [
        min(limited.kc / (((k + 0.5) * h) ** 2 + limited.dh**2), limited.flight_w + 87.6) for k in range(n)
    ]
    assert math.isclose(limited.e_fly(2000.0), sum(integrand) * h / limited.speed, rel_tol=1e-6)


# --- one answer, re-derived ---


def close(reported: float, expected: float, scale: float) -> bool:
    """1e-6 relative, with an absolute floor of 1e-9 of the quantity's natural scale (for zeros)."""
    return math.isclose(reported, expected, rel_tol=RTOL, abs_tol=1e-9 * scale)


def leg_distances(payload: dict, body: dict) -> list[float]:
    """x/y: Euclidean from the request; lat/lon: the reported ones, once checked within 0.1 % of
    the WGS84 geodesic (PROBLEM.md: everything else follows from the reported distances)."""
    nodes = [payload["base"], *payload["points"]]
    out = []
    for leg in body["legs"]:
        a, b = nodes[leg["from"]], nodes[leg["to"]]
        if "x" in a:
            out.append(math.hypot(b["x"] - a["x"], b["y"] - a["y"]))
            continue
        geodesic = Geodesic.WGS84.Inverse(a["lat"], a["lon"], b["lat"], b["lon"])["s12"]
        assert math.isclose(leg["distance_m"], geodesic, rel_tol=1e-3, abs_tol=1e-3), (leg, geodesic)
        out.append(leg["distance_m"])
    return out


def check_answer(payload: dict, body: dict) -> None:
    phys = Physics.of(payload)
    n = len(payload["points"])
    route = body["route"]
    assert route[0] == 0 and route[-1] == 0 and len(route) >= 3
    assert sorted(p for p in route if p) == list(range(1, n + 1)), "every point exactly once"
    assert all(a or b for a, b in zip(route, route[1:])), "no empty trip"
    legs = body["legs"]
    assert [(leg["from"], leg["to"]) for leg in legs] == list(zip(route, route[1:]))

    v, e_full, joules_per_m = phys.speed, phys.e_full, phys.flight_w / phys.speed
    r_max = phys.max_trip_m
    time_scale = r_max / v
    distances = leg_distances(payload, body)
    energy, trip_m, trip_points, trips = e_full, 0.0, [], []
    for leg, d in zip(legs, distances):
        a, b = leg["from"], leg["to"]
        if a == 0:
            energy, trip_m, trip_points = e_full, 0.0, []
        assert close(leg["distance_m"], d, r_max), (leg, d)
        assert close(leg["flight_s"], d / v, time_scale), leg
        assert close(leg["soc_depart"], energy / e_full, 1.0), (leg, energy / e_full)
        no_harvest = energy - joules_per_m * d
        harvested = min(phys.e_fly(d), e_full - no_harvest) if b == 0 else 0.0
        energy = no_harvest + harvested
        trip_m += d
        assert close(leg["harvested_j"], harvested, e_full), (leg, harvested)
        assert close(leg["soc_arrive"], energy / e_full, 1.0), (leg, energy / e_full)
        assert leg["soc_arrive"] >= phys.soc_min - SLACK, leg
        if b == 0:
            trips.append((trip_points, trip_m, energy))
        else:
            trip_points = [*trip_points, b]

    assert len(body["trips"]) == len(trips)
    rate = phys.hover_rate_w
    hover_scale = e_full / rate
    hovers = []
    for reported, (points, dist, arrive_j) in zip(body["trips"], trips):
        assert reported["points"] == points
        assert dist <= r_max * (1.0 + SLACK), f"trip of {dist} m exceeds the safe range {r_max} m"
        assert reported["distance_m"] <= r_max * (1.0 + SLACK)
        assert close(reported["distance_m"], dist, r_max)
        assert close(reported["flight_s"], dist / v, time_scale)
        assert close(reported["soc_at_return"], arrive_j / e_full, 1.0)
        hover_s = (e_full - arrive_j) / rate  # T_h = (E_full - E_arr) / r_h
        assert close(reported["hover_charge_s"], hover_s, hover_scale), (reported, hover_s)
        hovers.append(hover_s)

    total_m = sum(distances)
    counted = sum(hovers) if payload.get("recharge_after_last_trip") else sum(hovers[:-1])
    assert close(body["distance_m"], total_m, r_max)
    assert close(body["flight_time_s"], total_m / v, time_scale)
    assert close(body["final_recharge_s"], hovers[-1], hover_scale)
    assert close(body["hover_charge_time_s"], counted, hover_scale)
    assert close(body["mission_time_s"], total_m / v + counted, time_scale)
    assert close(body["max_trip_distance_m"], r_max, r_max)


# --- random valid requests ---

finite = st.floats(allow_nan=False, allow_infinity=False)


@st.composite
def uavs(draw) -> dict:
    uav: dict = {}
    if draw(st.booleans()):
        uav["speed_mps"] = draw(st.floats(5.0, 20.0))
        uav["battery_wh"] = draw(st.floats(20.0, 100.0))
        uav["soc_min"] = draw(st.floats(0.0, 0.4))
    kind = draw(st.sampled_from(["default", "rotor", "powers"]))
    if kind == "rotor":
        uav["mass_kg"] = draw(st.floats(0.6, 2.0))
        uav["rotor_radius_m"] = draw(st.floats(0.2, 0.35))
        uav["blade_angular_velocity"] = draw(st.floats(300.0, 500.0))
    elif kind == "powers":
        uav["flight_power_w"] = draw(st.floats(40.0, 150.0))
        uav["hover_power_w"] = draw(st.floats(50.0, 200.0))
    return uav


@st.composite
def chargers(draw) -> dict:
    charger: dict = {"max_charge_power_w": draw(st.sampled_from([None, 87.6, 87.6, 25.0, 400.0]))}
    if draw(st.booleans()):
        charger["tx_power_dbw"] = draw(st.floats(50.0, 60.0))
        charger["hover_height_m"] = draw(st.floats(5.0, 20.0))
        charger["rf_dc_efficiency"] = draw(st.floats(0.3, 0.8))
        charger["activation_power_dbw"] = draw(st.floats(10.0, 20.0))
    return charger


@st.composite
def decodings(draw) -> dict:
    name = draw(st.sampled_from(["auto", "greedy", "sample", "beam", "multistart"]))
    out: dict = {"decoding": name, "latency_budget_ms": draw(st.floats(20.0, 120.0))}
    if name == "sample":
        out["samples"] = draw(st.integers(1, 16))
        out["seed"] = draw(st.integers(0, 2**32 - 1))
    elif name == "beam":
        out["beam_width"] = draw(st.integers(1, 8))
    elif name == "multistart":
        out["augment"] = draw(st.booleans())
    if draw(st.booleans()):
        out["refine"] = draw(st.booleans())
    return out


@st.composite
def requests(draw) -> dict:
    uav, charger = draw(uavs()), draw(chargers())
    payload = {"uav": uav, "charger": charger, **draw(decodings())}
    payload["recharge_after_last_trip"] = draw(st.booleans())
    reach = 0.45 * Physics.of(payload).max_trip_m  # every point routable (2 d <= R with margin)
    n = draw(st.integers(1, 60) | st.integers(10, 60))  # more of the sizes the policy was trained on
    polar = draw(st.lists(st.tuples(st.floats(0.0, 360.0), st.floats(0.0, 1.0)), min_size=n, max_size=n))
    if draw(st.booleans()):
        lat0, lon0 = draw(st.floats(-60.0, 60.0)), draw(st.floats(-179.0, 179.0))
        payload["base"] = {"lat": lat0, "lon": lon0}
        payload["points"] = []
        for azimuth, fraction in polar:
            there = Geodesic.WGS84.Direct(lat0, lon0, azimuth, fraction * reach)
            lon = (there["lon2"] + 180.0) % 360.0 - 180.0
            payload["points"].append({"lat": there["lat2"], "lon": lon})
    else:
        x0, y0 = draw(st.floats(-1e5, 1e5)), draw(st.floats(-1e5, 1e5))
        payload["base"] = {"x": x0, "y": y0}
        payload["points"] = [
            {
                "x": x0 + fraction * reach * math.cos(math.radians(azimuth)),
                "y": y0 + fraction * reach * math.sin(math.radians(azimuth)),
            }
            for azimuth, fraction in polar
        ]
    return payload


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(payload=requests())
def test_every_answer_is_feasible_and_agrees_with_problem_md(client, payload):
    assert Physics.of(payload).can_recharge  # the generated chargers always can
    response = client.post("/route", json=payload)
    assert response.status_code == 200, response.text
    body = response.json()
    event(f"decoding {body['decoding']['strategy']}")
    event("fallback" if body["decoding"]["fallback"] else "learned")
    check_answer(payload, body)


@pytest.mark.parametrize("recharge", [False, True])
def test_a_limited_charger_example_by_hand(client, recharge):
    """Three far points, C = 87.6 W: hover times matter and the counted hover follows the flag."""
    payload = {
        "base": {"x": 0.0, "y": 0.0},
        "points": [{"x": 6000.0, "y": 0.0}, {"x": 0.0, "y": -7000.0}, {"x": -8000.0, "y": 500.0}],
        "charger": {"max_charge_power_w": 87.6},
        "recharge_after_last_trip": recharge,
        "latency_budget_ms": 50.0,
    }
    body = client.post("/route", json=payload).json()
    check_answer(payload, body)
    assert len(body["trips"]) == 3 and body["final_recharge_s"] > 0
    hovers = [t["hover_charge_s"] for t in body["trips"]]
    counted = sum(hovers) if recharge else sum(hovers[:-1])
    assert math.isclose(body["hover_charge_time_s"], counted, rel_tol=1e-9)
