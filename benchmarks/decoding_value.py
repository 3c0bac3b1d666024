"""`uav-route bench --suite value`: the decoding-value table that `auto` chooses by.

On held-out instances (indices from `INDEX_OFFSET` on, disjoint from every other suite's) per
size band and range band, every choice of `service.planning.value_table.CHOICES` runs through
`auto`'s own path (`LearnedPlanner.plan_choice`):

- its start alone (no refinement; wall time and mission time);
- refined, at each total budget of `--budgets`, when the warmed-up cost model says the
  choice fits that budget (as `auto` would require; else null).

Range bands (normalised trip range R/s, PROBLEM.md section 5), from the benchmark's layouts:
`short` (base at a corner or inside the 7 km map: R/s about 2-4), `medium` (base at the centre,
uniform or clustered, 7 km: about 4-6) and `long` (the same on a 3 km map: about 9-14).
A gap is mission time / the best found for that instance (any choice, any budget) - 1.

Writes raw.csv, table.json (the manifest entry), results.md and decoding_value.png into
--out; `--record-in <manifest.json>` also stores the table in the manifest under
`decoding_value`, after checking the ONNX files beside it are the ones measured.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import statistics
import sys
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from benchmarks.instances import SIDE_M, make_instance
from service.core.evaluate import evaluate_route
from service.core.features import normalised_trip_range
from service.planning.auto import choice_fits
from service.planning.value_table import CHOICES, CLASSICAL, ValueTable, pick
from service.timing import TIMING, Budget

INDEX_OFFSET = 5000
SIZES = (20, 50, 100, 200, 500)
BUDGETS_MS = (10, 50, 200, 1000)
START_LIMIT_MS = 5000.0  # the start alone runs to completion unless it takes longer than this
MEASURED_FILES = ("encoder.onnx", "decoder.onnx")


@dataclass(frozen=True)
class RangeBand:
    name: str
    sets: tuple[str, ...]
    side_m: float


RANGE_BANDS = (
    RangeBand("short", ("uniform-corner", "uniform-inside"), SIDE_M),
    RangeBand("medium", ("uniform-centre", "clustered"), SIDE_M),
    RangeBand("long", ("uniform-centre", "clustered"), 3000.0),
)


def band_instances(band: RangeBand, n: int, per_band: int, trained: dict):
    """`per_band` seeded instances of the band at size n, the sets taking turns; instances
    outside the policy's trained R/s range are skipped (auto would not decode them)."""
    found, index = [], INDEX_OFFSET
    while len(found) < per_band and index < INDEX_OFFSET + 50 * per_band:
        set_name = band.sets[(index - INDEX_OFFSET) % len(band.sets)]
        bench = make_instance(set_name, n, index, "paper", band.side_m)
        r = normalised_trip_range(bench.instance)
        if trained["range_norm_min"] <= r <= trained["range_norm_max"]:
            found.append(bench)
        index += 1
    return found


def measure(planner, sizes, budgets_ms, per_band: int, log=print) -> list[dict]:
    """One row per (instance, choice, budget or start)."""
    rows = []
    for band in RANGE_BANDS:
        for n in sizes:
            for bench in band_instances(band, n, per_band, planner.trained_on):
                instance = bench.instance
                batch = planner.batch_for(instance)
                r = normalised_trip_range(instance)
                t_instance = time.perf_counter()
                for choice in CHOICES:
                    runs = [("start", START_LIMIT_MS, False)] + [(f"{b:g}", b, True) for b in budgets_ms]
                    for label, budget_ms, refine in runs:
                        row = dict(
                            band=band.name, n=n, instance=f"{band.name}/{bench.key}", range_norm=round(r, 4),
                            choice=choice, budget=label, wall_ms="", mission_s="", strategy="",
                            decode_ms="", decode_mission_s="",
                        )  # fmt: skip
                        # what auto has to plan in: the budget less the planner's reserve
                        reserve_ms = TIMING.plan_reserve_ms(n, budget_ms)
                        available_ms = Budget.start(budget_ms).less_ms(reserve_ms).left_ms()
                        if refine and not choice_fits(planner, batch, choice, available_ms, refine):
                            rows.append(row)
                            continue
                        t0 = time.perf_counter()
                        result = planner.plan_choice(instance, choice, Budget.start(budget_ms), refine)
                        wall_ms = (time.perf_counter() - t0) * 1000.0
                        evaluation = evaluate_route(instance, result.route)
                        first = result.decoding.stages[0] if result.decoding.stages else None
                        row.update(
                            wall_ms=round(wall_ms, 2),
                            mission_s=round(evaluation.mission_time_s, 4),
                            strategy=result.decoding.strategy,
                            # the choice's own decoding (its first stage), before Clarke-Wright joins
                            decode_ms="" if first is None else round(first.ms, 2),
                            decode_mission_s="" if first is None else round(first.mission_time_s, 4),
                        )
                        rows.append(row)
                log(
                    f"value: {band.name} n={n} {bench.key} R/s={r:.2f}: "
                    f"{time.perf_counter() - t_instance:.1f} s"
                )
    return rows


