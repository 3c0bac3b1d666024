import numpy as np
import pytest

from service.core import ChargerParams, Instance

LIMITED_CHARGER = ChargerParams(max_charge_power_w=87.6)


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
