"""How a refinement deadline is split between our local search and PyVRP.

`refine` improves feasible trips until a deadline with one of `REFINE_METHODS`:
"numpy" (our local search), "pyvrp" (PyVRP seeded with the trips) or "auto" (both:
our search first, then PyVRP for the time left; on large instances one exhaustive pass of
PyVRP's local search in our search's place when it fits; with a long budget PyVRP first runs
once from its own start, otherwise on large instances first once with a trip fewer). Every
timing figure used here (PyVRP's set-up and pass, how long before the deadline its search
must stop, when a cold start or a search for a trip fewer pays) is read from
`service.timing.TIMING`, where it is recorded with its measurement.
"""

from __future__ import annotations

import math
import time

import numpy as np

from service.cancellation import cancelled
from service.core.instance import Instance
from service.core.trips import order_trips, trip_distances_m, trips_mission_time_s
from service.solvers.local_search import local_search
from service.solvers.uncut_pace import UNCUT_PACE, pass_predicted_s, setup_predicted_s
from service.timing import TIMING

REFINE_METHODS = ("auto", "numpy", "pyvrp")


def refine(
    instance: Instance,
    trips,
    deadline: float,
    method: str = "auto",
    seed: int = 0,
    patience_s: float | None = None,
) -> list[list[int]]:
    """Improve feasible trips until `deadline` (time.perf_counter()); returns ordered trips,
    never worse in mission time.

    "numpy": our local search; "pyvrp": PyVRP seeded with the trips; "auto": our local
    search (stopped early enough to leave PyVRP its minimum on small instances, see
    `_local_search_deadline`), then PyVRP seeded with its result for the time left when
    that pays for PyVRP's set-up. On large instances, when `pyvrp_pass_first_neighbours` finds
    a neighbourhood that fits, one exhaustive pass of PyVRP's local search over it takes our
    search's place. When `cold_start_pays`, PyVRP first runs from its own start for half of
    the time left and the better route seeds the second half; otherwise, when
    `fewer_trips_pays`, PyVRP first looks for a route with one trip fewer
    (`_better_of_one_trip_fewer`). PyVRP stops early
    after `patience_s` without improvement (None: it runs to the deadline).
    """
    if method not in REFINE_METHODS:
        raise ValueError(f"unknown refine method {method!r}; choose one of {', '.join(REFINE_METHODS)}")
    if method == "pyvrp":
        return refine_with_pyvrp(instance, trips, deadline, seed, patience_s)
    pass_neighbours = (
        pyvrp_pass_first_neighbours(instance, deadline, len(trips)) if method == "auto" else None
    )
    if pass_neighbours:
        from service.solvers.pyvrp_adapter import local_search_pass, pyvrp_setup

        setup = pyvrp_setup(instance, seed, pass_neighbours)
        start = order_trips(instance, trips)
        passed = order_trips(instance, local_search_pass(setup, instance, start))
        return _then_pyvrp(instance, _shorter(instance, passed, start), deadline, seed, patience_s, setup)
    search_deadline = _local_search_deadline(instance, deadline, method)
    if search_deadline is None:  # decided once: PyVRP alone, not checked again a moment later
        return refine_with_pyvrp(instance, trips, deadline, seed, patience_s, worthwhile=True)
    improved = local_search(instance, trips, search_deadline, seed=seed)
    if method == "auto":
        if not pyvrp_worthwhile(instance, pyvrp_stop(instance, deadline)):
            return _wider_search(instance, improved, deadline, seed)
        return _then_pyvrp(instance, improved, deadline, seed, patience_s)
    return improved


