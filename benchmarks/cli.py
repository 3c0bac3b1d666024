"""`uav-route bench` (also `python -m benchmarks`): the methods side by side on seeded instances.

Suites set the defaults; every flag overrides its part:

- `tables` (default): route quality against wall time at the paper's sizes: n = 20, 50, 100,
  150, 200, all four sets, presets paper and limited, every method, auto/OR-Tools/PyVRP and
  the peers HGS/VROOM/ALNS at 10/50/200/1000 ms, all but auto also at 10 s on the first
  instances of each cell;
- `large`: the same for large missions: n = 500, 1000, uniform and clustered, greedy, auto,
  PyVRP, HGS, VROOM and ALNS at 100 and 300 ms, Clarke-Wright with and without our local
  search;
- `large-short`: `large` with the base at a corner (uniform-corner, clustered-corner): short
  trips, R/s about 2.0-2.4;
- `quick`: a smoke run of `tables`: n = 20 and 50, one instance per cell, budgets 10 and
  50 ms, no 10 s runs;
- `wall`: the service's latency in the caller's wall time: `uav-route serve` on loopback, one
  kept-alive connection, concurrency 1, `auto` at 10/50/200 ms for n = 20, 50, 100, 200;
  p50/p99 by the client's own clock against the budget (benchmarks/wall.py);
- `policy`: the learned policy on its own (greedy, multistart over the 8 symmetries) against
  PyVRP with 10 s and Clarke-Wright, on uniform instances with the base at the centre, paper
  preset, n = 20 to 200;
- `online`: simulated missions whose points arrive and are cancelled in flight, re-planned from
  the UAV's state with `auto` at 100 ms, against the naive policy and a clairvoyant PyVRP bound
  (benchmarks/online.py: --missions, --n-range, --known-fraction, --cancel-fraction, ...);
- `value`: the decoding-value table `auto` chooses by: every way auto can start, alone and
  refined at 10/50/200/1000 ms, on held-out instances per size and range band (`--record-in`
  stores it in a manifest; `--check`: auto against auto with the policy off;
  benchmarks/decoding_value.py).

- `fleet`: fleets at one base (2-8 UAVs, 1 or 3 pads, n = 50-500), the fleet planner against
  round-robin at 200 ms and 1 s (benchmarks/fleet.py);
- `fleet-sites`: fleets with 2 or 3 charging sites on a 10 km map, the fleet planner against
  itself at the base only and round-robin at 200 ms and 1 s (benchmarks/fleet_sites.py).

Writes raw.csv (one row per method and instance; `wall`: per request), summary.csv, results.md and
one gap-against-latency PNG per size (not `wall`) into --out (default: a new folder
bench-results/<suite>-<UTC time>/, which git ignores; the committed results behind
BENCHMARKS.md are written by benchmarks/run_full.sh, which names benchmarks/results/<suite>).
"""

from __future__ import annotations

import argparse
import datetime
import shlex
import sys
import time
from pathlib import Path

from benchmarks.machine import machine_description, versions

