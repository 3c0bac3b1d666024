"""Assemble BENCHMARKS.md from the result directories of a full run.

    python -m benchmarks.writeup            # reads benchmarks/results/{tables,large,load}

Generated parts: how to reproduce, the machine and versions (from the run's own
results.md header), the comparison with the paper's published tables, every table,
the plots, the headline table of mean gaps over both suites, and who leads at each
budget and size. `benchmarks/notes.md` (hand-written: what the headline means) is placed
under that table when present. Notes about
earlier runs belong in `benchmarks/results/HISTORY.md`, which is not part of the output.
Prose is wrapped at 100 characters; tables and code blocks stay whole.
"""

from __future__ import annotations

import argparse
import csv
import re
from collections import defaultdict
from pathlib import Path

# The paper's Tables "small" and "large" (seed/000_fd97a61d28141ca9.txt): (cost h, time s, solved of 100)
PAPER = {
    20: {"OR-Tools": (2.378, 0.054), "CW": (2.428, 0.001), "Greedy": (2.392, 0.002), "Sample": (2.375, 0.039), "BS": (2.367, 0.013)},
    50: {"OR-Tools": (3.072, 0.374), "CW": (3.169, 0.009), "Greedy": (3.142, 0.002), "Sample": (3.058, 0.116), "BS": (3.050, 0.056)},
    100: {"OR-Tools": (3.900, 1.71), "CW": (4.069, 0.055), "Greedy": (4.000, 0.006), "Sample": (3.928, 0.304), "BS": (3.936, 0.209)},
    150: {"OR-Tools": (4.492, 341.6), "CW": (4.733, 0.154), "Greedy": (4.631, 0.004), "Sample": (4.542, 0.577), "BS": (4.564, 0.479)},
    200: {"OR-Tools": (None, 1000.0), "CW": (5.300, 0.343), "Greedy": (5.217, 0.006), "Sample": (5.097, 0.94), "BS": (5.142, 0.253)},
}  # fmt: skip
PAPER_SOLVED = {150: {"OR-Tools": 69}, 200: {"OR-Tools": 0}}
# The paper's other baselines in the same tables; PSO and ACO are not run here (benchmarks/notes.md says why).
PAPER_BASELINES = {
    20: {"PSO": (2.386, 16.3), "ACO": (2.456, 2.86), "ALNS": (2.392, 12.1)},
    50: {"PSO": (3.286, 40.66), "ACO": (3.397, 11.41), "ALNS": (3.331, 24.81)},
    100: {"PSO": (4.506, 82.4), "ACO": (4.589, 35.49), "ALNS": (4.458, 142.0)},
    150: {"PSO": (5.464, 126.9), "ACO": (5.494, 77.7), "ALNS": (5.506, 295.8)},
    200: {"PSO": (6.250, 172.8), "ACO": (6.331, 148.7), "ALNS": (5.728, 1038.0)},
}  # fmt: skip
# Rows of the paper-layout tables: the paper's methods in its order, then the ones it lacks.
# (label, the paper's name or None, our method in suite `tables` or None)
PAPER_LAYOUT = (
    ("OR-Tools (ours: 1 s)", "OR-Tools", "ortools@1000ms"),
    ("Clarke-Wright", "CW", "cw"),
    ("PSO (not run here)", "PSO", None),
    ("ACO (not run here)", "ACO", None),
    ("ALNS (ours: `alns` library, 1 s)", "ALNS", "alns@1000ms"),
    ("policy, greedy", "Greedy", "greedy"),
    ("policy, sampling 1280", "Sample", "sample"),
    ("policy, beam 1000", "BS", "beam"),
    ("`auto` @ 1 s", None, "auto@1000ms"),
    ("Clarke-Wright + our local search", None, "cw+ls"),
    ("PyVRP @ 1 s", None, "pyvrp@1000ms"),
    ("HGS-CVRP @ 1 s", None, "hgs@1000ms"),
    ("VROOM @ 1 s", None, "vroom@1000ms"),
)


