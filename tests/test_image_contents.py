"""The serving image ships only the model files serving reads; the container check's set-up.

`scripts/container_check.sh` builds and runs the image for real (buildah, podman; minutes):
these tests check what it and the Dockerfile rely on, in a second.
"""

from __future__ import annotations

import fnmatch
import os
import re
import subprocess

from api_support import REPO
from test_security import final_stage

from service.api.model_files import copy_serving_files, serving_files
from service.inference.onnx_policy import OnnxPolicy

CHECKPOINTS = REPO / "checkpoints"
TRAINING_LEFTOVERS = (
    "policy.pt",
    "trainer_state.pt",
    "train_log.csv",
    "train_curve.png",
    "train_config.json",
)
SCRIPT = REPO / "scripts" / "container_check.sh"


def test_the_served_files_are_enough_to_load_the_model_and_nothing_more(tmp_path):
    copied = copy_serving_files(CHECKPOINTS, tmp_path / "model")
    names = {path.name for path in copied}
    assert {"manifest.json", "encoder.onnx", "decoder.onnx"} <= names
    assert not names & set(TRAINING_LEFTOVERS)
    files = {p.relative_to(tmp_path / "model") for p in (tmp_path / "model").rglob("*") if p.is_file()}
    assert files == set(copied) == set(serving_files(CHECKPOINTS))
    assert names == {"manifest.json", "encoder.onnx", "decoder.onnx"}
    policy = OnnxPolicy.load(tmp_path / "model")  # the served files' sha256 check out
    assert policy.sha256 == OnnxPolicy.load(CHECKPOINTS).sha256


def test_the_image_copies_the_served_model_not_the_checkpoints_folder():
    dockerfile = (REPO / "Dockerfile").read_text()
    stage = final_stage(dockerfile)
    assert "COPY --from=build /opt/uav-route-model /opt/uav-route-model" in stage
    assert not any(re.match(r"(?i)^COPY\s+checkpoints\b", line) for line in stage), stage
    assert "python -m service.api.model_files checkpoints /opt/uav-route-model" in dockerfile


def docker_ignored(path: str, patterns: list[str]) -> bool:
    """Docker's rule, simplified: the last pattern matching the path or a parent decides."""
    ignored = False
    parts = path.split("/")
    candidates = ["/".join(parts[: k + 1]) for k in range(len(parts))]
    for pattern in patterns:
        negate = pattern.startswith("!")
        glob = pattern[1:] if negate else pattern
        glob = glob.rstrip("/")
        regex = fnmatch.translate(glob).replace(".*.*/", "(.*/)?")
        if any(re.match(regex, c) for c in candidates):
            ignored = not negate
    return ignored


def test_the_build_context_leaves_the_training_files_out():
    lines = (REPO / ".dockerignore").read_text().splitlines()
    patterns = [line.strip() for line in lines if line.strip() and not line.startswith("#")]
    for path in CHECKPOINTS.rglob("*"):
        if path.is_file():
            relative = str(path.relative_to(REPO))
            if path.name in TRAINING_LEFTOVERS:
                assert docker_ignored(relative, patterns), relative
    for relative in serving_files(CHECKPOINTS):
        assert not docker_ignored(f"checkpoints/{relative}", patterns), relative
    assert not docker_ignored("service/api/app.py", patterns) and docker_ignored(
        "tests/test_api.py", patterns
    )


def apt_mirror(root, suite="bookworm") -> subprocess.CompletedProcess:
    function = re.search(r"^apt_mirror\(\) \{.*?^\}", SCRIPT.read_text(), re.S | re.M).group(0)
    env = {**os.environ, "APT_ROOT": str(root)}
    return subprocess.run(
        ["bash", "-c", f'{function}\napt_mirror "$1"', "bash", suite], capture_output=True, text=True, env=env
    )


def test_the_container_check_takes_its_mirror_from_apt(tmp_path):
    assert "deb.debian.org" not in SCRIPT.read_text()  # no host of its own
    apt = tmp_path / "etc" / "apt"
    (apt / "sources.list.d").mkdir(parents=True)
    assert apt_mirror(tmp_path).returncode == 1  # none: the script stops and asks for MIRROR
    (apt / "sources.list.d" / "debian.sources").write_text(
        "Types: deb\n# a comment: http://elsewhere/\nURIs: http://mirror.example/debian-security\n"
        "Suites: bookworm-security\nComponents: main\n\n"
        "Types: deb deb-src\nURIs: http://mirror.example/debian\nSuites: bookworm bookworm-updates\n"
        "Components: main\n"
    )
    assert apt_mirror(tmp_path).stdout.strip() == "http://mirror.example/debian"
    (apt / "sources.list").write_text(
        "# deb http://old.example/debian bookworm main\n"
        "deb [signed-by=/usr/share/keyrings/k.gpg] http://one-line.example/debian bookworm main\n"
    )
    assert apt_mirror(tmp_path).stdout.strip() == "http://one-line.example/debian"  # sources.list first
    assert apt_mirror(tmp_path, "trixie").returncode == 1


def test_the_container_check_needs_an_answer_from_the_model():
    text = SCRIPT.read_text()
    assert '"examples/mission_30_xy.json"' in text
    assert 'd["fallback"] is False and body["model"]["name"] == "uav-route-attention"' in text
    assert "cold start:" in text and "IMAGE_MB" in text


def test_the_build_compiles_what_a_server_start_imports():
    """The serving user cannot write bytecode: without it every start compiles from source."""
    build_stage = (REPO / "Dockerfile").read_text().split("\nFROM ")[1]
    run = next(line for line in build_stage.split("\nRUN ") if "PYTHONDONTWRITEBYTECODE= " in line)
    assert "service.api.app" in run and "load_planner(" in run and "model_dir='/opt/uav-route-model'" in run