def add_gaps(rows: list[dict]) -> None:
    best: dict[str, float] = {}
    for row in rows:
        if row["mission_s"] != "":
            best[row["instance"]] = min(best.get(row["instance"], float("inf")), float(row["mission_s"]))
    for row in rows:
        for key, gap in (("mission_s", "gap_pct"), ("decode_mission_s", "decode_gap_pct")):
            value = row[key]
            row[gap] = "" if value == "" else round((float(value) / best[row["instance"]] - 1.0) * 100.0, 4)


def lead_se_pct(mine: list[dict], classical: list[dict]) -> float | None:
    """The standard error (%) of the mean per-instance lead of `mine` over `classical` (their
    gap_pct rows of one band and budget, or of the start alone); None without two instances
    measured by both."""
    theirs = {r["instance"]: r["gap_pct"] for r in classical if r["gap_pct"] != ""}
    leads = [
        theirs[r["instance"]] - r["gap_pct"] for r in mine if r["gap_pct"] != "" and r["instance"] in theirs
    ]
    if len(leads) < 2:
        return None
    return round(statistics.stdev(leads) / len(leads) ** 0.5, 3)


def table_entry(
    rows: list[dict], budgets_ms, files_sha256: dict, command: str, measured_at: str | None = None
) -> dict:
    """The manifest's `decoding_value` entry (see service/planning/value_table.py)."""
    cells: dict[tuple[str, int], list[dict]] = defaultdict(list)
    for row in rows:
        cells[(row["band"], row["n"])].append(row)
    bands = []
    for (band, n), cell in cells.items():
        instances = sorted({r["instance"] for r in cell})
        ranges = [r["range_norm"] for r in cell]
        by_choice = {choice: [r for r in cell if r["choice"] == choice] for choice in CHOICES}
        at = defaultdict(list)  # (choice, budget label) -> its rows
        for r in cell:
            at[(r["choice"], r["budget"])].append(r)
        choices = {}
        for choice, mine in by_choice.items():
            start = [r for r in mine if r["budget"] == "start" and r["gap_pct"] != ""]
            refined, refined_se = [], []
            for b in budgets_ms:
                rows_b = at[(choice, f"{b:g}")]
                # a budget counts only when the choice ran on every instance of the band
                ok = len(rows_b) == len(instances) and all(r["gap_pct"] != "" for r in rows_b)
                refined.append(round(statistics.fmean(r["gap_pct"] for r in rows_b), 3) if ok else None)
                own = ok and choice != CLASSICAL
                refined_se.append(lead_se_pct(rows_b, at[(CLASSICAL, f"{b:g}")]) if own else None)
            decoded = [r for r in start if r["decode_gap_pct"] != ""]
            choices[choice] = {
                "start_ms": round(statistics.median(r["wall_ms"] for r in start), 2) if start else None,
                "start_gap_pct": round(statistics.fmean(r["gap_pct"] for r in start), 3) if start else None,
                "decode_ms": round(statistics.median(r["decode_ms"] for r in decoded), 2)
                if decoded
                else None,
                "decode_gap_pct": (
                    round(statistics.fmean(r["decode_gap_pct"] for r in decoded), 3) if decoded else None
                ),
                "refined_gap_pct": refined,
                "start_lead_se_pct": (
                    lead_se_pct(start, at[(CLASSICAL, "start")]) if start and choice != CLASSICAL else None
                ),
                "refined_lead_se_pct": refined_se,
            }
        bands.append(
            {
                "band": band,
                "n": n,
                "range_norm_min": min(ranges),
                "range_norm_max": max(ranges),
                "instances": len(instances),
                "choices": choices,
            }
        )
    return {
        "command": command,
        "measured_at": measured_at or time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "files_sha256": files_sha256,
        "measure": (
            "gap_pct: mean over the band's instances of mission time / the best found for that "
            "instance by any choice at any budget - 1, in %; start_*: the choice's start alone; "
            "refined_gap_pct: through auto's path at each of budgets_ms (null: the cost model said "
            "it does not fit); *_lead_se_pct: the standard error of the choice's per-instance lead "
            "over classical (classical's gap - its own) on the same instances"
        ),
        "budgets_ms": list(budgets_ms),
        "bands": bands,
    }


