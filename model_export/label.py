"""Strong-teacher labels: seeded training-distribution instances solved by PyVRP (issue 29, item 1).

`uav-route label --out DIR` draws instances as the trainer does (`model_export.data`:
uniform or clustered points, base at the centre, a corner or inside, the trip range
drawn log-uniformly from 2 to the tour estimate), n from a size mix over the training
range 10-200, and solves each with the service's PyVRP adapter
(`service.solvers.pyvrp_adapter.solve_pyvrp`: one vehicle type of max distance R, trips
ordered for mission time) at a per-size time limit (`LIMITS_MS`, chosen by
`--calibrate` so the labels are within about 0.5 % of PyVRP with 10 s). Instance
(shard s, index i) is drawn from `SeedSequence([seed, s, i])` alone, so any one can be
redrawn. Shards are solved in parallel (`--workers`, one single-threaded process each),
written atomically (tmp file + rename) as `np.savez_compressed` files, skipped when
present on a restart, and listed with their sha256 in `manifest.json`. `load_shards`
and `iter_labels` read them back for training.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from model_export.data import (
    BASE_PLACEMENTS,
    POINT_LAYOUTS,
    InstanceBatch,
    sample_instances,
    service_instances,
)

SCHEMA = "uav-route-labels/1"
MANIFEST = "manifest.json"
REFERENCE_MS = 10_000.0

# Per-size PyVRP time limits (ms, the adapter's limit: data building included), linear in
# n between the points and constant outside them (n = 10-19 gets n = 20's). Chosen from
# CALIBRATION below, measured 2026-12-17 with `uav-route label --calibrate` (defaults,
# seed 777: 16 / 12 / 10 / 6 instances at n = 20 / 50 / 100 / 200) and a check of the
# interpolation (`--calib-sizes 150,200 --calib-counts 6,6 --calib-limits
# "150:2250;200:4000" --calib-seed 778`), one niced process on the 2-core dev machine
# shared with other jobs: for each size the shortest measured limit whose mean
# mission-time gap to PyVRP with 10 s (same instance, same solver seed) is within 0.5 %
# (n = 50: 250 ms gave +0.59 %, n = 200: 2 s +0.64 %; the interpolated 2.25 s at n = 150
# gave +0.26 %, max +1.48 %). On this distribution the default charger leaves no hover
# time, so the mission-time gap equals the distance gap.
LIMITS_MS: dict[int, float] = {20: 100.0, 50: 500.0, 100: 500.0, 200: 4000.0}

# The measurement behind LIMITS_MS: per size and limit, the instances measured, the mean /
# max mission-time gap and mean distance gap (%) to PyVRP with 10 s, and the calibration seed.
# fmt: off
CALIBRATION: list[dict] = [
    {"n": 20, "limit_ms": 100.0, "instances": 16, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 0.101, "seed": 777},
    {"n": 20, "limit_ms": 250.0, "instances": 16, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 0.251, "seed": 777},
    {"n": 20, "limit_ms": 500.0, "instances": 16, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 0.501, "seed": 777},
    {"n": 20, "limit_ms": 1000.0, "instances": 16, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 1.001, "seed": 777},
    {"n": 50, "limit_ms": 250.0, "instances": 12, "mean_gap_pct": 0.588, "max_gap_pct": 7.056, "mean_distance_gap_pct": 0.588, "mean_wall_s": 0.251, "seed": 777},
    {"n": 50, "limit_ms": 500.0, "instances": 12, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 0.501, "seed": 777},
    {"n": 50, "limit_ms": 1000.0, "instances": 12, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 1.001, "seed": 777},
    {"n": 50, "limit_ms": 2000.0, "instances": 12, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 2.002, "seed": 777},
    {"n": 100, "limit_ms": 500.0, "instances": 10, "mean_gap_pct": 0.032, "max_gap_pct": 0.188, "mean_distance_gap_pct": 0.032, "mean_wall_s": 0.502, "seed": 777},
    {"n": 100, "limit_ms": 1000.0, "instances": 10, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 1.002, "seed": 777},
    {"n": 100, "limit_ms": 2000.0, "instances": 10, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 2.002, "seed": 777},
    {"n": 100, "limit_ms": 4000.0, "instances": 10, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 4.002, "seed": 777},
    {"n": 200, "limit_ms": 1000.0, "instances": 6, "mean_gap_pct": 0.788, "max_gap_pct": 3.48, "mean_distance_gap_pct": 0.788, "mean_wall_s": 1.003, "seed": 777},
    {"n": 200, "limit_ms": 2000.0, "instances": 6, "mean_gap_pct": 0.643, "max_gap_pct": 3.48, "mean_distance_gap_pct": 0.643, "mean_wall_s": 2.008, "seed": 777},
    {"n": 200, "limit_ms": 4000.0, "instances": 6, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 4.003, "seed": 777},
    {"n": 150, "limit_ms": 2250.0, "instances": 6, "mean_gap_pct": 0.259, "max_gap_pct": 1.478, "mean_distance_gap_pct": 0.259, "mean_wall_s": 2.253, "seed": 778},
    {"n": 200, "limit_ms": 4000.0, "instances": 6, "mean_gap_pct": 0.0, "max_gap_pct": 0.0, "mean_distance_gap_pct": 0.0, "mean_wall_s": 4.004, "seed": 778},
]
# fmt: on

# n bands (inclusive) and weights: the training range 10-200, weighted toward n = 20-100.
DEFAULT_SIZES = "10-19:0.05,20-100:0.65,101-200:0.30"


def parse_sizes(spec: str) -> list[tuple[int, int, float]]:
    """'10-19:0.05,20-100:0.65' (or '50', '10-15') -> [(lo, hi, weight)], weights summing to 1."""
    bands = []
    for part in spec.split(","):
        rng_part, _, weight = part.strip().partition(":")
        lo, _, hi = rng_part.partition("-")
        lo_i, hi_i = int(lo), int(hi or lo)
        w = float(weight or 1.0)
        if not (1 <= lo_i <= hi_i) or w <= 0:
            raise ValueError(f"bad size band {part!r}")
        bands.append((lo_i, hi_i, w))
    total = sum(w for _, _, w in bands)
    return [(lo, hi, w / total) for lo, hi, w in bands]


def limit_ms(n: int, limits: dict[int, float] | None = None) -> float:
    """The time limit for size n: `limits` (default LIMITS_MS) interpolated linearly in n."""
    table = sorted((limits or LIMITS_MS).items())
    xs = np.array([k for k, _ in table], dtype=float)
    ys = np.array([v for _, v in table], dtype=float)
    return float(np.interp(n, xs, ys))


@dataclass(frozen=True)
class Drawn:
    """One drawn instance in the policy's frame, and what it was drawn from."""

    coords: np.ndarray  # (n+1, 2) normalised, base at the origin
    range_norm: float
    layout: int  # index into POINT_LAYOUTS
    placement: int  # index into BASE_PLACEMENTS
    solver_seed: int

    @property
    def n(self) -> int:
        return len(self.coords) - 1

    def instance(self):
        """(service Instance, metres per normalised unit), as `model_export.data.service_instances`."""
        batch = InstanceBatch(coords=self.coords[None], range_norm=np.array([self.range_norm]))
        return service_instances(batch)[0]


