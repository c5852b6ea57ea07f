"""The chapter's notebook bootstraps a bare Python, as Colab gives it: a fresh venv
holding only the notebook runner (nbclient, ipykernel), a working folder with no
checkout in it, and `repo_url` pointing at a local clone of this repository. The setup
cell must clone it, install what the venv lacks from requirements.lock, and then the
notebook's smoke run must write the metrics.json `bc.py --smoke` writes, byte for byte.

Slow: the fresh venv installs the whole runtime stack (torch, lerobot, mujoco, ...) from
pip's local cache. Measured on the 2-core development machine, busy with other work: 7
min to install and run the notebook, 11 min for the whole module (the fresh venv is 6
GB). The figure is printed. Nothing is downloaded when the cache holds the lock's
wheels.
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import REPO_ROOT

from tools import book_config
from tools.chapter import load_chapters
from tools.notebooks import notebook_text

pytestmark = pytest.mark.slow  # builds a fresh venv and runs the notebook in it

SCRIPT = "curriculum/phase1_imitation/ch1.1_bc/bc.py"
FLAGS = ["--smoke", "--no-rerun"]
RUNNER = """
import sys, nbformat
from nbclient import NotebookClient
notebook = nbformat.read(sys.argv[1], as_version=4)
NotebookClient(notebook, kernel_name="python3", timeout=1800,
               resources={"metadata": {"path": sys.argv[2]}}).execute()
nbformat.write(notebook, sys.argv[1])
"""


def lock_pin(name: str) -> str:
    lines = (REPO_ROOT / "requirements.lock").read_text().splitlines()
    return next(line for line in lines if line.lower().startswith(name + "=="))


def injected(notebook, **values):
    """NOTEBOOK with a cell setting VALUES after its parameters cell, as papermill
    injects it."""
    import nbformat

    at = next(
        i
        for i, c in enumerate(notebook.cells)
        if "parameters" in c.metadata.get("tags", [])
    )
    source = "\n".join(f"{key} = {json.dumps(value)}" for key, value in values.items())
    notebook.cells.insert(at + 1, nbformat.v4.new_code_cell(source))
    return notebook


def run(argv, **kwargs) -> subprocess.CompletedProcess:
    done = subprocess.run(argv, capture_output=True, text=True, **kwargs)
    assert done.returncode == 0, f"{argv[:4]}: {(done.stderr or done.stdout)[-3000:]}"
    return done


@pytest.fixture(scope="module")
def bootstrapped(tmp_path_factory):
    import nbformat

    tmp = tmp_path_factory.mktemp("bootstrap")
    # "the published repository": a local clone of this checkout
    origin = tmp / "origin.git"
    run(["git", "clone", "--quiet", "--bare", str(REPO_ROOT), str(origin)])
    branch = (
        run(["git", "branch", "--show-current"], cwd=REPO_ROOT).stdout.strip() or "main"
    )
    venv = tmp / "venv"
    run([sys.executable, "-m", "venv", str(venv)])
    python = venv / "bin" / "python"
    pins = [lock_pin(name) for name in ("nbclient", "ipykernel", "nbformat")]
    run([str(python), "-m", "pip", "install", "--quiet", *pins], timeout=900)
    chapter = next(c for c in load_chapters(REPO_ROOT) if c.slug == "ch1.1-bc")
    # any published repo
    published = book_config.Published("octo-org/zero2robot", branch)
    notebook = nbformat.reads(notebook_text_published(chapter, published), as_version=4)
    out = tmp / "notebook-out"
    work = tmp / "colab"  # the notebook's working folder: no checkout in it
    work.mkdir()
    notebook = injected(
        notebook,
        repo_url=origin.as_uri(),
        branch=branch,
        argv=[*FLAGS, "--out", str(out)],
    )
    path = tmp / "ch1.1-bc.ipynb"
    nbformat.write(notebook, path)
    (tmp / "runner.py").write_text(RUNNER)
    env = {
        **os.environ,
        "JUPYTER_DATA_DIR": str(tmp / "jupyter"),
        "VIRTUAL_ENV": str(venv),
    }
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
    started = time.monotonic()
    run(
        [str(python), str(tmp / "runner.py"), str(path), str(work)],
        env=env,
        timeout=3600,
    )
    minutes = (time.monotonic() - started) / 60
    print(f"the notebook bootstrapped a bare venv and ran in {minutes:.1f} min")
    return nbformat.read(path, as_version=4), out, work, venv


def notebook_text_published(chapter, published) -> str:
    """The chapter's notebook as generated with zero2robot_published_repo set."""
    original = book_config.published
    book_config.published = lambda root: published
    try:
        return notebook_text(REPO_ROOT, chapter)
    finally:
        book_config.published = original


def test_the_setup_cell_clones_the_repository_into_a_bare_folder(bootstrapped):
    _, _, work, _ = bootstrapped
    assert (work / "zero2robot" / SCRIPT).is_file()


def test_the_setup_cell_installs_the_runtime_stack_from_the_lock(bootstrapped):
    _, _, _, venv = bootstrapped
    done = run([str(venv / "bin" / "python"), "-m", "pip", "freeze"])
    installed = set(done.stdout.splitlines())
    for name in ("torch", "mujoco", "lerobot", "onnxruntime"):
        assert lock_pin(name) in installed, name
    assert not [line for line in installed if line.lower().startswith("jupyter-book")]


def test_the_bootstrapped_notebooks_metrics_are_bc_py_smokes(bootstrapped, tmp_path):
    _, out, _, _ = bootstrapped
    run(
        [sys.executable, SCRIPT, *FLAGS, "--out", str(tmp_path / "script")],
        cwd=REPO_ROOT,
        timeout=900,
    )
    assert (out / "metrics.json").read_bytes() == (
        tmp_path / "script" / "metrics.json"
    ).read_bytes()


def test_the_notebook_says_where_it_runs_and_which_gl(bootstrapped):
    notebook, _, _, _ = bootstrapped
    setup = next(c for c in notebook.cells if "setup" in c.metadata.get("tags", []))
    text = "".join(o.get("text", "") for o in setup.outputs)
    assert "installing from requirements.lock:" in text and "MUJOCO_GL:" in text
