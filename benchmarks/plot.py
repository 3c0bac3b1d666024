"""Mission-time gap against latency, one PNG per size (a panel per preset), Pareto front drawn.

    python -m benchmarks.plot benchmarks/results/tables   # redraw from its summary.csv

A method run on only some of the instances (the 10 s runs) is drawn hollow, labelled
with its instance count, and left out of the Pareto front: its gap is over other instances.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from benchmarks.harness import Summary

COLOURS = {
    "greedy": "#1f77b4",
    "sample": "#2ca02c",
    "beam": "#17becf",
    "multistart": "#9467bd",
    "auto": "#d62728",
    "cw": "#7f7f7f",
    "cw+ls": "#444444",
    "ortools": "#ff7f0e",
    "pyvrp": "#8c564b",
    "hgs": "#e377c2",
    "vroom": "#bcbd22",
    "alns": "#006400",
}
MARKERS = {"auto": "o", "ortools": "s", "pyvrp": "^", "hgs": "v", "vroom": "P", "alns": "X"}


def pareto_front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The points no other point beats in both latency and gap, by increasing latency."""
    front: list[tuple[float, float]] = []
    for x, y in sorted(points):
        if not front or y < front[-1][1]:
            front.append((x, y))
    return front


def plot_gap_vs_latency(summaries: list[Summary], out_dir: Path, set_name: str = "all") -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    by_size: dict[int, dict[str, list[Summary]]] = defaultdict(lambda: defaultdict(list))
    for s in summaries:
        if s.set_name == set_name and s.solved:
            by_size[s.n][s.preset].append(s)
    paths = []
    for n, per_preset in sorted(by_size.items()):
        presets = sorted(per_preset, key=lambda p: (p != "paper", p))
        fig, axes = plt.subplots(1, len(presets), figsize=(6.5 * len(presets) + 1.2, 4.8), squeeze=False)
        for ax, preset in zip(axes[0], presets):
            items = per_preset[preset]
            full = max(s.instances for s in items)
            families: dict[str, list[Summary]] = defaultdict(list)
            for s in items:
                families[s.family].append(s)
            for family, members in families.items():
                members.sort(key=lambda s: s.budget_ms or 0.0)
                xs = [max(s.mean_wall_ms, 1e-2) for s in members]
                ys = [s.mean_gap_pct for s in members]
                colour = COLOURS.get(family, "black")
                marker = MARKERS.get(family, "D")
                whole = [k for k, s in enumerate(members) if s.instances == full]
                ax.plot(
                    [xs[k] for k in whole],
                    [ys[k] for k in whole],
                    marker=marker,
                    linestyle="-" if len(whole) > 1 else "none",
                    color=colour,
                    label=family,
                )
                for s, x, y in zip(members, xs, ys):
                    label = s.method if s.budget_ms is None else f"{s.budget_ms:g}"
                    if s.solved < s.instances:
                        label += f" ({s.solved}/{s.instances} solved)"
                    if s.instances < full:
                        label += f" (on {s.instances} of {full})"
                        ax.plot(
                            [x], [y], marker=marker, color=colour, markerfacecolor="none", linestyle="none"
                        )
                    ax.annotate(label, (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7)
            front = pareto_front(
                [(max(s.mean_wall_ms, 1e-2), s.mean_gap_pct) for s in items if s.instances == full]
            )
            fx = [p[0] for p in front] + [ax.get_xlim()[1]]
            fy = [p[1] for p in front] + [front[-1][1]]
            ax.step(
                fx, fy, where="post", color="black", alpha=0.35, linewidth=3, label="Pareto front", zorder=0
            )
            ax.set_xscale("log")
            ax.xaxis.set_major_locator(LogLocator(base=10.0))
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xlabel("wall time per instance, mean (ms, log)")
            ax.set_ylabel("mean gap to best known mission time (%)")
            ax.set_title(f"n = {n}, preset {preset}")
            ax.grid(True, which="both", alpha=0.3)
        handles, labels = axes[0][-1].get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=8, loc="center right")
        fig.tight_layout(rect=(0, 0, 0.9, 1))
        path = out_dir / f"gap_vs_latency_n{n}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def load_summaries(path: Path) -> list[Summary]:
    """Summaries back from a summary.csv."""
    import csv
    from dataclasses import fields

    kinds = {f.name: f.type for f in fields(Summary)}
    out = []
    with path.open(encoding="utf-8") as handle:
        for record in csv.DictReader(handle):
            values = {}
            for name, text in record.items():
                kind = str(kinds[name])
                if text == "":
                    values[name] = None
                elif kind.startswith("int"):
                    values[name] = int(text)
                elif kind.startswith("float"):
                    values[name] = float(text)
                else:
                    values[name] = text
            out.append(Summary(**values))
    return out


if __name__ == "__main__":
    import sys

    for directory in sys.argv[1:]:
        for written in plot_gap_vs_latency(load_summaries(Path(directory) / "summary.csv"), Path(directory)):
            print(f"wrote {written}")