def picks_markdown(entry: dict) -> list[str]:
    """What the table makes `auto` pick per band and budget (`value_table.pick`, every measured
    choice taken to fit), against `classical` (auto with the policy switched off)."""
    table = ValueTable.from_entry(entry)
    budgets = entry["budgets_ms"]
    lines = [
        "**auto's pick per band and budget (the lowest measured gap; a policy choice only when its "
        "lead over classical exceeds its standard error) against the classical start (auto with the "
        "policy off), gaps in %; policy lead = classical - pick; [passed over: a lower mean within "
        "its standard error]**",
        "",
        "| trips | n | " + " | ".join(f"{b:g} ms" for b in budgets) + " |",
        "|---|---:|" + "---|" * len(budgets),
    ]
    leads, passed_over = [], 0
    for band in table.bands:
        cells = []
        for b in table.budgets_ms:
            fitting = [e for c in CHOICES if (e := table.expected(band, c, b, True)) is not None]
            classical = next((e for e in fitting if e.choice == CLASSICAL), None)
            if classical is None:
                cells.append("-")
                continue
            best, within_noise = pick(fitting)
            lead = classical.gap_pct - best.gap_pct
            leads.append((band.n, b, best.choice != CLASSICAL, lead))
            text = f"{best.choice} {best.gap_pct:.2f} vs {classical.gap_pct:.2f} ({lead:+.2f})"
            if within_noise:
                passed_over += 1
                top = min(within_noise, key=lambda e: e.gap_pct)
                text += f" [{top.choice} {top.gap_pct:.2f} ± {top.lead_se_pct:.2f}]"
            cells.append(text)
        lines.append(f"| {band.range_band} | {band.n} | " + " | ".join(cells) + " |")
    policy = sum(1 for _, _, is_policy, _ in leads if is_policy)
    lines += [
        "",
        f"- the policy's decoding is the pick in {policy} of {len(leads)} band x budget cells; in "
        f"{passed_over} a policy choice with a lower mean gap was passed over for a lead within its "
        "standard error",
    ]
    return lines


def results_markdown(entry: dict, header: list[str]) -> str:
    budgets = entry["budgets_ms"]
    lines = [*header, "", *picks_markdown(entry), ""]
    lines.append(
        "**Gap (%) to the best found per instance: the choice's decoding alone and its start as "
        "auto runs it (the better of it and Clarke-Wright; median ms), then refined at each total "
        "budget; the lowest per column in bold (what `auto` picks when it fits)**"
    )
    for band in entry["bands"]:
        lines += [
            "",
            f"*{band['band']} trips, n = {band['n']}, R/s {band['range_norm_min']:.2f}-"
            f"{band['range_norm_max']:.2f}, {band['instances']} instances*",
            "",
            "| choice | decoding ms | decoding gap | start ms | start gap | "
            + " | ".join(f"{b:g} ms" for b in budgets)
            + " |",
            "|---|---:|---:|---:|---:|" + "---:|" * len(budgets),
        ]
        columns = [[v["refined_gap_pct"][i] for v in band["choices"].values()] for i in range(len(budgets))]
        best = [min((g for g in col if g is not None), default=None) for col in columns]
        starts = [v["start_gap_pct"] for v in band["choices"].values() if v["start_gap_pct"] is not None]
        best_start = min(starts, default=None)
        for choice, v in band["choices"].items():

            def cell(g, lowest):
                if g is None:
                    return "-"
                return f"**{g:.2f}**" if g == lowest else f"{g:.2f}"

            start_ms = "-" if v["start_ms"] is None else f"{v['start_ms']:.1f}"
            decode_ms = "-" if v.get("decode_ms") is None else f"{v['decode_ms']:.1f}"
            decode_gap = cell(v.get("decode_gap_pct"), None)
            refined = " | ".join(cell(g, best[i]) for i, g in enumerate(v["refined_gap_pct"]))
            lines.append(
                f"| {choice} | {decode_ms} | {decode_gap} | {start_ms} | "
                f"{cell(v['start_gap_pct'], best_start)} | {refined} |"
            )
    return "\n".join(lines) + "\n"