def draw_instance(seed: int, shard: int, index: int, sizes, n: int | None = None) -> Drawn:
    """Instance `index` of shard `shard` under master seed `seed`: its own SeedSequence, so
    reproducible from the three numbers alone. n from the size bands unless given."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(shard), int(index)]))
    band = int(rng.choice(len(sizes), p=[w for _, _, w in sizes]))
    lo, hi, _ = sizes[band]
    drawn_n = int(rng.integers(lo, hi + 1))
    n = drawn_n if n is None else int(n)
    layout = int(rng.integers(0, len(POINT_LAYOUTS)))
    placement = int(rng.integers(0, len(BASE_PLACEMENTS)))
    solver_seed = int(rng.integers(0, 2**31 - 1))
    batch = sample_instances(rng, 1, n, POINT_LAYOUTS[layout], BASE_PLACEMENTS[placement])
    return Drawn(batch.coords[0], float(batch.range_norm[0]), layout, placement, solver_seed)


def solve_label(instance, time_limit_ms: float, seed: int, retries: int = 3):
    """PyVRP's route (mission-time ordered) at the limit, doubling the limit when nothing
    feasible was found; (route, wall seconds, limit used in ms)."""
    from service.solvers.errors import SolverTimeout
    from service.solvers.pyvrp_adapter import solve_pyvrp

    start = time.perf_counter()
    for attempt in range(retries + 1):
        used = time_limit_ms * 2**attempt
        try:
            route = solve_pyvrp(instance, used, seed=seed)
            return route, time.perf_counter() - start, used
        except SolverTimeout:
            if attempt == retries:
                raise
    raise AssertionError("unreachable")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _atomic_write_bytes(path: Path, writer) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            writer(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def shard_name(shard: int) -> str:
    return f"shard-{shard:05d}.npz"


def shard_count(config: dict, shard: int) -> int:
    return min(config["shard_size"], config["count"] - shard * config["shard_size"])


def _solve_shard(task: tuple[dict, int, str]) -> dict:
    """Solve and write one shard (a worker's unit of work); returns its manifest entry."""
    config, shard, out_dir = task
    from service.core.evaluate import evaluate_route

    sizes = [tuple(b) for b in config["sizes"]]
    limits = {int(k): float(v) for k, v in config["limits_ms"].items()}
    count = shard_count(config, shard)
    rows = {k: [] for k in ("n", "range_norm", "scale_m", "layout", "placement", "solver_seed")}
    rows.update({k: [] for k in ("mission_time_s", "distance_m", "distance_norm", "n_trips")})
    rows.update({k: [] for k in ("solve_s", "time_limit_ms")})
    coords, routes = [], []
    began = time.time()
    for index in range(count):
        drawn = draw_instance(config["seed"], shard, index, sizes)
        instance, scale_m = drawn.instance()
        fixed = config.get("time_limit_ms")
        budget = float(fixed) if fixed is not None else limit_ms(drawn.n, limits) * config["limit_scale"]
        route, wall_s, used_ms = solve_label(instance, budget, drawn.solver_seed)
        evaluation = evaluate_route(instance, route)  # raises on an infeasible route
        coords.append(drawn.coords)
        routes.append(np.asarray(route, dtype=np.int32))
        for key, value in (
            ("n", drawn.n),
            ("range_norm", drawn.range_norm),
            ("scale_m", scale_m),
            ("layout", drawn.layout),
            ("placement", drawn.placement),
            ("solver_seed", drawn.solver_seed),
            ("mission_time_s", evaluation.mission_time_s),
            ("distance_m", evaluation.distance_m),
            ("distance_norm", evaluation.distance_m / scale_m),
            ("n_trips", len(evaluation.trips)),
            ("solve_s", wall_s),
            ("time_limit_ms", used_ms),
        ):
            rows[key].append(value)
    dtypes = {"n": np.int32, "layout": np.uint8, "placement": np.uint8, "solver_seed": np.int64}
    dtypes["n_trips"] = np.int32
    arrays = {k: np.asarray(v, dtype=dtypes.get(k, np.float64)) for k, v in rows.items()}
    arrays["coords"] = np.concatenate(coords).astype(np.float64)
    arrays["coord_offsets"] = np.concatenate([[0], np.cumsum([len(c) for c in coords])]).astype(np.int64)
    arrays["routes"] = np.concatenate(routes)
    arrays["route_offsets"] = np.concatenate([[0], np.cumsum([len(r) for r in routes])]).astype(np.int64)
    arrays["seed_key"] = np.array([[config["seed"], shard, i] for i in range(count)], dtype=np.int64)
    path = Path(out_dir) / shard_name(shard)
    _atomic_write_bytes(path, lambda fh: np.savez_compressed(fh, **arrays))
    return _shard_entry(path, shard, arrays, time.time() - began)


def _shard_entry(path: Path, shard: int, arrays, wall_s: float | None) -> dict:
    n = arrays["n"]
    return {
        "file": path.name,
        "shard": shard,
        "count": int(len(n)),
        "sha256": _sha256(path),
        "n_hist": {str(k): int(v) for k, v in zip(*np.unique(n, return_counts=True))},
        "solve_s_sum": float(np.sum(arrays["solve_s"])),
        "wall_s": wall_s,
    }


def _git_commit() -> dict:
    root = Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "diff", "--quiet", "HEAD", "--", "model_export", "service"], cwd=root
        ).returncode
        return {"commit": commit, "dirty": bool(dirty)}
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "dirty": None}


