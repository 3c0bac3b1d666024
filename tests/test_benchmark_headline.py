"""The generated headline table of BENCHMARKS.md reads both suites' summaries."""

import csv

from benchmarks.writeup import headline_table, wall_range_ms, wrap_prose

FIELDS = ["preset", "n", "set_name", "method", "instances", "solved", "mean_gap_pct", "mean_wall_ms"]


def write_summary(path, rows):
    path.parent.mkdir(parents=True)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(dict(zip(FIELDS, row)) for row in rows)


def test_headline_joins_the_suites_per_size_and_marks_unsolved(tmp_path):
    write_summary(
        tmp_path / "tables" / "summary.csv",
        [
            ("paper", 20, "all", "auto@200ms", 12, 12, 0.5, 190.0),
            ("paper", 20, "uniform-centre", "auto@200ms", 3, 3, 9.0, 190.0),  # one set: not read
            ("limited", 20, "all", "auto@200ms", 12, 12, 7.0, 190.0),  # other preset: not read
            ("paper", 200, "all", "ortools@200ms", 8, 4, 22.25, 203.0),
        ],
    )
    write_summary(
        tmp_path / "large" / "summary.csv", [("paper", 500, "all", "auto@300ms", 6, 6, 0.26, 290.0)]
    )
    lines = headline_table(tmp_path).splitlines()
    assert lines[0].startswith("| mean gap to best known (preset `paper`) | n = 20 | n = 200 | n = 500 |")
    auto = next(line for line in lines if line.startswith("| `auto` @ 200 ms"))
    assert auto.endswith("| 0.50 % |  | 0.26 % | 190-290 ms |")
    ortools = next(line for line in lines if line.startswith("| OR-Tools @ 200 ms"))
    assert "| 22.25 % [4/8] |" in ortools
    assert not any(line.startswith("| PyVRP") for line in lines)  # no row for a method not run


def test_headline_is_empty_without_results(tmp_path):
    assert headline_table(tmp_path) == ""


def test_wall_range_switches_to_seconds_from_two():
    assert wall_range_ms([2.94, 9.31]) == "2.9-9.3 ms"
    assert wall_range_ms([191.2, 289.0]) == "191-289 ms"
    assert wall_range_ms([24.0, 4240.0]) == "0.024-4.2 s"


def test_prose_is_wrapped_and_tables_and_code_are_not():
    long_row = "| " + " | ".join(f"cell {i}" for i in range(30)) + " |"
    code = "uav-route bench --suite policy        # " + "x" * 90
    prose = "word " * 30 + "at n = 200 it took 10 ms (`python -m benchmarks.writeup`) - a dash"
    item = "- " + "item " * 30
    text = "\n".join([long_row, "```sh", code, "```", prose, item])
    lines = wrap_prose(text, width=60).splitlines()
    assert lines[:4] == [long_row, "```sh", code, "```"]
    wrapped = lines[4:]
    assert all(len(line) <= 60 for line in wrapped if "`python" not in line)
    assert not any(line.startswith(("- a", "= ", "ms", "200")) for line in wrapped)
    assert any("n = 200" in line for line in wrapped) and any("10 ms" in line for line in wrapped)
    assert any("`python -m benchmarks.writeup`" in line for line in wrapped)
    item_lines = wrapped[next(i for i, line in enumerate(wrapped) if line.startswith("- item")) :]
    assert len(item_lines) > 1 and all(line.startswith("  item") for line in item_lines[1:])
    assert " ".join(" ".join(wrapped).split()) == " ".join(f"{prose} {item}".split())
