"""Schemathesis fuzzing of the app against the committed openapi.yaml.

Cases generated from `openapi.yaml` (schema-valid ones, and schema-violating ones for
POST /route) go through the real app and its lifespan (TestClient, learned planner when it
loads). Every response must pass every schemathesis check, none excluded: no 5xx, a documented
status code and content type, a body that matches the response schema, schema-violating input
rejected, schema-valid input accepted, authentication enforced where the spec requires it.

The spec says what a check needs to know (schemathesis.toml-style settings in `CONFIG`):
- a schema-valid request can still be unroutable (a point out of range, a UAV that cannot fly,
  a charger that cannot recharge it) or break the one cross-field rule (a geographic export of
  an x/y request without `origin`): API.md makes those a 422 naming the field, so 422 is an
  accepted answer to positive data on POST /route, and the field is checked here too;
- a body over the server's size limit is refused with 413 before its schema is read, so 413 is
  an accepted rejection of schema-violating data (with schemathesis's default statuses);
- /readyz answers 503 while the server is not ready (its documented answer, not a fault);
- the API key is optional in the spec (`security: [{}, HTTPBearer]`: only a server configured
  with a key asks for it); the app here runs with a key, and every schema-valid case is also
  sent without it, which must be a 401.

Budget: `UAV_ROUTE_FUZZ_EXAMPLES` examples per operation and mode (default 60; CI-sized).
Generated latency budgets are capped at 50 ms so that a run stays well under a minute.
"""

from __future__ import annotations

import os

import pytest
import schemathesis
from api_support import REPO
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, event, given, settings
from schemathesis.core.parameters import ParameterLocation
from schemathesis.generation.modes import GenerationMode

from service.api.app import create_app
from service.api.settings import Settings

EXAMPLES = int(os.environ.get("UAV_ROUTE_FUZZ_EXAMPLES", "60"))
API_KEY = "fuzz-key-0123456789"
AUTH = {"Authorization": f"Bearer {API_KEY}"}
MAX_BUDGET_MS = 50.0
CONFIG = schemathesis.Config.from_dict(
    {
        "operations": [
            {
                "include-path": "/route",
                "checks": {
                    "positive_data_acceptance": {"expected-statuses": ["2xx", "422"]},
                    # the defaults, and 413: a body over the size limit is refused before it is read
                    "negative_data_rejection": {
                        "expected-statuses": [
                            "400",
                            "401",
                            "403",
                            "404",
                            "405",
                            "406",
                            "409",
                            "413",
                            "415",
                            "422",
                            "428",
                            "429",
                            "5xx",
                        ]
                    },
                },
            },
            {  # 503 is /readyz's documented "not ready" (degraded mode), not a server fault
                "include-path": "/readyz",
                "checks": {"not_a_server_error": {"expected-statuses": ["2xx", "3xx", "4xx", "503"]}},
            },
        ]
    }
)
SCHEMA = schemathesis.openapi.from_path(REPO / "openapi.yaml", config=CONFIG)
FUZZ_SETTINGS = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    print_blob=True,
)


@pytest.fixture(scope="module")
def client():
    app = create_app(Settings(degraded_ok=True, max_points=60, api_key=API_KEY))
    with TestClient(app, raise_server_exceptions=False) as test_client:
        yield test_client


def header_negated(case) -> bool:
    meta = case.meta
    if meta is None:
        return False
    info = meta.components.get(ParameterLocation.HEADER)
    return info is not None and info.mode == GenerationMode.NEGATIVE


def cap_budget(case) -> None:
    """Keep generated budgets small; only valid ones are lowered (an invalid one stays invalid)."""
    body = case.body
    if isinstance(body, dict):
        budget = body.get("latency_budget_ms")
        if (
            isinstance(budget, float | int)
            and not isinstance(budget, bool)
            and MAX_BUDGET_MS < budget <= 60000
        ):
            body["latency_budget_ms"] = MAX_BUDGET_MS