def _pyvrp_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pyvrp")
    except PackageNotFoundError:
        import pyvrp

        return getattr(pyvrp, "__version__", "unknown")


def _write_manifest(out: Path, manifest: dict) -> None:
    text = json.dumps(manifest, indent=2, sort_keys=False) + "\n"
    _atomic_write_bytes(out / MANIFEST, lambda fh: fh.write(text.encode()))


def _compatible(old: dict, new: dict) -> str | None:
    """Why an existing manifest's settings cannot be continued with `new` (None: they can)."""
    a = {k: v for k, v in old.items() if k != "count"}
    b = {k: v for k, v in new.items() if k != "count"}
    if a != b:
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        return f"settings differ ({', '.join(diff)})"
    if old["count"] != new["count"] and old["count"] % old["shard_size"]:
        return "count differs and the old last shard is partial"
    return None


def run_labels(
    out: str | Path,
    count: int,
    seed: int = 0,
    shard_size: int = 200,
    sizes: str = DEFAULT_SIZES,
    workers: int | None = None,
    time_limit_ms: float | None = None,
    limit_scale: float = 1.0,
    log=print,
) -> dict:
    """Generate (or continue) a label set in `out`; returns {'solved': [...], 'skipped': [...]}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    config = {
        "seed": int(seed),
        "count": int(count),
        "shard_size": int(shard_size),
        "sizes": [list(b) for b in parse_sizes(sizes)],
        "sizes_spec": sizes,
        "limits_ms": {str(k): v for k, v in sorted(LIMITS_MS.items())},
        "limit_scale": float(limit_scale),
        "time_limit_ms": None if time_limit_ms is None else float(time_limit_ms),
    }
    manifest_path = out / MANIFEST
    if manifest_path.exists():
        old = json.loads(manifest_path.read_text())
        reason = _compatible(old["config"], config)
        if reason:
            raise SystemExit(f"{out} holds labels made with other settings: {reason}; use a new --out")
        manifest = old
        manifest["config"] = config
    else:
        manifest = {
            "schema": SCHEMA,
            "config": config,
            "solver": {
                "name": "pyvrp",
                "version": _pyvrp_version(),
                "adapter": "service.solvers.pyvrp_adapter",
            },
            "reference_ms": REFERENCE_MS,
            "calibration": CALIBRATION,
            "code": _git_commit(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "shards": {},
        }
    n_shards = -(-count // shard_size)
    shards = manifest["shards"]
    pending, skipped = [], []
    for shard in range(n_shards):
        path = out / shard_name(shard)
        if path.exists():
            skipped.append(shard)
            if path.name not in shards:  # written, but the run stopped before the manifest
                with np.load(path) as z:
                    shards[path.name] = _shard_entry(
                        path, shard, {"n": z["n"], "solve_s": z["solve_s"]}, None
                    )
        else:
            pending.append(shard)
    manifest["updated"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    _write_manifest(out, manifest)
    log(f"label: {n_shards} shards of {shard_size}; {len(skipped)} done, {len(pending)} to solve")
    workers = max(1, min(workers or os.cpu_count() or 1, len(pending) or 1))
    tasks = [(config, shard, str(out)) for shard in pending]
    solved = []

    def finished(entry: dict) -> None:
        shards[entry["file"]] = entry
        manifest["updated"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        manifest["shards"] = dict(sorted(shards.items()))
        _write_manifest(out, manifest)
        solved.append(entry["shard"])
        rate = entry["count"] / max(entry["wall_s"], 1e-9) * 3600.0
        log(
            f"label: {entry['file']} {entry['count']} instances in {entry['wall_s']:.0f} s "
            f"({rate:.0f}/h per worker), {len(solved)}/{len(pending)} shards this run"
        )

    if workers == 1:
        for task in tasks:
            finished(_solve_shard(task))
    elif tasks:
        import multiprocessing

        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
        with multiprocessing.get_context("spawn").Pool(workers, maxtasksperchild=8) as pool:
            for entry in pool.imap_unordered(_solve_shard, tasks):
                finished(entry)
    return {"solved": sorted(solved), "skipped": skipped}


# ---- reading ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Label:
    """One labelled instance: the policy-frame coords and range, and PyVRP's route (0 ... 0)."""

    coords: np.ndarray
    range_norm: float
    scale_m: float
    route: np.ndarray
    mission_time_s: float
    distance_norm: float
    seed_key: tuple[int, int, int]

    def trips(self) -> list[list[int]]:
        from service.core.trips import route_to_trips

        return route_to_trips(self.route.tolist())

    def instance(self):
        """The service Instance the route was solved on (as `service_instances` builds it)."""
        batch = InstanceBatch(coords=self.coords[None], range_norm=np.array([self.range_norm]))
        return service_instances(batch)[0][0]


