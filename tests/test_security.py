"""Security: the API key from the environment or a file, constant-time comparison, no internals in
error bodies, configurable size and point limits, a non-root container.

(The 401 cases for a missing / wrong / non-Bearer key and the key file are in test_api.py.)
"""

from __future__ import annotations

import json
import logging
import re

import pytest
from api_support import REPO, example, xy_request
from fastapi.testclient import TestClient

from service.api import routes
from service.api.app import create_app
from service.api.settings import Settings

JSON = {"content-type": "application/json"}


def error_body(response) -> dict:
    body = response.json()
    assert set(body) == {"error", "field", "point_indices", "details"}, body
    assert "Traceback" not in response.text and 'File "' not in response.text
    return body


# --- API key ---


@pytest.mark.parametrize("source", ["UAV_ROUTE_API_KEY", "UAV_ROUTE_API_KEY_FILE"])
def test_api_key_from_the_environment(monkeypatch, tmp_path, source):
    key = "k-" + "x" * 40
    if source == "UAV_ROUTE_API_KEY":
        monkeypatch.setenv(source, key)
    else:
        (tmp_path / "key").write_text(f"{key}\n")
        monkeypatch.setenv(source, str(tmp_path / "key"))
    monkeypatch.setenv("UAV_ROUTE_DEGRADED_OK", "true")
    with TestClient(create_app(Settings())) as client:
        refused = client.post("/route", json=example(), headers={"Authorization": f"Bearer {key[:-1]}"})
        assert refused.status_code == 401 and error_body(refused)["field"] == "Authorization"
        assert key not in refused.text
        ok = client.post("/route", json=example(), headers={"Authorization": f"Bearer {key}"})
        assert ok.status_code == 200, ok.text


def test_the_key_is_compared_in_constant_time(monkeypatch):
    calls = []
    real = routes.hmac.compare_digest

    def spy(a, b):
        calls.append((type(a), type(b), len(a), len(b)))
        return real(a, b)

    monkeypatch.setattr(routes.hmac, "compare_digest", spy)
    with TestClient(create_app(Settings(degraded_ok=True, api_key="the-key"))) as client:
        for token in ("the-key", "the-kez", "x", "the-key-and-more"):
            client.post("/route", json=example(), headers={"Authorization": f"Bearer {token}"})
    # bytes of one fixed length (digests): the time taken says nothing about the key's length
    assert calls == [(bytes, bytes, 32, 32)] * 4


def test_the_key_guards_the_body_parser(monkeypatch):
    """An unauthenticated request is refused before its body is read or parsed."""
    seen = []
    monkeypatch.setattr(routes, "route_sync", lambda *args: seen.append(args))
    with TestClient(create_app(Settings(degraded_ok=True, api_key="k")), raise_server_exceptions=False) as c:
        response = c.post("/route", content=b"{" * 10_000, headers=JSON)
    assert response.status_code == 401 and not seen


# --- no internals in error bodies ---


def test_an_internal_error_is_a_bare_500(monkeypatch, caplog):
    def explode(*args, **kwargs):
        raise RuntimeError("secret detail at /opt/uav-route/internal.py line 42")

    monkeypatch.setattr(routes, "build_response", explode)
    app = create_app(Settings(degraded_ok=True))
    with TestClient(app, raise_server_exceptions=False) as client, caplog.at_level(logging.ERROR):
        response = client.post("/route", json=example())
        assert response.status_code == 500
        assert response.headers["content-type"] == "application/json"
        body = error_body(response)
        assert body == {"error": "internal server error", "field": None, "point_indices": [], "details": None}
        assert "secret" not in response.text and "RuntimeError" not in response.text
        assert client.get("/healthz").status_code == 200  # and the service goes on
        assert 'uav_route_request_duration_seconds_count{status="500"' in client.get("/metrics").text
    assert "secret detail" in caplog.text  # the operator sees it in the log, the client does not


def test_an_internal_error_in_the_planner_is_a_fallback_without_internals(monkeypatch):
    class Exploding:
        def plan(self, *args):
            raise MemoryError("secret allocator state")

    with TestClient(create_app(Settings(degraded_ok=True))) as client:
        state = client.app.state.planner
        monkeypatch.setattr(state, "planner", Exploding())
        response = client.post("/route", json=example())
    assert response.status_code == 200
    decoding = response.json()["decoding"]
    assert decoding["fallback"] is True and "secret" not in response.text


# --- configurable limits ---


def test_body_size_limit_from_the_environment(monkeypatch):
    monkeypatch.setenv("UAV_ROUTE_MAX_BODY_BYTES", "2048")
    with TestClient(create_app(Settings(degraded_ok=True))) as client:
        small = json.dumps(xy_request([[100.0 * k, 50.0] for k in range(1, 20)])).encode()
        assert len(small) <= 2048
        assert client.post("/route", content=small, headers=JSON).status_code == 200
        big = json.dumps(xy_request([[100.0 * k, 50.0] for k in range(1, 100)])).encode()
        assert len(big) > 2048
        response = client.post("/route", content=big, headers=JSON)
        assert response.status_code == 413
        assert "2048 bytes" in error_body(response)["error"]


def test_point_limit_from_the_environment(monkeypatch):
    monkeypatch.setenv("UAV_ROUTE_MAX_POINTS", "12")
    with TestClient(create_app(Settings(degraded_ok=True))) as client:
        at_limit = xy_request([[300.0 * k, -200.0] for k in range(1, 13)])
        assert client.post("/route", json=at_limit).status_code == 200
        over = xy_request([[300.0 * k, -200.0] for k in range(1, 14)])
        response = client.post("/route", json=over)
        assert response.status_code == 422
        body = error_body(response)
        assert body["field"] == "points" and "13 task points exceed the limit of 12" in body["error"]


@pytest.mark.parametrize(
    ("name", "value"), [("UAV_ROUTE_MAX_POINTS", "0"), ("UAV_ROUTE_MAX_BODY_BYTES", "10")]
)
def test_nonsense_limits_are_refused_at_start_up(monkeypatch, name, value):
    monkeypatch.setenv(name, value)
    with pytest.raises(ValueError, match=name.removeprefix("UAV_ROUTE_").lower()):
        Settings()


# --- the container ---


def final_stage(dockerfile: str) -> list[str]:
    lines = [line.strip() for line in dockerfile.splitlines()]
    starts = [k for k, line in enumerate(lines) if re.match(r"(?i)^FROM\s", line)]
    return [line for line in lines[starts[-1] :] if line and not line.startswith("#")]


def test_the_image_runs_as_a_non_root_user():
    stage = final_stage((REPO / "Dockerfile").read_text())
    users = [k for k, line in enumerate(stage) if re.match(r"(?i)^USER\s", line)]
    commands = [k for k, line in enumerate(stage) if re.match(r"(?i)^(CMD|ENTRYPOINT)\s", line)]
    assert users, "the final stage sets no USER: it would run as root"
    assert commands and users[-1] < commands[-1]
    user = stage[users[-1]].split(None, 1)[1].split(":")[0]
    assert user not in ("0", "root"), stage[users[-1]]
    deployment = (REPO / "deploy" / "k8s" / "deployment.yaml").read_text()
    assert "runAsNonRoot: true" in deployment and "allowPrivilegeEscalation: false" in deployment
