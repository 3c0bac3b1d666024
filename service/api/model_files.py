"""The files of an exported model that serving reads, and nothing else (the image ships these).

    python -m service.api.model_files SRC DEST   # copy them from SRC (e.g. checkpoints/) to DEST

An export (`checkpoints/policy/`) also holds what training left there (policy.pt,
trainer_state.pt, train_log.csv, train_curve.png): serving never reads those. It reads
`manifest.json` and the ONNX encoder and decoder the manifest names; the loader
(`service.inference.manifest.verify_manifest`) requires those two with their sha256 and checks
any other listed file only when it is there.
The layout is kept: DEST/policy/manifest.json when SRC has a `policy/` export.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

SERVED_PARTS = ("encoder", "decoder")


def manifest_path(model_dir: Path) -> Path:
    """manifest.json of `model_dir`, or of its `policy/` export."""
    for directory in (model_dir, model_dir / "policy"):
        if (directory / "manifest.json").is_file():
            return directory / "manifest.json"
    raise FileNotFoundError(f"no manifest.json in {model_dir} (nor in {model_dir / 'policy'})")


def serving_files(model_dir: str | Path) -> list[Path]:
    """Paths relative to `model_dir` that a server loading it reads, the manifest first."""
    root = Path(model_dir)
    manifest_file = manifest_path(root)
    manifest = json.loads(manifest_file.read_text(encoding="utf-8"))
    names = [manifest[part]["file"] for part in SERVED_PARTS]
    export = manifest_file.parent.relative_to(root)
    return [export / "manifest.json", *(export / name for name in names)]


def copy_serving_files(source: str | Path, dest: str | Path) -> list[Path]:
    """Copy `serving_files(source)` into `dest` (created); returns the copied paths, relative."""
    files = serving_files(source)
    for relative in files:
        target = Path(dest) / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(Path(source) / relative, target)
    return files


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m service.api.model_files SRC DEST", file=sys.stderr)
        return 2
    for relative in copy_serving_files(*args):
        print(f"{relative}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