def read_csv(path: Path) -> list[dict]:
    with path.open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def paper_costs(n: int) -> dict[str, tuple[float | None, float]]:
    """The paper's (mean cost h, mean time s) of every method it reports at size n."""
    return {**PAPER.get(n, {}), **PAPER_BASELINES.get(n, {})}


def _seconds(value: float) -> str:
    """'0.008', '0.247', '1.00', '8.71', '342': seconds at a precision that fits the value."""
    return f"{value:.0f}" if value >= 100 else f"{value:.2f}" if value >= 1 else f"{value:.3f}"


def paper_layout_tables(summary: list[dict], preset: str = "paper") -> str:
    """The paper's Tables 'small' and 'large' with ours beside them: two tables (gap to the
    best known, mean time per instance), a row per method in the paper's order and then the
    ones it lacks, the paper's column and ours at each size; empty without our sizes.

    The paper's gap is a method's mean cost over the best mean cost in its table at that
    size, minus one (it gives no per-instance figures); ours is the mean over instances of
    each route's gap to the best route any method of the run found (the gap everywhere else
    here). Absolute costs do not compare: the paper does not give its map size.
    """
    ours = {
        (int(r["n"]), r["method"]): r for r in summary if r["preset"] == preset and r["set_name"] == "all"
    }
    sizes = [n for n in PAPER if any(key[0] == n for key in ours)]
    if not sizes:
        return ""
    head = "| method | " + " | ".join(f"n = {n}: paper | ours" for n in sizes) + " |"
    rule = "|---|" + "---:|---:|" * len(sizes)
    gap_lines = [f"**Mean gap to the best known (preset `{preset}`): the paper's, ours**", "", head, rule]
    time_lines = [
        f"**Mean time per instance, seconds (preset `{preset}`): the paper's, ours**",
        "",
        head,
        rule,
    ]
    for label, paper_name, method in PAPER_LAYOUT:
        gaps, times = [], []
        for n in sizes:
            costs = paper_costs(n)
            if paper_name is None:
                gaps.append("")
                times.append("")
            else:
                best = min(c for c, _ in costs.values() if c is not None)
                cost, wall_s = costs[paper_name]
                solved = PAPER_SOLVED.get(n, {}).get(paper_name)
                mark = f" [{solved}/100]" if solved is not None else ""
                gaps.append(("—" if cost is None else f"{100 * (cost / best - 1):.2f} %") + mark)
                times.append(_seconds(wall_s))
            r = ours.get((n, method)) if method else None
            if r is None:
                gaps.append("not run" if method is None else "")
                times.append("")
                continue
            unsolved = int(r["instances"]) - int(r["solved"])
            gap = f"{float(r['mean_gap_pct']):.2f} %" if r["mean_gap_pct"] else "—"
            gaps.append(gap + (f" [{r['solved']}/{r['instances']}]" if unsolved else ""))
            times.append(_seconds(float(r["mean_wall_ms"]) / 1000.0))
        gap_lines.append(f"| {label} | " + " | ".join(gaps) + " |")
        time_lines.append(f"| {label} | " + " | ".join(times) + " |")
    return "\n".join([*gap_lines, "", *time_lines]) + "\n"


LEADER_FAMILIES = ("auto", "ortools", "pyvrp", "hgs", "vroom", "alns")  # the methods given a budget
LABELS = {
    "auto": "`auto`",
    "ortools": "OR-Tools",
    "pyvrp": "PyVRP",
    "hgs": "HGS",
    "vroom": "VROOM",
    "alns": "ALNS",
}
TIE_PCT = 0.005
LEVEL_SHOWN = 3
OVERRUN = 1.5  # a leader slower than this many budgets on average: the best within it is named too