PEERS = ["hgs", "vroom", "alns"]  # benchmarks/peers; skipped with a message when not installed
SUITES = {
    "tables": {
        "sizes": [20, 50, 100, 150, 200],
        "sets": ["uniform-centre", "uniform-corner", "uniform-inside", "clustered"],
        "presets": ["paper", "limited"],
        "methods": [
            "greedy",
            "sample",
            "beam",
            "multistart",
            "auto",
            "cw",
            "cw+ls",
            "ortools",
            "pyvrp",
            *PEERS,
        ],
        "budgets": [10, 50, 200, 1000],
        "long_budget_ms": 10000,
        "instances": 3,
        "instances_above_100": 2,
        "long_instances": 1,
    },
    "large": {
        "sizes": [500, 1000],
        "sets": ["uniform-centre", "clustered"],
        "presets": ["paper", "limited"],
        "methods": ["greedy", "auto", "cw", "cw+ls", "pyvrp", *PEERS],
        "budgets": [100, 300],
        "long_budget_ms": 0,
        "instances": 3,
        "instances_above_100": 3,
        "long_instances": 0,
    },
    "quick": {
        "sizes": [20, 50],
        "sets": ["uniform-centre", "uniform-corner", "uniform-inside", "clustered"],
        "presets": ["paper", "limited"],
        "methods": ["greedy", "sample", "beam", "multistart", "auto", "cw", "cw+ls", "ortools", "pyvrp"],
        "budgets": [10, 50],
        "long_budget_ms": 0,
        "instances": 1,
        "instances_above_100": 1,
        "long_instances": 0,
    },
    "policy": {
        "sizes": [20, 50, 100, 150, 200],
        "sets": ["uniform-centre"],
        "presets": ["paper"],
        "methods": ["greedy", "multistart", "cw", "pyvrp"],
        "budgets": [10000],
        "long_budget_ms": 0,
        "instances": 8,
        "instances_above_100": 6,
        "long_instances": 0,
    },
    "wall": {
        "sizes": [20, 50, 100, 200],
        "sets": ["uniform-centre", "uniform-corner", "uniform-inside", "clustered"],
        "presets": ["paper"],
        "methods": ["auto"],
        "budgets": [10, 50, 200],
        "long_budget_ms": 0,
        "instances": 8,
        "instances_above_100": 8,
        "long_instances": 0,
        "requests": 200,
        "warmup": 16,
        "idle_ms": 0.0,
    },
    "online": {  # benchmarks/online.py reads its own flags; these keys only satisfy resolve()
        "sizes": [50, 200],
        "sets": ["uniform-centre"],
        "presets": ["paper"],
        "methods": ["auto"],
        "budgets": [100],
        "long_budget_ms": 0,
        "instances": 20,
        "instances_above_100": 20,
        "long_instances": 0,
    },
}
SUITES["large-short"] = dict(  # the large suite with the base at a corner: short trips, R/s 2.0-2.4
    SUITES["large"], sets=["uniform-corner", "clustered-corner"]
)
SUITES["fleet-sites"] = dict(  # benchmarks/fleet_sites.py: several charging sites
    SUITES["large"],
    sizes=[50, 200, 500],
    sets=["uniform-centre", "clustered"],
    budgets=[200, 1000],
    presets=["limited", "paper"],
    methods=["auto"],
)
SUITES["value"] = {  # benchmarks/decoding_value.py: the decoding-value table auto chooses by
    "sizes": [20, 50, 100, 200, 500],
    "sets": ["uniform-corner", "uniform-inside", "uniform-centre", "clustered"],
    "presets": ["paper"],
    "methods": ["auto"],
    "budgets": [10, 50, 200, 1000],
    "long_budget_ms": 0,
    "instances": 4,
    "instances_above_100": 4,
    "long_instances": 0,
}
SUITES["fleet"] = {  # benchmarks/fleet.py: fleets at one base, auto against round-robin
    "sizes": [50, 200, 500],
    "sets": ["uniform-centre", "clustered"],
    "presets": ["limited", "paper"],
    "methods": ["auto", "round-robin"],
    "budgets": [200, 1000],
    "long_budget_ms": 0,
    "instances": 1,
    "instances_above_100": 1,
    "long_instances": 0,
}


