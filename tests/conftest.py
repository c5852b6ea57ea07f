"""Test hygiene: everything a test (or a library it calls) writes goes to a temp dir.

Set at import time, before any test module imports lerobot, torch or mujoco, because those
read HF_HOME, TMPDIR and MUJOCO_GL once, on import.
"""

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
_SESSION_TMP = Path(tempfile.mkdtemp(prefix="zero2robot-tests-"))

os.environ["TMPDIR"] = str(_SESSION_TMP)  # torchinductor and tempfile write here
os.environ["HF_HOME"] = str(_SESSION_TMP / "hf-home")  # datasets' Arrow cache
os.environ["HF_HUB_OFFLINE"] = "1"  # a local dataset must never fall back to the Hub
# `import mujoco` loads no GL library, with or without libOSMesa on the machine; a test that
# renders gets OSMesa from PushTEnv.render() (curriculum/common/envs/pusht/offscreen_gl.py).
os.environ["MUJOCO_GL"] = "disable"
tempfile.tempdir = str(_SESSION_TMP)

# Tests import project code as `curriculum...` and `tools...` from the repo root
# (pyproject's pytest `pythonpath` does the same; this keeps a bare `pytest FILE` working).
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))


MINIREPO = REPO_ROOT / "tests" / "fixtures" / "minirepo"  # a complete miniature repo: chapter, tangled files, results


@pytest.fixture(scope="session")
def minirepo() -> Path:
    """The pristine fixture repo (read it; write only to a copy: the `repo` fixture)."""
    return MINIREPO


@pytest.fixture
def repo(tmp_path) -> Path:
    """A fresh copy of the fixture repo, for a test to change."""
    shutil.copytree(MINIREPO, tmp_path / "repo")
    return tmp_path / "repo"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The checkout's root (conftest is not importable under --import-mode=importlib)."""
    return REPO_ROOT


def pytest_sessionfinish(session, exitstatus):
    shutil.rmtree(_SESSION_TMP, ignore_errors=True)