def plot(entry: dict, out: Path) -> Path | None:
    """Gap against time for each choice, by n: its decoding alone (x: its median wall ms) and
    refined as auto runs it (x: the total budget); the bands of one n averaged."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    sizes = sorted({b["n"] for b in entry["bands"]})
    fig, axes = plt.subplots(2, len(sizes), figsize=(3.2 * len(sizes), 6.4), squeeze=False)
    budgets = entry["budgets_ms"]
    for k, n in enumerate(sizes):
        bands = [b for b in entry["bands"] if b["n"] == n]
        for colour, choice in enumerate(CHOICES):
            values = [b["choices"][choice] for b in bands if choice in b["choices"]]
            starts = [(v["decode_ms"], v["decode_gap_pct"]) for v in values if v.get("decode_ms") is not None]
            if starts:
                axes[0][k].scatter(
                    statistics.fmean(s[0] for s in starts),
                    statistics.fmean(s[1] for s in starts),
                    label=choice,
                    color=f"C{colour}",
                )
            curve = []
            for i, b in enumerate(budgets):
                gaps = [v["refined_gap_pct"][i] for v in values]
                if gaps and all(g is not None for g in gaps):
                    curve.append((b, statistics.fmean(gaps)))
            if curve:
                axes[1][k].plot(*zip(*curve, strict=True), marker="o", label=choice, color=f"C{colour}")
        axes[0][k].set_title(f"n = {n}: decoding alone")
        axes[1][k].set_title(f"n = {n}: refined")
        for row, xlabel in ((0, "decoding wall ms"), (1, "total budget ms")):
            axes[row][k].set_xscale("log")
            axes[row][k].set_xlabel(xlabel)
            axes[row][k].grid(alpha=0.3)
        axes[0][k].set_ylabel("gap to best found, %")
        axes[1][k].set_ylabel("gap to best found, %")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    path = out / "decoding_value.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def rerender(out: Path, note: str | None = None) -> str:
    """results.md again from table.json, keeping the header lines of the run that wrote it (those
    before the first bold heading), `note` added to them as a line."""
    entry = json.loads((out / "table.json").read_text())
    header = []
    for line in (out / "results.md").read_text().splitlines():
        if line.startswith("**"):
            break
        header.append(line)
    while header and not header[-1].strip():
        header.pop()
    if note is not None:
        header.append(note)
    markdown = results_markdown(entry, header)
    (out / "results.md").write_text(markdown)
    plot(entry, out)
    return markdown


def files_sha256(model_dir: Path) -> dict[str, str]:
    return {name: hashlib.sha256((model_dir / name).read_bytes()).hexdigest() for name in MEASURED_FILES}


def record(manifest_path: Path, entry: dict) -> None:
    """Store `entry` under the manifest's `decoding_value`, if its files are the manifest's."""
    manifest = json.loads(manifest_path.read_text())
    listed = {name: (manifest.get("files") or {}).get(name, {}).get("sha256") for name in MEASURED_FILES}
    if listed != entry["files_sha256"]:
        raise SystemExit(
            f"bench value: {manifest_path} lists other ONNX files than those measured "
            f"({listed} != {entry['files_sha256']}); not recorded"
        )
    manifest["decoding_value"] = entry
    manifest_path.write_text(json.dumps(manifest, indent=2) + "\n")


CHECK_SETS = ("uniform-centre", "uniform-corner", "uniform-inside", "clustered")
CHECK_SIZES = (20, 50, 100, 200)


def check_rows(
    planner, sizes, budgets_ms, per_set: int, presets=("paper", "limited"), log=print
) -> list[dict]:
    """`auto` against `auto` with the policy off (Clarke-Wright + refine through the same result
    path, `plan_classical`) on the benchmark's own instances (indices 0.., never in the table),
    the two back to back per instance and budget, taking turns going first."""
    from service.planning import PlanOptions

    rows, turn = [], False
    for preset in presets:
        for n in sizes:
            for set_name in CHECK_SETS:
                for index in range(per_set):
                    bench = make_instance(set_name, n, index, preset)
                    instance = bench.instance
                    for budget_ms in budgets_ms:
                        found = {}
                        turn = not turn  # the two take turns going first (per budget, and
                        for method in ("auto", "policy-off") if turn else ("policy-off", "auto"):
                            # a fresh instance per call, as a request has (none inherits the other's caches)
                            instance = make_instance(set_name, n, index, preset).instance
                            t0 = time.perf_counter()
                            if method == "auto":
                                result = planner.plan(instance, PlanOptions(), Budget.start(budget_ms))
                            else:
                                result = planner.plan_classical(instance, Budget.start(budget_ms))
                            wall_ms = (time.perf_counter() - t0) * 1000.0
                            found[method] = (
                                evaluate_route(instance, result.route).mission_time_s,
                                wall_ms,
                                result,
                            )
                        auto_s, auto_ms, auto = found["auto"]
                        off_s, off_ms, _ = found["policy-off"]
                        rows.append(
                            dict(
                                preset=preset, n=n, instance=bench.key, budget_ms=budget_ms,
                                auto_s=round(auto_s, 4), off_s=round(off_s, 4),
                                auto_wall_ms=round(auto_ms, 2), off_wall_ms=round(off_ms, 2),
                                strategy=auto.decoding.strategy, fallback=int(auto.decoding.fallback),
                                policy_start=int(not auto.decoding.strategy.startswith("clarke-wright")),
                            )
                        )  # fmt: skip
                    turn = not turn  # ... from instance to instance at each budget)
                log(f"value check: {preset} n={n} {set_name}: done")
    return rows


def check_markdown(rows: list[dict], header: list[str]) -> str:
    lines = [
        *header,
        "",
        "**auto against auto with the policy off (Clarke-Wright + refine), same instances and "
        "budgets, back to back: mean of auto / off - 1 in % (negative: the policy helps), the share "
        "of requests whose refined route started from the policy's decoding, fallbacks**",
        "",
        "| preset | n | budget ms | requests | auto vs off | auto better / worse | policy start | fallbacks | auto wall max ms |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    cells: dict[tuple, list[dict]] = defaultdict(list)
    for row in rows:
        cells[(row["preset"], row["n"], row["budget_ms"])].append(row)
    for (preset, n, budget_ms), cell in cells.items():
        ratio = statistics.fmean(r["auto_s"] / r["off_s"] - 1.0 for r in cell) * 100.0
        better = sum(r["auto_s"] < r["off_s"] - 1e-9 for r in cell)
        worse = sum(r["auto_s"] > r["off_s"] + 1e-9 for r in cell)
        starts = sum(r["policy_start"] for r in cell)
        fallbacks = sum(r["fallback"] for r in cell)
        wall = max(r["auto_wall_ms"] for r in cell)
        lines.append(
            f"| {preset} | {n} | {budget_ms:g} | {len(cell)} | {ratio:+.2f} % | {better} / {worse} | "
            f"{starts}/{len(cell)} | {fallbacks} | {wall:.0f} |"
        )
    return "\n".join(lines) + "\n"


def run_check(args: argparse.Namespace, planner, out: Path, header: list[str]) -> int:
    sizes = tuple(args.sizes) if args.sizes else CHECK_SIZES
    budgets_ms = tuple(args.budgets) if args.budgets else BUDGETS_MS
    rows = check_rows(planner, sizes, budgets_ms, args.per_band)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "raw.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    markdown = check_markdown(rows, header)
    (out / "results.md").write_text(markdown)
    print(markdown)
    return 0


def add_value_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--per-band",
        type=int,
        default=4,
        help="`value`: instances per size and range band (with --check: per set)",
    )
    parser.add_argument("--record-in", default=None, help="`value`: manifest.json to store the table in")
    parser.add_argument(
        "--check",
        action="store_true",
        help="`value`: auto against auto with the policy off on the benchmark's instances (out of the table's sample)",
    )


def run_value(args: argparse.Namespace, out: Path, command: str, machine: str, versions: str) -> int:
    from benchmarks.fleet import load_planner

    sizes = tuple(args.sizes) if args.sizes else SIZES
    budgets_ms = tuple(args.budgets) if args.budgets else BUDGETS_MS
    planner, name = load_planner(args.model_dir)
    if name == "classical":
        print("bench value: needs the learned policy", file=sys.stderr)
        return 2
    from service.api.planning import freeze_loaded_objects

    freeze_loaded_objects()  # as the server does: no full collection walks the model mid-request
    from service.api.planning import resolve_model_dir

    model_dir = resolve_model_dir(Path(args.model_dir))
    started = time.time()
    if args.check:
        model = planner.model
        header = [
            "# Benchmark `value --check`: auto with and without the policy",
            "",
            f"- command: `{command}`",
            f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}",
            f"- machine: {machine}; inference threads 1",
            f"- policy: {model.name} version {model.version} (sha256 {(model.sha256 or '')[:12]}), "
            f"decoding-value table {'present' if planner.value_table is not None else 'absent'}",
            f"- instances: the benchmark's sets ({', '.join(CHECK_SETS)}) on the 7 km map, indices "
            f"0-{args.per_band - 1} per set, presets paper and limited",
        ]
        return run_check(args, planner, out, header)
    rows = measure(planner, sizes, budgets_ms, args.per_band)
    add_gaps(rows)
    entry = table_entry(rows, budgets_ms, files_sha256(model_dir), command)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "raw.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / "table.json").write_text(json.dumps(entry, indent=2) + "\n")
    model = planner.model
    header = [
        "# Benchmark `value`: the decoding-value table",
        "",
        f"- command: `{command}`",
        f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, run time {time.time() - started:.0f} s",
        f"- machine: {machine}; inference threads 1",
        f"- versions: {versions}",
        f"- policy: {model.name} version {model.version} (sha256 {(model.sha256 or '')[:12]})",
        f"- instances: {args.per_band} per band (indices from {INDEX_OFFSET}), preset paper; bands: "
        + "; ".join(f"{b.name}: {', '.join(b.sets)} on a {b.side_m / 1000:g} km map" for b in RANGE_BANDS),
        "- every choice runs through auto's path (`LearnedPlanner.plan_choice`); `-`: the cost model "
        "said it does not fit that budget (auto would not run it)",
    ]
    markdown = results_markdown(entry, header)
    (out / "results.md").write_text(markdown)
    plot(entry, out)
    print(markdown)
    if args.record_in:
        record(Path(args.record_in), entry)
        print(f"bench value: recorded in {args.record_in}")
    return 0


NUMERIC = (
    "n",
    "range_norm",
    "wall_ms",
    "mission_s",
    "decode_ms",
    "decode_mission_s",
    "gap_pct",
    "decode_gap_pct",
)


def rows_of_raw(path: Path) -> list[dict]:
    """The rows of a value run's raw.csv, numbers as numbers ("" stays "")."""
    rows = []
    with path.open() as f:
        for row in csv.DictReader(f):
            for key in NUMERIC:
                if key in row and row[key] != "":
                    row[key] = int(row[key]) if key == "n" else float(row[key])
            rows.append(row)
    return rows


