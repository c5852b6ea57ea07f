"""Collecting the suite imports no heavy library: the edit loop starts in seconds.

torch, onnx, MuJoCo and the rest cost seconds each on import; a test file imports them
in the tests or fixtures that use them, never at module level (where `pytest
--collect-only`, and so every run, pays for them).
"""

import subprocess
import sys

HEAVY = [
    "torch",
    "onnx",
    "onnxruntime",
    "mujoco",
    "gymnasium",
    "pyarrow",
    "lerobot",
    "datasets",
    "nbclient",
    "ray",
    "playwright",
    "matplotlib",
    "sphinx",
]

# A fresh interpreter collects the whole suite, then prints which of HEAVY it imported.
PROGRAM = f"""
import sys
import pytest
code = pytest.main(["--collect-only", "-q", "-p", "no:cacheprovider"])
print("IMPORTED", [m for m in {HEAVY!r} if m in sys.modules])
sys.exit(int(code))
"""


def test_collecting_every_test_imports_no_heavy_library(repo_root):
    done = subprocess.run(
        [sys.executable, "-c", PROGRAM],
        cwd=repo_root,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    [line] = [line for line in done.stdout.splitlines() if line.startswith("IMPORTED")]
    assert line == "IMPORTED []", f"collection imports {line.removeprefix('IMPORTED ')}"