def _csv_list(kind):
    return lambda text: [kind(x) for x in text.split(",") if x.strip()]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", default="tables", choices=sorted(SUITES), help="defaults (see above)")
    parser.add_argument("--quick", action="store_true", help="same as --suite quick")
    parser.add_argument("--sizes", type=_csv_list(int), default=None, help="e.g. 20,50,100")
    parser.add_argument("--sets", type=_csv_list(str), default=None, help="e.g. uniform-centre,clustered")
    parser.add_argument("--presets", type=_csv_list(str), default=None, help="paper,limited")
    parser.add_argument(
        "--methods",
        type=_csv_list(str),
        default=None,
        help="families: greedy,sample,beam,multistart,auto,cw,cw+ls,ortools,pyvrp,hgs,vroom,alns",
    )
    parser.add_argument(
        "--budgets", type=_csv_list(float), default=None, help="ms, for auto/ortools/pyvrp/hgs/vroom/alns"
    )
    parser.add_argument(
        "--long-budget-ms", type=float, default=None, help="extra budget for all but auto (0: none)"
    )
    parser.add_argument(
        "--instances", type=int, default=None, help="instances per (preset, size, set), n <= 100"
    )
    parser.add_argument("--instances-above-100", type=int, default=None, help="the same for n > 100")
    parser.add_argument(
        "--long-instances", type=int, default=None, help="instances per cell of the long runs"
    )
    parser.add_argument(
        "--requests", type=int, default=None, help="`wall`: timed requests per (n, budget) (default 200)"
    )
    parser.add_argument(
        "--idle-ms",
        type=float,
        default=None,
        help="`wall`: the client waits this long before each timed request (sporadic traffic; default 0)",
    )
    parser.add_argument("--samples", type=int, default=1280, help="sampling width (the paper's 1280)")
    parser.add_argument("--beam-width", type=int, default=1000, help="beam width (the paper's 1000)")
    parser.add_argument("--model-dir", default="checkpoints", help="exported policy directory")
    parser.add_argument(
        "--threads", type=int, default=1, help="inference threads (1: every method on one core)"
    )
    parser.add_argument(
        "--out", default=None, help="output directory (default: a new bench-results/<suite>-<UTC time>/)"
    )
    parser.add_argument("--no-plots", action="store_true")
    from benchmarks.decoding_value import add_value_arguments
    from benchmarks.online import add_online_arguments

    add_online_arguments(parser)
    add_value_arguments(parser)


def resolve(args: argparse.Namespace) -> dict:
    suite = "quick" if args.quick else args.suite
    config = dict(SUITES[suite], suite=suite)
    for key in ("sizes", "sets", "presets", "methods", "budgets", "long_budget_ms", "instances"):
        if getattr(args, key) is not None:
            config[key] = getattr(args, key)
    if getattr(args, "requests", None) is not None:
        config["requests"] = args.requests
    if getattr(args, "idle_ms", None) is not None:
        config["idle_ms"] = args.idle_ms
    for key in ("instances_above_100", "long_instances"):
        if getattr(args, key) is not None:
            config[key] = getattr(args, key)
        elif key == "instances_above_100" and args.instances is not None:
            config[key] = min(config[key], args.instances)
    config["out"] = Path(args.out) if args.out else fresh_output_dir(suite)
    return config


OUTPUT_ROOT = Path("bench-results")  # git-ignored


def fresh_output_dir(suite: str, root: Path = OUTPUT_ROOT) -> Path:
    """A folder for this run that no earlier run wrote: root/<suite>-<UTC time>[-k]/ (created)."""
    stamp = f"{datetime.datetime.now(datetime.timezone.utc):%Y%m%d-%H%M%S}"
    for k in range(1000):
        path = root / (f"{suite}-{stamp}" + (f"-{k}" if k else ""))
        try:
            path.mkdir(parents=True)
        except FileExistsError:
            continue
        return path
    raise RuntimeError(f"no free output folder under {root}")


def command_line(args: argparse.Namespace) -> list[str]:
    if getattr(args, "argv", None) is not None:
        return args.argv
    return sys.argv[sys.argv.index("bench") + 1 :] if "bench" in sys.argv else sys.argv[1:]