def rebuild(out: Path, record_in: Path | None = None) -> str:
    """table.json again from the run's raw.csv (the table's figures are a function of the raw
    rows; its command, files and measurement time are kept), then results.md and the plot; with
    `record_in`, the table is stored in that manifest."""
    previous = json.loads((out / "table.json").read_text())
    rows = rows_of_raw(out / "raw.csv")
    add_gaps(rows)
    entry = table_entry(
        rows,
        previous["budgets_ms"],
        previous["files_sha256"],
        previous["command"],
        previous.get("measured_at"),
    )
    entry["rebuilt_at"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    (out / "table.json").write_text(json.dumps(entry, indent=2) + "\n")
    markdown = rerender(
        out,
        f"- table rebuilt from raw.csv at {entry['rebuilt_at']} (`python -m benchmarks.decoding_value "
        f"--rebuild {out}`): its figures unchanged, the standard errors of the leads over classical added",
    )
    if record_in is not None:
        record(record_in, entry)
    return markdown


if __name__ == "__main__":  # python -m benchmarks.decoding_value --rerender|--rebuild <out>
    parser = argparse.ArgumentParser(description="a value run's table.json and results.md again")
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--rerender", type=Path, help="results.md and the plot from table.json")
    what.add_argument("--rebuild", type=Path, help="table.json from raw.csv, then --rerender")
    parser.add_argument(
        "--record-in", type=Path, default=None, help="with --rebuild: the manifest to store it in"
    )
    args = parser.parse_args()
    if args.rebuild is not None:
        print(rebuild(args.rebuild, args.record_in))
    else:
        print(rerender(args.rerender))