def _then_pyvrp(
    instance: Instance,
    trips: list[list[int]],
    deadline: float,
    seed: int,
    patience_s: float | None,
    setup=None,
) -> list[list[int]]:
    """The PyVRP part of "auto" from ordered `trips`: a cold start or a search for a trip
    fewer first when one pays, then PyVRP warm-started from the better route to the deadline.
    `setup` is PyVRP's, when already built (then the warm start needs only search time)."""
    from service.solvers.pyvrp_adapter import pyvrp_setup

    worthwhile = setup is not None
    if cold_start_pays(instance, deadline):
        setup = setup or pyvrp_setup(instance, seed)  # one set-up for both halves
        trips = _better_of_a_cold_start(instance, trips, deadline, seed, patience_s, setup)
    elif fewer_trips_pays(instance, deadline, trips):
        setup = setup or pyvrp_setup(instance, seed)
        trips = _better_of_one_trip_fewer(instance, trips, deadline, setup)
        worthwhile = True
    return refine_with_pyvrp(
        instance, trips, deadline, seed, patience_s, setup, ordered=True, worthwhile=worthwhile
    )


WIDE_NEIGHBOURS = 24  # from our search's local optimum (10 neighbours) on short-trip maps at
# n = 500-1000: -0.8 to -1.7 % more in 35-280 ms; 40 neighbours reach -2 to -3.7 % in 160-490 ms


def _wider_search(instance: Instance, trips, deadline: float, seed: int) -> list[list[int]]:
    """When PyVRP will not run, the time left goes to our search over `WIDE_NEIGHBOURS`
    neighbours, if it is more than `TIMING.wide_search_min` (the search's set-up); `trips` are
    ordered (as `local_search` returns them)."""
    left_ms = (deadline - time.perf_counter()) * 1000.0
    if left_ms < TIMING.wide_search_min.ms(instance.n_points) or cancelled():
        return trips
    return local_search(instance, trips, deadline, neighbours=WIDE_NEIGHBOURS, seed=seed)


def refine_with_pyvrp(
    instance: Instance,
    trips,
    deadline: float,
    seed: int = 0,
    patience_s: float | None = None,
    setup=None,
    ordered: bool = False,
    worthwhile: bool = False,
) -> list[list[int]]:
    """Seed PyVRP with `trips`, run it until `deadline`; the better (mission time) of seed and
    result, ordered by `order_trips` (`ordered`: the trips already are; not done again).

    PyVRP's search stops `pyvrp_overrun_s` before the deadline, or earlier when its
    slowest pass so far would run past that (`run_pyvrp(look_ahead=True)`), or after
    `patience_s` without a better route (None: never). When too little time is left to
    set PyVRP up, the seed comes back unchanged (`worthwhile`: the caller has just decided it
    is). `setup` (pyvrp_adapter.PyvrpSetup) reuses an earlier run's PyVRP data and local search.
    """
    from service.solvers.pyvrp_adapter import run_pyvrp

    seed_trips = [list(t) for t in trips] if ordered else order_trips(instance, trips)
    search_deadline = pyvrp_stop(instance, deadline)
    if not worthwhile and not pyvrp_worthwhile(instance, search_deadline):
        return seed_trips
    run = run_pyvrp(
        instance,
        search_deadline,
        seed=seed,
        initial_routes=seed_trips,
        patience_s=patience_s,
        setup=setup,
        look_ahead=True,
    )
    if run.trips is None:
        return seed_trips
    return _shorter(instance, order_trips(instance, run.trips), seed_trips)


def warm_up_uncut_steps(instance: Instance, seed: int = 0) -> None:
    """Run PyVRP's set-up and one exhaustive pass from Clarke-Wright on `instance`: their
    first-call costs are paid, and `UNCUT_PACE` has a first observation of this machine."""
    from service.solvers.clarke_wright import clarke_wright_trips
    from service.solvers.pyvrp_adapter import local_search_pass, pyvrp_setup

    local_search_pass(
        pyvrp_setup(instance, seed), instance, order_trips(instance, clarke_wright_trips(instance))
    )


def pyvrp_overrun_s(n_points: int) -> float:
    """How long before the deadline PyVRP's search must stop: it checks its stop between
    iterations and then converts and checks the route (`TIMING.pyvrp_overrun`)."""
    return TIMING.pyvrp_overrun.s(n_points)


