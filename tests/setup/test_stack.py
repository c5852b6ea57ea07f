"""The pinned stack is what the venv really holds, and every piece imports."""

import importlib
import importlib.metadata
import re
import tomllib

import pytest
from helpers import REPO_ROOT

PROJECT = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]
# The extras count too: the lock pins them, so `make` installs them (cluster: ray).
PINNED = [
    re.match(r"^([A-Za-z0-9_.-]+)(?:\[[^\]]*\])?==(\S+)$", dep).groups()
    for dep in PROJECT["dependencies"]
    + sum(PROJECT.get("optional-dependencies", {}).values(), [])
    if "==" in dep
]
# distribution name -> the module it provides, where they differ
MODULE = {"rerun-sdk": "rerun", "jupyter-book": "jupyter_book", "pytest": "pytest"}


def test_the_pins_include_the_spec_stack():
    names = {name for name, _ in PINNED}
    assert {
        "lerobot",
        "torch",
        "mujoco",
        "jupyter-book",
        "onnxruntime",
        "rerun-sdk",
    } <= names


@pytest.mark.parametrize("dist,version", PINNED, ids=[name for name, _ in PINNED])
def test_pinned_package_is_installed_at_its_pin(dist, version):
    assert importlib.metadata.version(dist) == version


@pytest.mark.parametrize("dist,version", PINNED, ids=[name for name, _ in PINNED])
def test_pinned_package_imports(dist, version):
    module = importlib.import_module(MODULE.get(dist, dist.replace("-", "_")))
    reported = getattr(module, "__version__", None)
    if reported is not None and dist not in ("jupyter-book",):
        assert reported.split("+")[0] == version, f"{dist} imports as {reported}"


def test_every_lock_line_is_an_exact_pin():
    lines = [
        entry
        for entry in (REPO_ROOT / "requirements.lock").read_text().splitlines()
        if entry.strip() and not entry.startswith("#")
    ]
    loose = [entry for entry in lines if "==" not in entry]
    assert lines and not loose, f"unpinned lines in requirements.lock: {loose}"
