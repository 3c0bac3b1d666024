"""The held-out selection rule: a fixed map's trip range, and `uav-route select`'s verdict."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from train_support import tiny_config  # noqa: E402

from model_export.data import sample_instances, validation_set  # noqa: E402
from model_export.selection import MAP_SIDE_M, RULE  # noqa: E402
from model_export.selection import main as select_main  # noqa: E402
from model_export.train import Trainer  # noqa: E402


def test_a_map_range_is_the_same_range_in_metres_for_every_instance():
    # A 7 km side and R = 20.19 km: R / side = 2.884; the farthest point is s sides away,
    # so r = 2.884 / s, i.e. r * s (in sides) is the same for every instance.
    rng = np.random.default_rng(0)
    side_m, range_m = 7000.0, 20188.0
    batch = sample_instances(rng, 5, 30, "uniform", "corner", range_sides=range_m / side_m)
    raw = np.random.default_rng(0)  # the same draws, un-normalised, to recover s
    corners = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    base = corners[raw.integers(0, 4, size=5)]
    points = raw.uniform(0.0, 1.0, (5, 30, 2))
    s_sides = np.linalg.norm(points - base[:, None, :], axis=-1).max(axis=1)
    np.testing.assert_allclose(batch.range_norm * s_sides * side_m, range_m)
    assert np.all((batch.range_norm >= range_m / side_m / np.sqrt(2)) & (batch.range_norm < 4.0))


def test_the_map_set_is_drawn_on_the_benchmarks_map():
    benchmarks = pytest.importorskip("benchmarks.instances")  # the trainer does not import it
    assert MAP_SIDE_M == benchmarks.SIDE_M == 7000.0


def test_the_rule_sets_are_seeded_and_the_map_set_stays_in_the_benchmark_range():
    trainer, map_set = RULE
    assert trainer.range_sides is None and map_set.range_sides == pytest.approx(2.884, abs=1e-3)
    ranges = np.concatenate(
        [b.range_norm for b in validation_set(map_set.seed, 2, (50,), map_set.range_sides)]
    )
    assert ranges.min() >= 2.0 and ranges.max() < 8.0
    again = np.concatenate(
        [b.range_norm for b in validation_set(map_set.seed, 2, (50,), map_set.range_sides)]
    )
    np.testing.assert_array_equal(ranges, again)


def test_select_prints_both_sets_and_keeps_the_incumbent_on_a_tie(tmp_path, capsys):
    Trainer(tiny_config(tmp_path / "run")).run()
    last = str(tmp_path / "run" / "last.pt")
    args = [last, last, "--per-cell", "1", "--sizes", "8", "--threads", "1"]
    assert select_main(args) == 0
    out = capsys.readouterr().out
    assert "held-out set `trainer` (seed 4242)" in out and "held-out set `map` (seed 4343)" in out
    scores = [line.split("|")[-2] for line in out.splitlines() if line.startswith(f"| {last} |")]
    assert len(scores) == 6 and scores[0::2] == scores[1::2]  # two sets and the total, twice
    assert out.strip().endswith(f"chosen: {last}")


def test_select_records_the_exported_checkpoints_held_out_figures_in_its_manifest(tmp_path, capsys):
    import json

    from model_export.export import export_policy
    from model_export.train import policy_of_state

    Trainer(tiny_config(tmp_path / "run")).run()
    last = tmp_path / "run" / "last.pt"
    state = torch.load(last, map_location="cpu", weights_only=False)
    export_policy(policy_of_state(state), tmp_path / "model")
    manifest_path = tmp_path / "model" / "manifest.json"
    args = [
        str(last),
        "--per-cell",
        "1",
        "--sizes",
        "8,12",
        "--threads",
        "1",
        "--record-in",
        str(manifest_path),
    ]
    assert select_main(args) == 0
    out = capsys.readouterr().out
    held_out = json.loads(manifest_path.read_text())["held_out"]
    assert [s["name"] for s in held_out["sets"]] == ["trainer", "map"]
    exported = json.loads(manifest_path.read_text())["files"]
    assert held_out["files_sha256"] == {name: entry["sha256"] for name, entry in exported.items()}
    for recorded in held_out["sets"]:
        # the printed table's row and the recorded figures are the same numbers
        row = next(
            line
            for line in out.split(f"held-out set `{recorded['name']}`")[1].splitlines()
            if line.startswith(f"| {last} |")
        )
        cells = [float(c) for c in row.split("|")[2:-1]]
        figures = recorded["figures"]
        expected = [figures[f"{k}_gap_n{n}"] for k in ("greedy", "multistart") for n in (8, 12)]
        np.testing.assert_allclose(cells[:-1], expected, atol=0.006)
        assert cells[-1] == pytest.approx(recorded["score"], abs=6e-4)
        assert recorded["sizes"] == [8, 12] and 2.0 <= recorded["range_norm_min"] < recorded["range_norm_max"]
    map_set = held_out["sets"][1]
    assert map_set["range_sides"] == pytest.approx(2.884, abs=1e-3) and map_set["range_norm_max"] < 8.0

    # a checkpoint that is not the exported one is refused, and nothing is written
    other = tmp_path / "other.pt"
    state["policy"] = {k: v + 1.0 if v.is_floating_point() else v for k, v in state["policy"].items()}
    torch.save(state, other)
    before = manifest_path.read_text()
    with pytest.raises(SystemExit):
        select_main([str(other), "--per-cell", "1", "--sizes", "8", "--record-in", str(manifest_path)])
    assert "are not those of" in capsys.readouterr().err and manifest_path.read_text() == before