def leaders_table(results: Path, preset: str = "paper") -> str:
    """For every budget and size of suites `tables` and `large`, which budgeted method leads:
    the lowest mean gap among those that solved every instance of the cell (within 0.005
    points: level), with its mean wall time, then the next one; or, when the leader's mean wall
    time is over 1.5 budgets, the best method within that. Empty when neither suite ran."""
    cells: dict[tuple[float, int], list[dict]] = defaultdict(list)
    for suite in ("tables", "large"):
        path = results / suite / "summary.csv"
        if not path.is_file():
            continue
        for r in read_csv(path):
            if r["preset"] == preset and r["set_name"] == "all" and r["family"] in LEADER_FAMILIES:
                cells[(float(r["budget_ms"]), int(r["n"]))].append(r)
    if not cells:
        return ""
    sizes = sorted({n for _, n in cells})
    lines = [
        f"**Who leads at each budget (preset `{preset}`)**: the budgeted method with the lowest mean "
        "gap to the best known, its mean wall time in brackets; then the next one, or the best "
        "within 1.5x the budget when the leader took longer",
        "",
        "| budget | " + " | ".join(f"n = {n}" for n in sizes) + " |",
        "|---|" + "---|" * len(sizes),
    ]
    for budget in sorted({b for b, _ in cells}):
        row = []
        for n in sizes:
            members = [r for r in cells.get((budget, n), []) if r["solved"] == r["instances"]]
            members.sort(key=lambda r: float(r["mean_gap_pct"]))
            if not members:
                row.append("")
                continue
            best = float(members[0]["mean_gap_pct"])
            level = [r for r in members if float(r["mean_gap_pct"]) - best <= TIE_PCT]
            level.sort(key=lambda r: float(r["mean_wall_ms"]))  # the fastest of the level first
            text = " = ".join(
                f"{LABELS[r['family']]} {float(r['mean_gap_pct']):.2f} % ({wall_range_ms([float(r['mean_wall_ms'])])})"
                for r in level[:LEVEL_SHOWN]
            )
            if len(level) > LEVEL_SHOWN:
                text += f" and {len(level) - LEVEL_SHOWN} more"
            kept = [r for r in members if float(r["mean_wall_ms"]) <= OVERRUN * budget]
            if kept and all(float(r["mean_wall_ms"]) > OVERRUN * budget for r in level):
                first = kept[0]
                text += (
                    f"; within {OVERRUN:g}x the budget: {LABELS[first['family']]} "
                    f"{float(first['mean_gap_pct']):.2f} % ({wall_range_ms([float(first['mean_wall_ms'])])})"
                )
            elif len(members) > len(level):
                after = members[len(level)]
                text += f"; then {LABELS[after['family']]} {float(after['mean_gap_pct']):.2f} %"
            row.append(text)
        lines.append(f"| {budget:g} ms{' ‡' if budget >= 10000 else ''} | " + " | ".join(row) + " |")
    lines += [
        "",
        "Level (=): within 0.005 points, the fastest first. A method with an unsolved instance in "
        "the cell is left out of it. ‡: on one instance per preset and size, the sets in turn. A "
        "wall time above the budget is an overrun (the share of runs within the budget is in the "
        "wall-time tables).",
    ]
    return "\n".join(lines) + "\n"


