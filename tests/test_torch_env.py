"""The trainer's batched torch environment agrees with the numpy core (masks and costs)."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from model_export.data import sample_instances  # noqa: E402
from model_export.env import RoutingEnv, mission_time_s, physics_constants  # noqa: E402
from service.core import ChargerParams, Instance, evaluate_route  # noqa: E402
from service.core.state import DecodingState, routes_from_steps  # noqa: E402


@pytest.mark.parametrize("seed, n", [(0, 12), (1, 30), (2, 50)])
def test_masks_and_lengths_match_numpy_state(seed, n):
    rng = np.random.default_rng(seed)
    batch = sample_instances(rng, 4, n)
    rollouts = 3
    env = RoutingEnv(torch.tensor(batch.coords), torch.tensor(batch.range_norm), rollouts)
    states = [
        DecodingState.initial(batch.coords[b], batch.range_norm[b], batch_size=rollouts) for b in range(4)
    ]
    steps = []
    while not env.all_finished():
        torch_mask = env.mask().numpy()
        choice = np.zeros((4, rollouts), dtype=np.int64)
        for b, state in enumerate(states):
            np_mask = state.mask()
            assert (np_mask == torch_mask[b]).all()
            choice[b] = [rng.choice(np.flatnonzero(m)) for m in np_mask]
            states[b] = state.update(choice[b])
        env.step(torch.tensor(choice))
        steps.append(choice)
    for b, state in enumerate(states):
        np.testing.assert_allclose(env.length[b].numpy(), state.length, rtol=1e-12)
        assert state.finished.all()


@pytest.mark.parametrize(
    "charger", [ChargerParams(), ChargerParams(max_charge_power_w=87.6)], ids=["paper", "limited"]
)
@pytest.mark.parametrize("recharge", [False, True])
def test_mission_time_matches_evaluator(charger, recharge):
    rng = np.random.default_rng(5)
    n = 20
    instances = [
        Instance.build(
            [0, 0], rng.uniform(-4000, 4000, (n, 2)), charger=charger, recharge_after_last_trip=recharge
        )
        for _ in range(3)
    ]
    routes = []
    for inst in instances:
        state = DecodingState.initial(inst.coords_m, inst.max_trip_distance_m)
        steps = []
        while not state.finished.all():
            choice = np.array([rng.choice(np.flatnonzero(m)) for m in state.mask()])
            steps.append(choice)
            state = state.update(choice)
        routes.append(routes_from_steps(np.stack(steps, axis=1))[0])
    width = max(len(r) for r in routes) + 3
    padded = torch.tensor([r + [0] * (width - len(r)) for r in routes])
    coords = torch.tensor(np.stack([inst.coords_m for inst in instances]))
    got = mission_time_s(coords, padded, physics_constants(instances[0])).numpy()
    want = [evaluate_route(inst, r).mission_time_s for inst, r in zip(instances, routes)]
    np.testing.assert_allclose(got, want, rtol=1e-9)