def load_shards(directory: str | Path, verify: bool = True) -> Iterator[dict[str, np.ndarray]]:
    """Each shard of a label set (manifest order) as a dict of its arrays plus 'file';
    `verify` checks each file's sha256 against the manifest first."""
    directory = Path(directory)
    manifest = json.loads((directory / MANIFEST).read_text())
    for name, entry in sorted(manifest["shards"].items()):
        path = directory / name
        if verify and _sha256(path) != entry["sha256"]:
            raise ValueError(f"{path}: sha256 differs from the manifest")
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["file"] = np.array(name)
        yield arrays


def shard_labels(arrays: dict[str, np.ndarray]) -> Iterator[Label]:
    """The instances of one shard (from `load_shards`)."""
    co, ro = arrays["coord_offsets"], arrays["route_offsets"]
    for i in range(len(arrays["n"])):
        yield Label(
            coords=arrays["coords"][co[i] : co[i + 1]],
            range_norm=float(arrays["range_norm"][i]),
            scale_m=float(arrays["scale_m"][i]),
            route=arrays["routes"][ro[i] : ro[i + 1]],
            mission_time_s=float(arrays["mission_time_s"][i]),
            distance_norm=float(arrays["distance_norm"][i]),
            seed_key=tuple(int(v) for v in arrays["seed_key"][i]),
        )