def send(client: TestClient, case, auth: str = "valid"):
    """Send `case` with the valid key ("valid"), no Authorization ("none") or as generated."""
    kwargs = case.as_transport_kwargs()
    if "data" in kwargs:  # raw bytes / text bodies
        kwargs["content"] = kwargs.pop("data")
    allowed = ("method", "headers", "params", "json", "content", "cookies")
    request = {key: value for key, value in kwargs.items() if key in allowed and value is not None}
    if not request.get("cookies"):
        request.pop("cookies", None)
    headers = dict(request.get("headers") or {})
    if auth != "generated":
        headers = {k: v for k, v in headers.items() if k.lower() != "authorization"}
        if auth == "valid":
            headers.update(AUTH)
    request["headers"] = headers
    return client.request(url=case.formatted_path, **request)


def assert_clean_error(response) -> None:
    assert response.headers["content-type"].startswith("application/json"), response.text
    body = response.json()
    assert set(body) == {"error", "field", "point_indices", "details"}, body
    assert "Traceback" not in response.text and 'File "' not in response.text


def fuzz(client: TestClient, case) -> None:
    __tracebackhide__ = True
    cap_budget(case)
    negative = case.meta is not None and case.meta.generation.mode == GenerationMode.NEGATIVE
    # a case whose headers were broken on purpose keeps them (a 401 is then the right answer)
    response = send(client, case, "generated" if negative and header_negated(case) else "valid")
    event(f"HTTP {response.status_code}")  # pytest --hypothesis-show-statistics shows the mix
    case.validate_response(response)
    assert response.status_code < 500, response.text
    if response.status_code >= 400:
        assert_clean_error(response)
    if not negative and response.status_code == 422:  # unroutable, or the cross-field rule
        assert response.json()["field"], response.text
    if not negative and case.operation.path == "/route":
        assert response.status_code in (200, 400, 413, 422), response.text
        unauthenticated = send(client, case, "none")
        assert unauthenticated.status_code == 401, unauthenticated.text
        assert_clean_error(unauthenticated)


ROUTE = SCHEMA["/route"]["POST"]


@FUZZ_SETTINGS
@given(case=ROUTE.as_strategy(GenerationMode.POSITIVE))
def test_fuzz_route_schema_valid(client, case):
    fuzz(client, case)


@FUZZ_SETTINGS
@given(case=ROUTE.as_strategy(GenerationMode.NEGATIVE))
def test_fuzz_route_schema_violating(client, case):
    fuzz(client, case)


@pytest.mark.parametrize("path", ["/healthz", "/readyz", "/metrics"])
def test_fuzz_probes(client, path):
    operation = SCHEMA[path]["GET"]

    @settings(FUZZ_SETTINGS, max_examples=min(EXAMPLES, 10))
    @given(case=operation.as_strategy(GenerationMode.POSITIVE))
    def run(case):
        case.validate_response(send(client, case))

    run()


def test_fuzz_covers_every_operation():
    operations = {(op.path, op.method.upper()) for op in (r.ok() for r in SCHEMA.get_all_operations())}
    assert operations == {("/route", "POST"), ("/healthz", "GET"), ("/readyz", "GET"), ("/metrics", "GET")}


@pytest.mark.parametrize("fmt", ["json", "geojson", "plan", "wpl"])
def test_every_format_matches_the_response_schema(client, fmt):
    """Each representation of a routed answer conforms (format=plan was once undocumented)."""
    body = {
        "base": {"x": 0.0, "y": 0.0},
        "points": [{"x": 900.0, "y": 50.0}, {"x": -300.0, "y": 1200.0}],
        "origin": {"lat": 48.1, "lon": 11.5},
        "latency_budget_ms": MAX_BUDGET_MS,
    }
    case = ROUTE.Case(body=body, query={"format": fmt}, media_type="application/json")
    response = send(client, case)
    assert response.status_code == 200, response.text
    case.validate_response(response)
