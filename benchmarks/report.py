"""CSV and markdown output of a benchmark run."""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

from benchmarks.harness import Row, Summary, as_dicts


def write_csv(path: Path, records: list[dict]) -> None:
    if not records:
        path.write_text("")
        return
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(records[0]))
        writer.writeheader()
        writer.writerows(records)


def _quality_cell(s: Summary | None, cell_instances: int) -> str:
    if s is None:
        return ""
    subset = f" ‡{s.instances}" if s.instances < cell_instances else ""
    if not s.solved:
        return f"— [0/{s.instances}]{subset}"
    cell = f"{s.mean_mission_h:.3f} h, {s.mean_gap_pct:+.2f} %"
    if s.solved < s.instances:
        cell += f" [{s.solved}/{s.instances}]"
    if s.fallbacks:
        cell += f" †{s.fallbacks}"
    return cell + subset


def _wall_cell(s: Summary | None) -> str:
    if s is None:
        return ""
    cell = f"{s.mean_wall_ms:.1f}" if s.mean_wall_ms < 100 else f"{s.mean_wall_ms:.0f}"
    if s.within_budget_pct is not None:
        cell += f" ({s.within_budget_pct:.0f} %)"
    return cell


def markdown_tables(summaries: list[Summary], method_order: list[str], set_name: str = "all") -> str:
    """Per preset: mission time and gap per method and size, then mean wall time per instance."""
    cells: dict[tuple, Summary] = {}
    sizes_of: dict[str, set[int]] = defaultdict(set)
    counts: dict[tuple, int] = defaultdict(int)
    for s in summaries:
        if s.set_name == set_name:
            cells[(s.preset, s.n, s.method)] = s
            sizes_of[s.preset].add(s.n)
            counts[(s.preset, s.n)] = max(counts[(s.preset, s.n)], s.instances)
    lines = []
    for preset in sorted(sizes_of, key=lambda p: (p != "paper", p)):
        sizes = sorted(sizes_of[preset])
        methods = [m for m in method_order if any((preset, n, m) in cells for n in sizes)]
        header = "| method | " + " | ".join(f"n = {n}" for n in sizes) + " |"
        rule = "|---|" + "---:|" * len(sizes)
        per_cell = ", ".join(f"n = {n}: {counts[(preset, n)]}" for n in sizes)
        lines += [
            f"**Preset `{preset}`: mean mission time and mean gap to the best known** "
            f"(instances per size: {per_cell})",
            "",
            header,
            rule,
        ]
        lines += [
            f"| {m} | "
            + " | ".join(_quality_cell(cells.get((preset, n, m)), counts[(preset, n)]) for n in sizes)
            + " |"
            for m in methods
        ]
        lines += [
            "",
            f"**Preset `{preset}`: mean wall time per instance (ms; budgeted methods: share of runs "
            "within the budget)**",
            "",
            header,
            rule,
        ]
        lines += [
            f"| {m} | " + " | ".join(_wall_cell(cells.get((preset, n, m))) for n in sizes) + " |"
            for m in methods
        ]
        lines.append("")
    lines.append(
        "[k/N]: solved k of N instances in time (means over the solved ones); "
        "†k: the planner fell back to a classical heuristic on k instances; "
        "‡k: run on only k of the instances (the sets in turn), so compare its gap, not its mean time."
    )
    return "\n".join(lines) + "\n"


def write_outputs(
    out_dir: Path, rows: list[Row], summaries: list[Summary], method_order: list[str], meta: str
) -> str:
    """raw.csv, summary.csv and results.md in `out_dir`; returns the markdown."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(out_dir / "raw.csv", as_dicts(rows))
    write_csv(out_dir / "summary.csv", as_dicts(summaries))
    text = meta + "\n" + markdown_tables(summaries, method_order)
    (out_dir / "results.md").write_text(text, encoding="utf-8")
    return text