def iter_labels(directory: str | Path, verify: bool = True) -> Iterator[Label]:
    """Every labelled instance of a label set."""
    for arrays in load_shards(directory, verify):
        yield from shard_labels(arrays)


# ---- calibration ------------------------------------------------------------------------

CALIBRATION_LIMITS_MS = {
    20: (100.0, 250.0, 500.0, 1000.0),
    50: (250.0, 500.0, 1000.0, 2000.0),
    100: (500.0, 1000.0, 2000.0, 4000.0),
    200: (1000.0, 2000.0, 4000.0),
}


def calibrate(
    sizes=(20, 50, 100, 200),
    counts=(16, 12, 10, 6),
    limits: dict[int, tuple[float, ...]] | None = None,
    reference_ms: float = REFERENCE_MS,
    seed: int = 777,
    log=print,
) -> list[dict]:
    """For each size, `count` instances of the training distribution at fixed n, solved at
    each limit and at `reference_ms` with the same seed: mean/max mission-time gap (%)."""
    from service.core.evaluate import evaluate_route

    limits = {n: (limits or CALIBRATION_LIMITS_MS).get(n) for n in sizes}
    limits = {n: v or tuple(limit_ms(n) * f for f in (0.25, 0.5, 1.0, 2.0)) for n, v in limits.items()}
    all_sizes = [(1, 10_000, 1.0)]
    table = []
    for n, count in zip(sizes, counts):
        gaps = {lim: [] for lim in limits[n]}
        dgaps = {lim: [] for lim in limits[n]}
        walls = {lim: [] for lim in limits[n]}
        for i in range(count):
            drawn = draw_instance(seed, 1_000_000 + n, i, all_sizes, n=n)
            instance, _ = drawn.instance()
            ref_route, _, _ = solve_label(instance, reference_ms, drawn.solver_seed)
            ref = evaluate_route(instance, ref_route)
            for lim in limits[n]:
                route, wall_s, _ = solve_label(instance, lim, drawn.solver_seed)
                got = evaluate_route(instance, route)
                gaps[lim].append(100.0 * (got.mission_time_s / ref.mission_time_s - 1.0))
                dgaps[lim].append(100.0 * (got.distance_m / ref.distance_m - 1.0))
                walls[lim].append(wall_s)
            log(f"calibrate: n={n} instance {i + 1}/{count} done")
        for lim in limits[n]:
            row = {
                "n": n,
                "limit_ms": lim,
                "instances": count,
                "mean_gap_pct": round(float(np.mean(gaps[lim])), 3),
                "max_gap_pct": round(float(np.max(gaps[lim])), 3),
                "mean_distance_gap_pct": round(float(np.mean(dgaps[lim])), 3),
                "mean_wall_s": round(float(np.mean(walls[lim])), 3),
            }
            table.append(row)
            log(json.dumps(row))
    return table


