"""Regenerate the smoke sweep's reference results (tests/data/smoke_reference/).

Run it only when the physics is meant to change, and say so in the commit message: the test
tests/sweep/test_smoke_reference.py requires every later run to reproduce these files bit for bit
(timing and date fields aside) on the same CPU type.

    python scripts/smoke_reference.py
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "smoke_reference"
sys.path.insert(0, str(ROOT))

from cellshrink.io.run_folder import RunFolder  # noqa: E402


def host_cpu() -> str:
    import llvmlite.binding as llvm

    return llvm.get_host_cpu_name()


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "smoke"
        done = subprocess.run([sys.executable, "-m", "cellshrink.cli", "run", str(ROOT / "configs" / "smoke.toml"),
                               "--out", str(out), "--jobs", "2"], cwd=ROOT)
        if done.returncode != 0:
            print("the smoke sweep failed; reference not written", file=sys.stderr)
            return 1
        if REFERENCE.exists():
            shutil.rmtree(REFERENCE)
        run, reference = RunFolder(out), RunFolder(REFERENCE)
        reference.states_dir.mkdir(parents=True)
        shutil.copy(run.metrics_csv, reference.metrics_csv)
        for state in (s for s in run.states() if s.folder.result.is_file()):
            copy = reference.state(state.index, state.nominal)
            copy.path.mkdir()
            shutil.copy(state.folder.result, copy.result)
        (REFERENCE / "host.json").write_text(json.dumps({"cpu": host_cpu()}, indent=2) + "\n")
    print(f"wrote {REFERENCE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