def pyvrp_stop(instance: Instance, deadline: float) -> float:
    """When PyVRP's search must stop for its route to be back by `deadline`."""
    return deadline - pyvrp_overrun_s(instance.n_points)


def pyvrp_setup_s(n_points: int) -> float:
    """PyVRP's set-up time (data, neighbours, operators) on this machine, with margin: the
    timing model's prediction times the pace the set-ups and passes have run at (`UNCUT_PACE`)."""
    return UNCUT_PACE.pace * setup_predicted_s(n_points)


def pyvrp_worthwhile(instance: Instance, deadline: float) -> bool:
    """Enough time left to set PyVRP up and then search at least as long."""
    return deadline - time.perf_counter() > 2.0 * pyvrp_setup_s(instance.n_points) and not cancelled()


def _local_search_deadline(instance: Instance, deadline: float, method: str) -> float | None:
    """When our local search must stop. For "auto" up to `TIMING.pyvrp_setup_small_max_points`
    points, and whenever PyVRP fits at all, `TIMING.local_search_leaves_pyvrp_setups` PyVRP
    set-ups before PyVRP's stop, or None (PyVRP alone) when that would leave our search less
    than one set-up's time; otherwise (and for "numpy") at `deadline`."""
    n = instance.n_points
    if method != "auto" or n > TIMING.pyvrp_setup_small_max_points:
        return deadline
    pyvrp_from = pyvrp_stop(instance, deadline)
    if not pyvrp_worthwhile(instance, pyvrp_from):
        return deadline  # PyVRP will not run: our search has it all
    stop = pyvrp_from - TIMING.local_search_leaves_pyvrp_setups * pyvrp_setup_s(n)
    if stop - time.perf_counter() < pyvrp_setup_s(n):
        return None  # too little time for both: PyVRP alone
    return stop


def cold_start_pays(instance: Instance, deadline: float) -> bool:
    """Whether PyVRP's time before its stop is long enough (`TIMING.pyvrp_cold_start_min_s`)
    to run half of it from PyVRP's own start before the warm start from our search.

    A warm start keeps its number of trips, which PyVRP's own construction can change;
    that construction cannot be cut short.
    """
    left_s = pyvrp_stop(instance, deadline) - time.perf_counter()
    return left_s >= TIMING.pyvrp_cold_start_min_s(instance.n_points) and not cancelled()


def pyvrp_pass_first_neighbours(instance: Instance, deadline: float, n_trips: int) -> int | None:
    """Above `TIMING.pyvrp_setup_small_max_points` points (no start state), the widest PyVRP
    neighbourhood (granular neighbours per client, of those `TIMING.pyvrp_pass_first` has
    measured) for which PyVRP's set-up and one exhaustive pass of its local search from
    `n_trips` trips (neither can be cut short) are predicted to take at most its `share` of
    the time before PyVRP's stop; None when none fits (then our search goes first).

    That pass (C++) reaches a better local optimum from the classical start, sooner, than our
    search (Python) at n = 500-1000, and leaves PyVRP's iterated search, over the same
    neighbourhood, the rest of the time. The timing model measures 50 neighbours (PyVRP's
    default); a narrower pass was judged and left out (its `measured` text says why).
    """
    n = instance.n_points
    if n <= TIMING.pyvrp_setup_small_max_points or instance.start is not None:
        return None
    left_s = pyvrp_stop(instance, deadline) - time.perf_counter()
    for num_neighbours in sorted(TIMING.pyvrp_pass_first_per_point_trip_ms, reverse=True):
        predicted_s = pyvrp_setup_s(n) + UNCUT_PACE.pace * pass_predicted_s(n, n_trips, num_neighbours)
        if predicted_s <= TIMING.pyvrp_pass_first_share * left_s:
            return None if cancelled() else num_neighbours
    return None