# The headline rows: (label, method in suite `tables`, method in suite `large`).
HEADLINE_ROWS = (
    ("`auto` @ 10 ms", "auto@10ms", None),
    ("PyVRP @ 10 ms", "pyvrp@10ms", None),
    ("HGS @ 10 ms", "hgs@10ms", None),
    ("VROOM @ 10 ms", "vroom@10ms", None),
    ("ALNS @ 10 ms", "alns@10ms", None),
    ("`auto` @ 50 ms (100 ms at n ≥ 500)", "auto@50ms", "auto@100ms"),
    ("PyVRP @ 50 ms (100 ms at n ≥ 500)", "pyvrp@50ms", "pyvrp@100ms"),
    ("HGS @ 50 ms (100 ms at n ≥ 500)", "hgs@50ms", "hgs@100ms"),
    ("VROOM @ 50 ms (100 ms at n ≥ 500)", "vroom@50ms", "vroom@100ms"),
    ("ALNS @ 50 ms (100 ms at n ≥ 500)", "alns@50ms", "alns@100ms"),
    ("OR-Tools @ 50 ms", "ortools@50ms", None),
    ("`auto` @ 200 ms (300 ms at n ≥ 500)", "auto@200ms", "auto@300ms"),
    ("PyVRP @ 200 ms (300 ms at n ≥ 500)", "pyvrp@200ms", "pyvrp@300ms"),
    ("HGS @ 200 ms (300 ms at n ≥ 500)", "hgs@200ms", "hgs@300ms"),
    ("VROOM @ 200 ms (300 ms at n ≥ 500)", "vroom@200ms", "vroom@300ms"),
    ("ALNS @ 200 ms (300 ms at n ≥ 500)", "alns@200ms", "alns@300ms"),
    ("OR-Tools @ 200 ms", "ortools@200ms", None),
    ("`auto` @ 1000 ms", "auto@1000ms", None),
    ("PyVRP @ 1000 ms", "pyvrp@1000ms", None),
    ("HGS @ 1000 ms", "hgs@1000ms", None),
    ("VROOM @ 1000 ms", "vroom@1000ms", None),
    ("ALNS @ 1000 ms", "alns@1000ms", None),
    ("OR-Tools @ 1000 ms", "ortools@1000ms", None),
    ("Clarke-Wright + our local search", "cw+ls", "cw+ls"),
    ("policy alone, multistart", "multistart", None),
    ("policy alone, greedy", "greedy", "greedy"),
)


def headline_table(results: Path, preset: str = "paper") -> str:
    """Mean gap to the best known per size over suites `tables` and `large` (all sets), one row
    per method, with the range of its mean wall time over the sizes; empty when neither ran."""
    cells: dict[tuple[str, str, int], dict] = {}
    sizes: set[int] = set()
    for suite in ("tables", "large"):
        path = results / suite / "summary.csv"
        if not path.is_file():
            continue
        for r in read_csv(path):
            if r["preset"] == preset and r["set_name"] == "all":
                cells[(suite, r["method"], int(r["n"]))] = r
                sizes.add(int(r["n"]))
    if not sizes:
        return ""
    ns = sorted(sizes)
    lines = [
        f"| mean gap to best known (preset `{preset}`) | "
        + " | ".join(f"n = {n}" for n in ns)
        + " | mean wall time |",
        "|---|" + "---:|" * len(ns) + "---:|",
    ]
    for label, in_tables, in_large in HEADLINE_ROWS:
        row, walls = [], []
        for n in ns:
            r = cells.get(("tables", in_tables, n)) or (in_large and cells.get(("large", in_large, n)))
            if not r:
                row.append("")
                continue
            unsolved = int(r["instances"]) - int(r["solved"])
            row.append(
                f"{float(r['mean_gap_pct']):.2f} %"
                + (f" [{r['solved']}/{r['instances']}]" if unsolved else "")
            )
            walls.append(float(r["mean_wall_ms"]))
        if walls:
            lines.append(f"| {label} | " + " | ".join(row) + f" | {wall_range_ms(walls)} |")
    lines += [
        "",
        "Gap: to the best route any method of the same suite found for that instance (the 10 s "
        "runs included, ‡); [k/N]: k of N instances solved. Wall time: the range of the "
        "per-size means.",
    ]
    return "\n".join(lines) + "\n"


def _short(value: float) -> str:
    return f"{value:.2g}" if value < 10 else f"{value:.0f}"


def wall_range_ms(walls: list[float]) -> str:
    """'2.9-9.3 ms', '191-289 ms', '0.43-4.2 s': the span of a row's mean wall times ('52 ms' alone)."""
    low, high = min(walls), max(walls)
    scale, unit = (1000.0, "s") if high >= 2000 else (1.0, "ms")
    if _short(low / scale) == _short(high / scale):
        return f"{_short(high / scale)} {unit}"
    return f"{_short(low / scale)}-{_short(high / scale)} {unit}"