def run(args: argparse.Namespace) -> int:
    from benchmarks.harness import BenchmarkFailure, default_log, run_methods, summarise
    from benchmarks.instances import SIDE_M, instance_grid
    from benchmarks.methods import Runner, build_methods, unavailable
    from benchmarks.report import write_outputs

    config = resolve(args)
    if config["suite"] == "fleet":
        from benchmarks.fleet import run_fleet

        sizes, sets, budgets, presets = (config[k] for k in ("sizes", "sets", "budgets", "presets"))
        run_fleet(config["out"], sizes=sizes, sets=sets, budgets=budgets, presets=tuple(presets))
        return 0
    if config["suite"] == "wall":
        from benchmarks.wall import run_wall

        command = f"uav-route bench {' '.join(shlex.quote(a) for a in command_line(args))}".rstrip()
        return run_wall(args, config, command)
    if config["suite"] == "fleet-sites":
        from benchmarks.fleet_sites import run as run_fleet_sites

        command = f"uav-route bench {' '.join(shlex.quote(a) for a in command_line(args))}".rstrip()
        return run_fleet_sites(args, config["out"], command, machine_description(), versions())
    if config["suite"] == "value":
        from benchmarks.decoding_value import run_value

        command = f"uav-route bench {' '.join(shlex.quote(a) for a in command_line(args))}".rstrip()
        return run_value(args, config["out"], command, machine_description(), versions())
    if config["suite"] == "online":
        from benchmarks.online import run_online

        command = f"uav-route bench {' '.join(shlex.quote(a) for a in command_line(args))}".rstrip()
        return run_online(args, config["out"], command, machine_description(), versions())
    try:
        methods = build_methods(
            config["methods"], config["budgets"], config["long_budget_ms"], config["long_instances"]
        )
        instances = instance_grid(
            config["sizes"],
            config["sets"],
            config["presets"],
            lambda n: config["instances"] if n <= 100 else config["instances_above_100"],
        )
    except ValueError as err:
        print(f"bench: {err}", file=sys.stderr)
        return 2
    runner = Runner(Path(args.model_dir), args.threads, samples=args.samples, beam_width=args.beam_width)
    if any(m.is_policy for m in methods):
        try:
            runner.load_planner()
        except Exception as err:  # no planner module or no loadable model: say so, drop the policy
            print(
                f"bench: the policy cannot be loaded ({type(err).__name__}: {err}); policy methods skipped",
                file=sys.stderr,
            )
            methods = [m for m in methods if not m.is_policy]
    missing = unavailable(methods)
    for reason in missing.values():
        print(f"bench: {reason}; skipped", file=sys.stderr)
    methods = [m for m in methods if m.family not in missing]
    order = [m.name for m in methods]
    budget_s = sum((m.budget_ms or 0.0) / 1000 * sum(m.applies_to(b) for b in instances) for m in methods)
    default_log(
        f"bench {config['suite']}: {len(instances)} instances x {len(methods)} methods "
        f"({', '.join(order)}); at least {budget_s:.0f} s of solver budgets"
    )
    runner.warm_up(methods)
    started = time.perf_counter()
    try:
        rows = run_methods(instances, methods, runner, log=default_log)
    except BenchmarkFailure as err:
        print(f"bench: FAILED: {err}", file=sys.stderr)
        return 1
    elapsed = time.perf_counter() - started
    summaries = summarise(rows, order)
    model = runner.model_info
    model_text = (
        f"{model.get('name', '?')} version {model.get('version', '?')} (sha256 {str(model.get('sha256'))[:12]})"
        if model
        else "not run"
    )
    meta = "\n".join(
        [
            f"# Benchmark `{config['suite']}`",
            "",
            f"- command: `uav-route bench {' '.join(shlex.quote(a) for a in command_line(args))}`".rstrip(),
            f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}, run time {elapsed:.0f} s",
            f"- machine: {machine_description()}; inference threads {args.threads}",
            f"- versions: {versions()}",
            f"- policy: {model_text}",
            f"- instances: {SIDE_M / 1000:g} km square; sets {', '.join(config['sets'])}; seeds fixed "
            f"(benchmarks/instances.py); every route checked by evaluate_route",
            f"- instances per (preset, size, set): {config['instances']} at n <= 100, "
            f"{config['instances_above_100']} above; the {config['long_budget_ms']:g} ms runs on "
            f"{config['long_instances']} instance(s) per (preset, size), the sets in turn"
            if config["long_budget_ms"]
            else f"- instances per (preset, size, set): {config['instances']} at n <= 100, "
            f"{config['instances_above_100']} above",
            f"- policy widths: sample {args.samples}, beam {args.beam_width}, multistart 8 augmentations; "
            "fixed strategies without refinement",
            "",
        ]
    )
    text = write_outputs(config["out"], rows, summaries, order, meta)
    if not args.no_plots:
        from benchmarks.plot import plot_gap_vs_latency

        for path in plot_gap_vs_latency(summaries, config["out"]):
            default_log(f"wrote {path}")
    print(text)
    default_log(f"wrote {config['out']}/raw.csv, summary.csv, results.md")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="uav-route bench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_arguments(parser)
    args = parser.parse_args(argv)
    args.argv = argv
    return run(args)
