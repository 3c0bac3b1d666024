import socket
import threading
import time

import numpy as np
import pytest

from service.core import ChargerParams, Instance

LIMITED_CHARGER = ChargerParams(max_charge_power_w=87.6)


@pytest.fixture(autouse=True)
def fresh_uncut_pace():
    """Each test starts with PyVRP's uncut steps at the timing model's pace: the process-wide
    pace (`service.solvers.uncut_pace.UNCUT_PACE`) follows whatever ran before, and a test's
    refinement decisions must not depend on the tests that ran before it."""
    from service.solvers.uncut_pace import UNCUT_PACE

    UNCUT_PACE.reset()
    yield UNCUT_PACE
    UNCUT_PACE.reset()


@pytest.fixture
def api_example() -> Instance:
    """The API.md example: two points, default (paper) charger."""
    return Instance.build([0.0, 0.0], [[1200.0, -350.0], [80.0, 4100.0]])


def uniform_instance(n: int, seed: int, half_width_m: float = 5000.0, charger=None) -> Instance:
    rng = np.random.default_rng(seed)
    return Instance.build([0.0, 0.0], rng.uniform(-half_width_m, half_width_m, (n, 2)), charger=charger)


@pytest.fixture
def captured_train_configs(monkeypatch):
    """`model_export.train.main` without training: the TrainConfigs it would run, in order."""
    import model_export.train as train_module

    seen = []

    class Capture:
        def __init__(self, cfg, resume=None):
            seen.append(cfg)

        def run(self):
            pass

    monkeypatch.setattr(train_module, "Trainer", Capture)
    return seen


@pytest.fixture(scope="module")
def client():
    """A test client of the app in degraded mode (no model needed); modules that need another
    app define their own `client`."""
    from fastapi.testclient import TestClient

    from service.api.app import create_app
    from service.api.settings import Settings

    with TestClient(create_app(Settings(degraded_ok=True))) as test_client:
        yield test_client


@pytest.fixture(scope="module")
def served_app():
    """The app (degraded mode allowed) served by uvicorn on a free local port; its base URL."""
    import uvicorn

    from service.api.app import create_app
    from service.api.settings import Settings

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