WIDTH = 100  # prose lines of BENCHMARKS.md; tables, code blocks, headings and images stay whole
_LIST_ITEM = re.compile(r"^(\s*)([-*+] |\d+\. )")
# A word that would open a block (list item, heading, quote, table row) when it starts a line.
_OPENS_BLOCK = re.compile(r"^([-+*]|#{1,6}|\d{1,9}[.)])$|^[>|]")
_UNITS = {"=", "%", "ms", "s", "h", "km", "m", "W", "MB"}  # kept on the line of the number before


def wrap_line(line: str, width: int = WIDTH) -> str:
    """One Markdown prose line (or list item) wrapped at `width`, list items with a hanging indent.

    Never breaks before a word that would start a new block, inside an inline code span, nor
    inside `n = 20` or `10 ms`."""
    item = _LIST_ITEM.match(line)
    first = item.group(0) if item else re.match(r"^\s*", line).group(0)
    indent = " " * len(first)
    tokens: list[str] = []  # words that must stay on one line, joined
    for word in line[len(first) :].split():
        glued = tokens and (
            tokens[-1].count("`") % 2 == 1  # an open code span
            or tokens[-1].endswith(" =")
            or tokens[-1] == "="
            or word in _UNITS
            or _OPENS_BLOCK.match(word)
        )
        if glued:
            tokens[-1] += " " + word
        else:
            tokens.append(word)
    lines, current = [], first
    for i, token in enumerate(tokens):
        if i and len(current) + 1 + len(token) > width:
            lines.append(current)
            current = indent + token
        else:
            current += (" " if i else "") + token
    lines.append(current)
    return "\n".join(lines)


def wrap_prose(text: str, width: int = WIDTH) -> str:
    """Markdown with its prose wrapped at `width`; tables, fenced code, headings, images and
    indented code lines are left as they are."""
    out, fenced = [], False
    for line in text.split("\n"):
        if line.startswith("```"):
            fenced = not fenced
        keep = fenced or line.startswith(("```", "|", "#", "![", "    ")) or len(line) <= width
        out.append(line if keep else wrap_line(line, width))
    return "\n".join(out)


def strip_title(text: str) -> tuple[str, str]:
    """(header bullet lines, tables) of a results.md."""
    lines = text.splitlines()
    body = [line for line in lines if not line.startswith("# ")]
    split = next((i for i, line in enumerate(body) if line.startswith("**")), len(body))
    return "\n".join(body[:split]).strip(), "\n".join(body[split:]).strip()


WALL_INTRO = (
    "Does the service hold `latency_budget_ms` for the caller? `uav-route bench --suite wall` "
    "(benchmarks/wall.py) posts seeded `auto` requests one at a time over one kept-alive loopback "
    "connection and times each with the client's own clock. The target is a p99 within the budget "
    "+ 2 ms. Server `wall_ms` is the response's own figure (the request's arrival to its body "
    "ready); the rest of the client's time is the transport (uvicorn, loopback, httpx)."
)


def strip_wall(text: str) -> tuple[str, str]:
    """(header bullet lines, table) of the wall suite's results.md."""
    lines = [line for line in text.splitlines() if not line.startswith("# ")]
    split = next((i for i, line in enumerate(lines) if line.startswith("|")), len(lines))
    return "\n".join(lines[:split]).strip(), "\n".join(lines[split:]).strip()


FLEET_INTRO = (
    "Several UAVs share the base's pads. `uav-route bench --suite fleet --out benchmarks/results/fleet` "
    "(benchmarks/fleet.py): seeded fleets of 2, 4 or 8 UAVs (every other one with a 35 Wh battery), 1 or "
    "3 pads, n = 50, 200, 500 of the benchmark sets; `auto` is `service.planning.fleet.plan_fleet` "
    "(trips from the learned planner, LPT scheduling with the pads simulated, iterated local search "
    "between UAVs), `round-robin` plans one route with the same planner and budget and deals its trips "
    "out in turn, and `ortools-fleet` is the peer (benchmarks/peers/ortools_fleet.py): an OR-Tools "
    "routing model of the fleet, the UAVs as vehicles, optional base copies as recharge stops with an "
    "energy dimension that bounds each trip, a conservative recharge-time estimate in the time "
    "dimension and the makespan as its global span, searched by guided local search from a sweep "
    "start, at the same budgets and with 10 s. It has no pads (neither OR-Tools nor PyVRP models a "
    "resource shared over time): its routes are evaluated by `service.core.fleet.evaluate_fleet`, "
    "which adds the pad waits, and the makespan shown is the evaluator's. Every answer re-checked by "
    "the evaluator; a peer answer that fails it counts as a failure. Wall times are pessimistic on 2 "
    "shared cores, and the learned planner's trips at a given budget vary with the load."
)


