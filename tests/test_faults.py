"""Faults: a missing or corrupted model, SIGTERM with requests in flight, a client that goes away.

Subprocess tests run the real `uav-route serve` (uvicorn) on a free loopback port; the
SIGTERM and disconnect tests also run it with a stand-in planner (tests/fault_server.py) that
spins for exactly its budget, so their timings do not depend on the machine.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import pytest
from api_support import REPO, check_route_response, example, xy_request
from fastapi.testclient import TestClient

from service.api.app import create_app
from service.api.settings import Settings
from service.cancellation import CancelToken, cancel_scope, cancelled
from service.core.instance import Instance

MODEL_DIR = REPO / "checkpoints"
FAULT_SERVER = Path(__file__).with_name("fault_server.py")
CLK_TCK = os.sysconf("SC_CLK_TCK")


# --- helpers ---


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def server_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("UAV_ROUTE_")}
    env["PYTHONPATH"] = str(REPO)
    return env


class Server:
    """A `uav-route serve` subprocess on a free port, its output in a file."""

    def __init__(self, command: list[str], tmp_path: Path, env: dict[str, str] | None = None):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = tmp_path / f"server-{self.port}.log"
        self._log = self.log_path.open("w")
        self.proc = subprocess.Popen(
            [*command, "--host", "127.0.0.1", "--port", str(self.port)],
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=env or server_env(),
            cwd=REPO,
        )

    def wait_ready(self, timeout_s: float = 90.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, f"server exited early:\n{self.log()}"
            try:
                if httpx.get(f"{self.url}/readyz", timeout=2.0).status_code in (200, 503):
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        raise AssertionError(f"server not up within {timeout_s} s:\n{self.log()}")

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text()

    def cpu_s(self) -> float:
        """User + system CPU seconds of the server process so far (all its threads)."""
        fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / CLK_TCK

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()


@pytest.fixture
def servers(tmp_path):
    started: list[Server] = []

    def start(command: list[str]) -> Server:
        server = Server(command, tmp_path)
        started.append(server)
        return server

    yield start
    for server in started:
        server.stop()


SERVE = [sys.executable, "-m", "service.cli", "serve"]
SPINNING = [sys.executable, str(FAULT_SERVER)]


def broken_model(tmp_path: Path, how: str) -> Path:
    """A copy of the shipped model with one byte of the decoder flipped, or the encoder deleted."""
    model_dir = tmp_path / "model"
    shutil.copytree(MODEL_DIR, model_dir)
    policy = model_dir / "policy"
    if how == "flipped byte":
        path = policy / "decoder.onnx"
        data = bytearray(path.read_bytes())
        data[len(data) // 2] ^= 0xFF
        path.write_bytes(bytes(data))
    else:
        (policy / "encoder.onnx").unlink()
    return model_dir


def uniform_points(n: int, seed: int, half_width_m: float = 5000.0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-half_width_m, half_width_m, (n, 2))


# --- (a) a missing or corrupted model ---

EXPECTED_PROBLEM = {
    "flipped byte": "decoder.onnx: sha256",
    "missing file": "encoder.onnx: missing",
}


@pytest.mark.parametrize("how", list(EXPECTED_PROBLEM))
def test_broken_model_stops_start_up_with_a_clear_error(tmp_path, how):
    model_dir = broken_model(tmp_path, how)
    port = str(free_port())
    run = subprocess.run(
        [*SERVE, "--host", "127.0.0.1", "--port", port, "--model-dir", str(model_dir)],
        capture_output=True,
        text=True,
        timeout=120,
        env=server_env(),
        cwd=REPO,
    )
    output = run.stdout + run.stderr
    assert run.returncode != 0, output
    first_error = next(line for line in output.splitlines() if "ERROR" in line)
    assert "cannot start" in first_error and EXPECTED_PROBLEM[how] in first_error, output
    assert "UAV_ROUTE_DEGRADED_OK" in first_error


@pytest.mark.parametrize("how", list(EXPECTED_PROBLEM))
def test_broken_model_in_degraded_mode_serves_the_flagged_fallback(tmp_path, how):
    model_dir = broken_model(tmp_path, how)
    with TestClient(create_app(Settings(model_dir=model_dir, degraded_ok=True))) as client:
        ready = client.get("/readyz")
        assert ready.status_code == 503
        assert ready.json()["status"] == "not_ready" and ready.json()["planner"] == "classical"
        assert EXPECTED_PROBLEM[how] in ready.json()["reason"]
        payload = xy_request(uniform_points(30, 1))
        response = client.post("/route", json=payload)
        assert response.status_code == 200, response.text
        body = response.json()
        check_route_response(payload, body)
        assert body["decoding"]["fallback"] is True
        assert body["decoding"]["strategy"] in ("clarke-wright", "clarke-wright+refine")
        assert body["decoding"]["fallback_reason"].startswith("degraded mode")
        assert "uav_route_ready 0.0" in client.get("/metrics").text


# --- (b) SIGTERM while requests are in flight ---


def test_sigterm_lets_in_flight_requests_finish_then_exits_0(servers):
    server = servers(SPINNING)
    server.wait_ready()
    payload = xy_request(uniform_points(20, 2), latency_budget_ms=1500)
    in_flight = 3

    def post():
        began = time.monotonic()
        response = httpx.post(f"{server.url}/route", json=payload, timeout=30.0)
        return response, time.monotonic() - began

    with ThreadPoolExecutor(in_flight) as pool:
        futures = [pool.submit(post) for _ in range(in_flight)]
        time.sleep(0.5)  # all three sent and planning (or queued for a planning slot)
        server.proc.send_signal(signal.SIGTERM)
        refused = False
        for _ in range(20):  # new connections are refused once the shutdown has begun
            try:
                httpx.get(f"{server.url}/healthz", timeout=0.5)
            except httpx.HTTPError:
                refused = True
                break
            time.sleep(0.05)
        results = [f.result(timeout=30) for f in futures]
    for response, elapsed_s in results:
        assert response.status_code == 200, response.text
        check_route_response(payload, response.json())
        assert elapsed_s >= 1.0  # answered in full, not cut short
    assert refused
    assert server.proc.wait(timeout=30) == 0, server.log()
    log = server.log()
    assert "Finished server process" in log and "Traceback" not in log


def test_sigterm_cuts_requests_longer_than_the_shutdown_timeout(tmp_path):
    """UAV_ROUTE_SHUTDOWN_TIMEOUT_S bounds the stop: a 20 s request is cancelled, planning too."""
    env = {**server_env(), "UAV_ROUTE_SHUTDOWN_TIMEOUT_S": "1", "UAV_ROUTE_MAX_BUDGET_MS": "60000"}
    server = Server(SPINNING, tmp_path, env=env)
    try:
        server.wait_ready()
        payload = xy_request(uniform_points(20, 2), latency_budget_ms=20_000)
        with ThreadPoolExecutor(1) as pool:
            future = pool.submit(httpx.post, f"{server.url}/route", json=payload, timeout=30.0)
            time.sleep(0.5)
            stopping = time.monotonic()
            server.proc.send_signal(signal.SIGTERM)
            assert server.proc.wait(timeout=15) == 0, server.log()
            stopped_s = time.monotonic() - stopping
            try:  # cut: uvicorn answers 500 or closes the connection, never a route
                status = future.result(timeout=15).status_code
            except httpx.HTTPError:
                status = None
        assert status is None or status >= 500, status
        assert stopped_s < 5.0, stopped_s  # not the 20 s the request asked for: planning stopped
        assert "timeout graceful shutdown exceeded" in server.log()
    finally:
        server.stop()


# --- (c) a client that disconnects frees its work ---


def raw_post(url: str, payload: dict) -> socket.socket:
    """Send POST /route over a plain socket and return it (still open, answer unread)."""
    body = json.dumps(payload).encode()
    host, port = url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)), timeout=10)
    head = (
        f"POST /route HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n"
    )
    sock.sendall(head.encode() + body)
    return sock


@pytest.mark.parametrize("command", [SPINNING, SERVE], ids=["stand-in planner", "learned planner"])
def test_a_disconnected_request_stops_using_cpu(servers, command):
    server = servers(command)
    server.wait_ready()
    # sampling is anytime: it would use the whole 5 s budget (auto may finish early)
    payload = xy_request(uniform_points(150, 3), latency_budget_ms=5000, decoding="sample", samples=10_000)
    sock = raw_post(server.url, payload)
    time.sleep(0.4)
    busy_from = server.cpu_s()
    time.sleep(0.5)
    busy_cpu = server.cpu_s() - busy_from
    sock.setblocking(False)
    with pytest.raises(BlockingIOError):  # no answer yet: the request is still being planned
        sock.recv(1)
    sock.close()  # the client goes away with ~4 s of budget left
    time.sleep(0.5)  # a loop iteration, the salvage and the response the client never reads
    idle_from = server.cpu_s()
    time.sleep(1.0)
    idle_cpu = server.cpu_s() - idle_from
    assert busy_cpu > 0.15, f"the request was not planning ({busy_cpu:.2f} CPU s in 0.5 s)"
    assert idle_cpu < 0.15, f"still busy after the disconnect: {idle_cpu:.2f} CPU s in 1 s"
    # the server goes on serving, and says what happened
    assert httpx.post(f"{server.url}/route", json=example(), timeout=30).status_code == 200
    log = server.log()
    assert "client disconnected" in log and "Traceback" not in log


def test_a_disconnect_while_queued_skips_planning():
    from service.api import routes

    token = CancelToken()
    token.cancel()
    with pytest.raises(routes.ApiError) as refused:
        routes.route_sync(b"{}", "json", None, Settings(), None, time.perf_counter(), token)  # type: ignore[arg-type]
    assert refused.value.status_code == 499 and refused.value.reason == "client_closed"


# --- the cancellation token in the planning loops ---


def test_cancel_scope_is_per_thread():
    token = CancelToken()
    seen: list[bool] = []
    with cancel_scope(token):
        token.cancel()
        assert cancelled()
        thread = threading.Thread(target=lambda: seen.append(cancelled()))
        thread.start()
        thread.join()
    assert seen == [False]  # another thread (another request) is not affected
    assert not cancelled()  # nor is this thread outside the scope


def cancel_after(token: CancelToken, delay_s: float) -> threading.Timer:
    timer = threading.Timer(delay_s, token.cancel)
    timer.start()
    return timer


def test_decoding_stops_soon_after_a_cancel():
    decoding = pytest.importorskip("service.inference.decoding")
    from service.inference.onnx_policy import OnnxPolicy
    from service.inference.problems import RoutingBatch

    policy = OnnxPolicy.load(MODEL_DIR / "policy")
    instance = Instance.build([0.0, 0.0], uniform_points(100, 4))
    context = decoding.DecodeContext(policy, RoutingBatch.whole(instance))
    token = CancelToken()
    with cancel_scope(token):
        cancel_after(token, 0.2)
        began = time.perf_counter()
        decoded = decoding.Sampling(samples=10_000).decode(context, began + 30.0)
        elapsed = time.perf_counter() - began
    assert elapsed < 1.5, elapsed  # not the 30 s deadline
    assert decoded.truncated
    assert sorted(p for trip in decoded.trips for p in trip) == list(range(1, 101))


def test_local_search_and_pyvrp_stop_when_cancelled():
    from service.solvers.clarke_wright import clarke_wright_trips
    from service.solvers.local_search import SearchStats, local_search
    from service.solvers.pyvrp_adapter import run_pyvrp
    from service.solvers.refine import pyvrp_worthwhile

    instance = Instance.build([0.0, 0.0], uniform_points(200, 5))
    trips = clarke_wright_trips(instance)
    token = CancelToken()
    token.cancel()
    with cancel_scope(token):
        stats = SearchStats()
        assert sorted(
            map(sorted, local_search(instance, trips, time.perf_counter() + 30, stats=stats))
        ) == sorted(map(sorted, trips))
        assert stats.evaluated_nodes == 0
        assert not pyvrp_worthwhile(instance, time.perf_counter() + 30)
        began = time.perf_counter()
        run = run_pyvrp(instance, began + 30.0, initial_routes=trips)
        assert time.perf_counter() - began < 2.0 and run.iterations <= 1