def fewer_trips_pays(instance: Instance, deadline: float, trips) -> bool:
    """Whether to search for a route with one trip fewer first: from `TIMING.fewer_trips_min_points`
    points, with two trips or more, no start state, and at least `TIMING.fewer_trips_min_ms` of
    PyVRP time before its stop.

    On maps where a trip reaches only a few points past a long commute (the base at a corner),
    PyVRP's search from our trips keeps their number: no single move empties a trip while
    every trip stays within range. Told to use one vehicle fewer, its penalised search often
    finds a feasible route with a trip fewer, and that trip's commute is saved.
    """
    if instance.n_points < TIMING.fewer_trips_min_points or len(trips) < 2 or instance.start is not None:
        return False
    left_ms = (pyvrp_stop(instance, deadline) - time.perf_counter()) * 1000.0
    return left_ms >= TIMING.fewer_trips_min_ms and not cancelled()


def one_trip_fewer_seed(instance: Instance, trips) -> list[list[int]]:
    """`trips` without the shortest one, whose points go one by one (farthest from the base
    first) to where they lengthen a trip least, range ignored: a start for PyVRP's penalised
    search with one vehicle fewer, which repairs what runs over."""
    d = instance.distance_matrix_m
    kept = [list(t) for t in trips]
    gone = kept.pop(int(np.argmin(trip_distances_m(instance, kept))))
    for point in sorted(gone, key=lambda p: -d[0, p]):
        best = (math.inf, 0, 0)
        for k, trip in enumerate(kept):
            path = np.asarray([0, *trip, 0])
            added = d[path[:-1], point] + d[point, path[1:]] - d[path[:-1], path[1:]]
            at = int(np.argmin(added))
            if added[at] < best[0]:
                best = (float(added[at]), k, at)
        kept[best[1]].insert(best[2], int(point))
    return kept


def _better_of_one_trip_fewer(
    instance: Instance, trips: list[list[int]], deadline: float, setup
) -> list[list[int]]:
    """PyVRP with one vehicle fewer than `trips` has (ordered, as `local_search` returns them),
    from `one_trip_fewer_seed`, for `TIMING.fewer_trips_share` of the time before PyVRP's stop;
    the better (mission time) of its route and `trips`, ordered."""
    from service.solvers.pyvrp_adapter import run_pyvrp, with_vehicles

    now = time.perf_counter()
    until = now + TIMING.fewer_trips_share * (pyvrp_stop(instance, deadline) - now)
    fewer = with_vehicles(setup, instance, len(trips) - 1)
    run = run_pyvrp(
        instance, until, initial_routes=one_trip_fewer_seed(instance, trips), setup=fewer, look_ahead=True
    )
    if run.trips is None:
        return trips
    return _shorter(instance, order_trips(instance, run.trips), trips)


def _better_of_a_cold_start(
    instance: Instance,
    trips: list[list[int]],
    deadline: float,
    seed: int,
    patience_s: float | None,
    setup=None,
) -> list[list[int]]:
    """PyVRP from its own start for half the time left; the better (mission time) of it and
    `trips` (ordered, as `local_search` returns them), ordered."""
    from service.solvers.pyvrp_adapter import run_pyvrp

    now = time.perf_counter()
    middle = now + (pyvrp_stop(instance, deadline) - now) / 2.0
    run = run_pyvrp(instance, middle, seed=seed, patience_s=patience_s, setup=setup, look_ahead=True)
    if run.trips is None:
        return trips
    cold = order_trips(instance, run.trips)
    return _shorter(instance, cold, trips)


def _shorter(instance: Instance, found: list[list[int]], trips: list[list[int]]) -> list[list[int]]:
    """`found` when its mission time is shorter than `trips`' (both ordered), else `trips`."""
    return found if trips_mission_time_s(instance, found) < trips_mission_time_s(instance, trips) else trips


__all__ = [
    "REFINE_METHODS",
    "cold_start_pays",
    "fewer_trips_pays",
    "one_trip_fewer_seed",
    "pyvrp_overrun_s",
    "pyvrp_pass_first_neighbours",
    "pyvrp_setup_s",
    "pyvrp_stop",
    "pyvrp_worthwhile",
    "refine",
    "refine_with_pyvrp",
    "warm_up_uncut_steps",
]
