"""OnnxPolicy: the manifest's sha256 guard, the interface check, and what encode/step return."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from service.inference.onnx_policy import ModelLoadError, OnnxPolicy

MODEL_DIR = Path(__file__).resolve().parents[1] / "checkpoints" / "policy"


@pytest.fixture(scope="module")
def policy() -> OnnxPolicy:
    return OnnxPolicy.load(MODEL_DIR, threads=1)


@pytest.fixture
def model_copy(tmp_path) -> Path:
    out = tmp_path / "policy"
    shutil.copytree(MODEL_DIR, out)
    return out


def test_loads_and_reports_name_version_and_combined_sha(policy):
    info = policy.info
    manifest = json.loads((MODEL_DIR / "manifest.json").read_text())
    assert info["name"] == manifest["name"] and info["version"] == manifest["version"]
    assert len(info["sha256"]) == 64
    assert policy.digests["decoder.onnx"] == manifest["files"]["decoder.onnx"]["sha256"]


def test_parent_directory_with_a_policy_folder_is_accepted():
    assert OnnxPolicy.load(MODEL_DIR.parent).model_dir == MODEL_DIR


def test_a_changed_byte_fails_loudly_naming_the_file(model_copy):
    data = bytearray((model_copy / "decoder.onnx").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (model_copy / "decoder.onnx").write_bytes(bytes(data))
    with pytest.raises(ModelLoadError, match=r"decoder\.onnx: sha256 .* does not match"):
        OnnxPolicy.load(model_copy)


def test_a_missing_file_fails_loudly(model_copy):
    (model_copy / "encoder.onnx").unlink()
    with pytest.raises(ModelLoadError, match=r"encoder\.onnx: missing"):
        OnnxPolicy.load(model_copy)


def test_a_missing_manifest_fails_loudly(model_copy):
    (model_copy / "manifest.json").unlink()
    with pytest.raises(ModelLoadError, match="no manifest.json"):
        OnnxPolicy.load(model_copy)


def test_a_manifest_without_checksums_fails(model_copy):
    manifest = json.loads((model_copy / "manifest.json").read_text())
    del manifest["files"]["encoder.onnx"]["sha256"]
    (model_copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ModelLoadError, match="no sha256"):
        OnnxPolicy.load(model_copy)


def test_trained_range_comes_from_the_manifest_with_defaults(policy, monkeypatch):
    monkeypatch.setitem(policy.manifest, "trained_on", {"n_max": 120})
    assert policy.trained_on == {"n_min": 10, "n_max": 120, "range_norm_min": 2.0, "range_norm_max": 30.0}
    monkeypatch.delitem(policy.manifest, "trained_on")
    assert policy.trained_on == {"n_min": 10, "n_max": 200, "range_norm_min": 2.0, "range_norm_max": 30.0}


def test_encode_and_step_shapes_and_masking(policy):
    rng = np.random.default_rng(0)
    coords = np.vstack([[0.0, 0.0], rng.uniform(-1, 1, (9, 2))])
    coords /= np.linalg.norm(coords, axis=1).max()
    cache = policy.encode(coords, 3.0)
    assert cache.node_embeddings.shape == (1, 10, 128)
    assert cache.glimpse_key.shape == (1, 8, 10, 16)
    rollouts = 5
    mask = np.ones((1, rollouts, 10), dtype=bool)
    mask[..., 0] = False
    mask[0, 1, 3:] = False
    log_probs = policy.step(cache, np.zeros((1, rollouts), np.int64), np.full((1, rollouts), 3.0), mask)
    assert log_probs.shape == (1, rollouts, 10)
    assert np.all(np.isneginf(log_probs[~mask]))
    np.testing.assert_allclose(np.exp(log_probs).sum(axis=-1), 1.0, rtol=1e-5)
    # the pre-bound stepper gives the same numbers
    stepper = policy.stepper(cache, rollouts)
    again = stepper(np.zeros(rollouts, np.int64), np.full(rollouts, 3.0), mask.reshape(rollouts, 10))
    np.testing.assert_allclose(again, log_probs, rtol=1e-6)


def test_validation_gap_at_the_nearest_validated_size():
    from service.inference.onnx_policy import OnnxPolicy

    manifest = {
        "validation": {
            "greedy_gap_cw_pct": 12.0,
            "multistart_gap_cw_pct": 3.4,
            "greedy_gap_n20": 9.0,
            "multistart_gap_n20": -0.3,
            "greedy_gap_n100": 14.0,
            "multistart_gap_n100": 6.9,
        }
    }
    policy = OnnxPolicy(None, manifest, {}, None, None)
    assert policy.validation_gap_cw_pct_at(15) == -0.3
    assert policy.validation_gap_cw_pct_at(60) == -0.3  # 20 and 100 tie at 40 away: the smaller size
    assert policy.validation_gap_cw_pct_at(61) == 6.9
    assert policy.validation_gap_cw_pct_at(1000) == 6.9
    assert (
        OnnxPolicy(None, {"validation": {"greedy_gap_cw_pct": 2.0}}, {}, None, None).validation_gap_cw_pct_at(
            50
        )
        == 2.0
    )


def test_start_gap_reads_the_held_out_set_whose_range_holds_the_request():
    from service.inference.onnx_policy import OnnxPolicy

    def held_out_set(name, low, high, gap_n20, gap_n100):
        figures = {"greedy_gap_n20": 9.0, "multistart_gap_n20": gap_n20, "greedy_gap_n100": 15.0}
        figures["multistart_gap_n100"] = gap_n100
        return {"name": name, "range_norm_min": low, "range_norm_max": high, "figures": figures}

    manifest = {
        "validation": {"greedy_gap_n20": 9.5, "multistart_gap_n20": 0.3},
        "files": {"encoder.onnx": {"sha256": "ab"}},
        "held_out": {
            "files_sha256": {"encoder.onnx": "ab"},
            "sets": [held_out_set("trainer", 2.0, 11.0, 0.3, 3.5), held_out_set("map", 2.0, 6.5, -2.4, 1.1)],
        },
    }
    policy = OnnxPolicy(None, manifest, {}, None, None)
    inside_map = policy.start_gap(20, 3.0)  # both spans hold 3.0: the narrower, the map's
    assert inside_map.gap_pct == -2.4 and "`map` (R/s 2.00-6.50) at n = 20" in inside_map.source
    assert policy.start_gap(20, 9.0).gap_pct == 0.3  # only the trainer's span holds 9
    assert policy.start_gap(90, 3.0).gap_pct == 1.1  # nearest size
    assert policy.start_gap(20, 3.0, "greedy").gap_pct == 9.0
    assert policy.start_gap(20, 40.0).gap_pct == 0.3  # outside both: the nearer span, the trainer's
    assert policy.start_gap(20, 1.5).gap_pct == -2.4  # below both: equally near, the narrower
    manifest["files"]["encoder.onnx"]["sha256"] = "cd"  # recorded for other files: not read
    assert policy.start_gap(20, 3.0).source.startswith("validation")
    del manifest["held_out"]
    fallback = policy.start_gap(20, 3.0)
    assert fallback.gap_pct == 0.3 and fallback.source.startswith("validation")
    assert OnnxPolicy(None, {}, {}, None, None).start_gap(20, 3.0) is None


def test_a_missing_trainer_file_is_not_needed_but_a_wrong_one_is_refused(model_copy):
    """policy.pt is listed in the manifest but serving never reads it: an image may leave it out;
    when it is there, its sha256 must still match."""
    (model_copy / "policy.pt").unlink()
    OnnxPolicy.load(model_copy)
    (model_copy / "policy.pt").write_bytes(b"not the trained weights")
    with pytest.raises(ModelLoadError, match=r"policy\.pt: sha256"):
        OnnxPolicy.load(model_copy)
