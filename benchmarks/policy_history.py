"""Every shipped policy version against PyVRP with 10 s, from the kept `--suite policy` runs.

Each version's run of `uav-route bench --suite policy` is kept when the next version ships
(`benchmarks/results/policy_v<version>/raw.csv`; the current one in `policy/`). All runs
draw the same seeded instances, so one table per decoding strategy, a row per version,
shows the progress. Every version is measured against the current run's PyVRP, so the
rows differ only by the policy:

    python -m benchmarks.policy_history            # current version from the manifest
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from benchmarks.against_reference import gaps_against, read_rows

RESULTS = Path("benchmarks/results")
MANIFEST = Path("checkpoints/policy/manifest.json")


def kept_runs(results: Path) -> list[tuple[str, Path]]:
    """[(version, raw.csv)] of the kept runs, newest version first."""
    runs = []
    for directory in results.glob("policy_v*"):
        match = re.fullmatch(r"policy_v(\d+(?:\.\d+)*)", directory.name)
        if match and (directory / "raw.csv").is_file():
            runs.append((match.group(1), directory / "raw.csv"))
    return sorted(runs, key=lambda run: [int(part) for part in run[0].split(".")], reverse=True)


def history_tables(
    current: tuple[str, Path],
    older: list[tuple[str, Path]],
    methods: tuple[str, ...] = ("multistart", "greedy"),
    reference: str = "pyvrp@10000ms",
    baseline: str = "cw",
) -> str:
    """Markdown: per method a table of ratio-of-means gaps (%) to the reference, a row per
    version, closed by the current run's baseline (Clarke-Wright) for comparison."""
    rows = read_rows(str(current[1]))
    for version, path in older:
        rows += read_rows(str(path), f"{version} ")
    gaps = gaps_against(rows, reference)
    sizes = sorted({n for method, n in gaps if method == methods[0]})
    labels = [(current[0], "")] + [(version, f"{version} ") for version, _ in older]

    def cells(method: str) -> str:
        values = [gaps.get((method, n)) for n in sizes]
        return " | ".join("" if g is None else f"{g['ratio_pct']:+.2f} %" for g in values)

    lines = [f"Mean mission time against {reference} on the same instances (ratio of means - 1)."]
    for method in methods:
        lines += ["", f"| {method} | " + " | ".join(f"n = {n}" for n in sizes) + " |"]
        lines.append("|---|" + "---:|" * len(sizes))
        lines += [f"| {version} | {cells(label + method)} |" for version, label in labels]
        if any(m == baseline for m, _ in gaps):
            lines.append(f"| {baseline} | {cells(baseline)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--results", type=Path, default=RESULTS, help="the folder with policy/ and policy_v*/"
    )
    parser.add_argument("--current", help="the current run's version (default: the manifest's)")
    parser.add_argument("--manifest", type=Path, default=MANIFEST)
    args = parser.parse_args(argv)
    current_raw = args.results / "policy" / "raw.csv"
    if not current_raw.is_file():
        parser.error(f"{current_raw} not found")
    version = args.current or json.loads(args.manifest.read_text())["version"]
    older = [run for run in kept_runs(args.results) if run[0] != version]
    print(history_tables((version, current_raw), older))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