def format_calibration(table: list[dict]) -> str:
    lines = [
        "| n | limit (ms) | instances | mean gap (%) | max gap (%) | mean distance gap (%) |",
        "|---|---|---|---|---|---|",
    ]
    for r in table:
        lines.append(
            f"| {r['n']} | {r['limit_ms']:.0f} | {r['instances']} | {r['mean_gap_pct']:+.2f} | "
            f"{r['max_gap_pct']:+.2f} | {r['mean_distance_gap_pct']:+.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="uav-route label", description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="output directory (shards and manifest.json)")
    parser.add_argument("--count", type=int, default=20_000, help="instances in all")
    parser.add_argument("--seed", type=int, default=0, help="master seed")
    parser.add_argument("--shard-size", type=int, default=200)
    parser.add_argument(
        "--sizes", default=DEFAULT_SIZES, help="n bands and weights, e.g. 10-19:0.05,20-100:0.65"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count(), help="processes (default: all cores)")
    parser.add_argument("--time-limit-ms", type=float, help="one fixed limit instead of the per-size table")
    parser.add_argument("--limit-scale", type=float, default=1.0, help="multiply the per-size limits")
    parser.add_argument("--calibrate", action="store_true", help="measure gap against limit, print a table")
    parser.add_argument("--calib-sizes", default="20,50,100,200")
    parser.add_argument("--calib-counts", default="16,12,10,6", help="instances per calibration size")
    parser.add_argument("--calib-limits", help="limits to measure, e.g. '150:2250;200:2000,4000' (ms)")
    parser.add_argument("--calib-seed", type=int, default=777)
    parser.add_argument("--calib-json", help="also write the calibration table here")
    args = parser.parse_args(argv)
    if args.calibrate:
        sizes = [int(s) for s in args.calib_sizes.split(",")]
        counts = [int(c) for c in args.calib_counts.split(",")]
        limits = None
        if args.calib_limits:
            limits = {}
            for part in args.calib_limits.split(";"):
                n, _, values = part.partition(":")
                limits[int(n)] = tuple(float(v) for v in values.split(","))
        table = calibrate(
            sizes, counts, limits, seed=args.calib_seed, log=lambda m: print(m, file=sys.stderr, flush=True)
        )
        print(format_calibration(table))
        if args.calib_json:
            Path(args.calib_json).write_text(json.dumps(table, indent=2) + "\n")
        return 0
    if not args.out:
        parser.error("--out is required (unless --calibrate)")
    run_labels(
        args.out,
        args.count,
        seed=args.seed,
        shard_size=args.shard_size,
        sizes=args.sizes,
        workers=args.workers,
        time_limit_ms=args.time_limit_ms,
        limit_scale=args.limit_scale,
        log=lambda m: print(m, flush=True),
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