SITES_INTRO = (
    "Does a second or third charging site pay, and does the planner use it? `uav-route bench --suite "
    "fleet-sites --out benchmarks/results/fleet_sites` (benchmarks/fleet_sites.py): seeded fleets on a "
    "10 km map, the base at the centre and 1 or 2 further sites at corners, one pad each; `auto` with "
    "the sites against the same planner on the base alone (what a tool with one charging site "
    "answers) and against round-robin, at the same budget. No peer: neither PyVRP nor OR-Tools "
    "models trips that end at another charging site with its own pads."
)


VALUE_INTRO = (
    "`uav-route bench --suite value --record-in checkpoints/policy/manifest.json` "
    "(benchmarks/decoding_value.py) runs every way `auto` can start (Clarke-Wright, or one decoding "
    "of the policy with Clarke-Wright as a second start) through `auto`'s own path on held-out "
    "instances, per size band and range band, alone and refined at 10, 50, 200 and 1000 ms, and "
    "stores the mean gaps, and the standard error of each policy choice's lead over Clarke-Wright, "
    "in the policy's manifest; `auto` then runs the choice with the lowest expected gap that the "
    "cost model says fits, a policy decoding only when its lead exceeds its standard error "
    "(docs/decoding.md). The plot is the paper's "
    "decoding-width figure redone: the gap of each decoding alone against its wall time (top) and "
    "refined against the total budget (bottom), by n. `--check` measures `auto` against `auto` "
    "with the policy off on the benchmark's own instances, which the table never saw."
)


def build(results: Path, notes: Path | None) -> str:
    parts = [
        "# Benchmarks",
        "",
        "Mission time (the objective, PROBLEM.md section 4) and wall time of the trained policy "
        "against Clarke-Wright, our local search, OR-Tools and PyVRP, on the same seeded instances "
        "in the same run, every route checked and costed by the core evaluator "
        "(`service.core.evaluate.evaluate_route`); then the HTTP service under load. "
        "Everything below was generated by the commands in *Reproduce* (`python -m benchmarks.writeup` "
        "assembles this file from `benchmarks/results/`).",
        "",
    ]
    headline = [headline_table(results, preset) for preset in ("paper", "limited")]
    if any(headline):
        parts += ["## Headline", "", *[t for t in headline if t]]
    if notes is not None and notes.is_file():
        parts += [notes.read_text(encoding="utf-8").strip(), ""]
    parts += [
        "## Reproduce",
        "",
        "```sh",
        "uav-route bench --out benchmarks/results/tables                 # n = 20..200, every method",
        "uav-route bench --suite large --out benchmarks/results/large    # n = 500, 1000",
        "uav-route bench --suite large-short --out benchmarks/results/large_short  # the same, short trips",
        "uav-route bench --suite policy --out benchmarks/results/policy  # the policy alone vs PyVRP 10 s",
        "uav-route bench --suite wall --out benchmarks/results/wall      # budgets in the caller's wall time",
        "python benchmarks/load.py --out benchmarks/results/load         # HTTP load",
        "python -m benchmarks.writeup                                    # this file",
        "uav-route bench --quick               # a smoke run in about a minute",
        "```",
        "",
        "`benchmarks/run_full.sh` runs the first seven in order. Without `--out`, `uav-route bench` "
        "writes into a new `bench-results/<suite>-<UTC time>/` folder (git-ignored).",
        "",
        "## Setting",
        "",
        "- Instances (`benchmarks/instances.py`): a 7 km square; uniform points with the base at the "
        "centre, at a random corner or uniform inside, and clustered points (2-7 Gaussian clusters) "
        "with the base at the centre; seeded by (set, n, index), the same points under both presets. "
        "Default UAV: safe trip range R = 20.19 km, so R/s = 4.4 (centre) down to 2.0-2.4 (corner), "
        "and good routes fly 1.7 trips on average (clustered, n = 20) up to 6 (corner base, n = 200). "
        "The paper does not give its map size, so only gaps compare with it.",
        "- Presets: `paper` = the default charger (battery full on arrival, hover time ~0: the "
        "objective is flight time); `limited` = battery charge power capped at 87.6 W (every recharge "
        "counts, and the last trip's recharge is free).",
        "- Methods: the policy through `RoutePlanner.plan` (what the service runs): greedy, "
        "sampling 1280, beam 1000, multistart (one rollout per first point over 8 symmetric "
        "transforms), all without refinement, and `auto` at a latency budget (the planner chooses "
        "the decoding and refines); Clarke-Wright; Clarke-Wright then our local search to a local "
        "optimum (`cw+ls`); OR-Tools (PATH_CHEAPEST_ARC + guided local search), PyVRP (iterated "
        "local search) and the peers of `benchmarks/peers` (HGS-CVRP through `hygese`, VROOM "
        "through `pyvroom`, ALNS on the `alns` library; each trip one vehicle with range R) at "
        "time limits that include building their models. Wall time is measured around the one "
        "call, on one core (1 inference thread; the classical solvers and peers are "
        "single-threaded).",
        "- Counts: as each suite's header below says (instances per preset, size and set; the "
        "10 s runs, marked ‡, on one instance per preset and size, the sets in turn). The paper "
        "used 100 instances per size.",
        "- Gap: a method's mission time over the best found by any method on that instance, "
        "minus one, averaged over instances (mean of ratios). An unsolved instance (no feasible "
        "route in time) is excluded from the means and counted in [k/N].",
        "",
    ]
    lscpu = results / "lscpu.txt"
    if lscpu.is_file():
        keep = (
            "Architecture",
            "CPU(s)",
            "Model name",
            "Thread(s) per core",
            "Core(s) per socket",
            "Socket(s)",
            "Hypervisor vendor",
            "L1d cache",
            "L2 cache",
            "L3 cache",
        )
        picked = [
            line
            for line in lscpu.read_text(encoding="utf-8").splitlines()
            if line.split(":")[0].strip() in keep
        ]
        parts += ["Machine (`lscpu`, recorded with the run):", "", "```", *picked, "```", ""]
    for suite, title in (
        ("tables", "n = 20 to 200 (the paper's sizes)"),
        ("large", "Large missions, n = 500 and 1000"),
        ("large_short", "Large missions with short trips (the base at a corner), n = 500 and 1000"),
        ("policy", "The policy alone against PyVRP with 10 s"),
    ):
        path = results / suite / "results.md"
        if not path.is_file():
            continue
        header, tables = strip_title(path.read_text(encoding="utf-8"))
        parts += [f"## {title}", "", header, "", tables, ""]
        if suite == "tables":
            parts += [
                "### Who leads",
                "",
                *[t for t in (leaders_table(results, p) for p in ("paper", "limited")) if t],
                "### Beside the paper",
                "",
                "The paper's Tables 'small' and 'large' (100 instances per size, its map scale, Python "
                "implementations, a GTX 2080Ti for the policy), its methods in its order and then the "
                "ones it lacks, with ours beside each (preset `paper`). The paper's gap is a method's "
                "mean cost over the best mean cost in its table at that size, minus one; ours is the "
                "mean gap to the best known used everywhere here. Compare gaps, not costs: the paper "
                "does not give its map size. The paper ran OR-Tools with default parameters for up to "
                "1000 s and its PSO, ACO and ALNS to convergence; ours ran 1 s each.",
                "",
                paper_layout_tables(read_csv(results / suite / "summary.csv")),
            ]
            pngs = sorted(
                (results / suite).glob("gap_vs_latency_n*.png"), key=lambda p: int(p.stem.split("_n")[-1])
            )
            if pngs:
                parts += ["### Gap against latency", ""]
                parts += [
                    f"![gap against latency, {p.stem}](benchmarks/results/{suite}/{p.name})" for p in pngs
                ]
                parts.append("")
        else:
            pngs = sorted(
                (results / suite).glob("gap_vs_latency_n*.png"), key=lambda p: int(p.stem.split("_n")[-1])
            )
            parts += [f"![gap against latency, {p.stem}](benchmarks/results/{suite}/{p.name})" for p in pngs]
            parts.append("")
    value = results / "decoding_value" / "results.md"
    if value.is_file():
        header, tables = strip_title(value.read_text(encoding="utf-8"))
        parts += [
            "## What each decoding is worth: the table `auto` chooses by",
            "",
            VALUE_INTRO,
            "",
            header,
            "",
        ]
        parts += [f"![gap against time by decoding](benchmarks/results/decoding_value/{p.name})"
                  for p in sorted((results / "decoding_value").glob("decoding_value*.png"))]  # fmt: skip
        check = results / "decoding_value_check" / "results.md"
        if check.is_file():
            check_header, check_tables = strip_title(check.read_text(encoding="utf-8"))
            parts += ["", "### Out of the table's sample: auto with and without the policy", "", check_header, "",
                      check_tables]  # fmt: skip
        parts += ["", "### The table", "", tables, ""]
    wall = results / "wall" / "results.md"
    if wall.is_file():
        header, tables = strip_wall(wall.read_text(encoding="utf-8"))
        parts += ["## Budgets in the caller's wall time", "", WALL_INTRO, "", header, "", tables, ""]
        wall_notes = results / "wall" / "notes.md"  # hand-written: what the run says
        if wall_notes.is_file():
            parts += [wall_notes.read_text(encoding="utf-8").strip(), ""]
    online = results / "online" / "results.md"
    if online.is_file():
        header, tables = strip_title(online.read_text(encoding="utf-8"))
        intro = (
            "Does re-planning in flight pay? `uav-route bench --suite online --out benchmarks/results/online` "
            "(benchmarks/online.py) flies simulated missions whose points arrive (a seeded Poisson stream) "
            "and are cancelled while the UAV flies; at every event the UAV re-plans from its interpolated "
            "state (position, soc; `start` and `committed`) with `auto`, against the naive policy (finish "
            "the plan, then plan the new points) and a clairvoyant lower bound (PyVRP with every point "
            "known at t = 0). Mission times in minutes; gaps to the bound."
        )
        parts += ["## Online re-planning", "", intro, "", header, "", tables, ""]
        pngs = sorted((results / "online").glob("replans_mission*.png"))
        parts += [f"![re-plans of one mission, {p.stem}](benchmarks/results/online/{p.name})" for p in pngs]
        parts.append("")
    fleet = results / "fleet" / "results.md"
    if fleet.is_file():
        header, tables = strip_title(fleet.read_text(encoding="utf-8"))
        parts += ["## Fleets at one base (PROBLEM.md section 7)", "", FLEET_INTRO, "", header, "", tables, ""]
    sites = results / "fleet_sites" / "results.md"
    if sites.is_file():
        header, tables = strip_title(sites.read_text(encoding="utf-8"))
        parts += ["## Fleets with several charging sites (PROBLEM.md section 8)", "", SITES_INTRO, "", header, "",
                  tables, ""]  # fmt: skip
    load = results / "load" / "load.md"
    if load.is_file():
        text = load.read_text(encoding="utf-8").replace("# Service load", "## Service load", 1)
        parts += [text.strip(), ""]
    return wrap_prose("\n".join(parts)) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--results", default="benchmarks/results")
    parser.add_argument("--notes", default="benchmarks/notes.md")
    parser.add_argument("--out", default="BENCHMARKS.md")
    args = parser.parse_args(argv)
    text = build(Path(args.results), Path(args.notes))
    Path(args.out).write_text(text, encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
