"""Each chapter's own notebook, notebooks/<slug>.ipynb, runs top to bottom in a fresh
kernel, as papermill would run it: `--smoke` flags injected after its parameters cell.
Its output is clean (no error, no warning) and its metrics.json is byte for byte what
its script's `--smoke` writes (bc.py for chapter 1.1, chunking.py for 1.2)."""

import json
import subprocess
import sys
import time

import pytest
from helpers import REPO_ROOT

pytestmark = pytest.mark.slow  # runs the chapter's notebook under nbclient

SCRIPTS = {  # notebook slug -> the script its code cells are
    "ch1.1-bc": "curriculum/phase1_imitation/ch1.1_bc/bc.py",
    "ch1.2-chunking": "curriculum/phase1_imitation/ch1.2_chunking/chunking.py",
}
FLAGS = ["--smoke", "--no-rerun"]


def with_flags(notebook, argv: list[str]):
    """The notebook with a cell setting ARGV right after its parameters cell (what
    papermill injects)."""
    import nbformat

    at = (
        next(
            i
            for i, c in enumerate(notebook.cells)
            if "parameters" in c.metadata.get("tags", [])
        )
        + 1
    )
    notebook.cells.insert(
        at,
        nbformat.v4.new_code_cell(
            f"argv = {json.dumps(argv)}", metadata={"tags": ["injected-parameters"]}
        ),
    )
    return notebook


def output_texts(notebook) -> list[str]:
    texts = []
    for cell in notebook.cells:
        for output in cell.get("outputs", []):
            if output.output_type == "stream":
                texts.append(output.text)
            elif output.output_type == "error":
                texts.append(f"{output.ename}: {output.evalue}")
            else:
                texts += [
                    str(v)
                    for k, v in output.get("data", {}).items()
                    if k.startswith("text/")
                ]
    return texts


@pytest.fixture(scope="module", params=sorted(SCRIPTS))
def executed(request, tmp_path_factory):
    import nbformat
    from nbclient import NotebookClient

    out = tmp_path_factory.mktemp("notebook-run")
    path = REPO_ROOT / "notebooks" / f"{request.param}.ipynb"
    notebook = with_flags(
        nbformat.read(path, as_version=4), [*FLAGS, "--out", str(out)]
    )
    started = time.monotonic()
    # raises on an error
    NotebookClient(
        notebook,
        kernel_name="python3",
        timeout=600,
        resources={"metadata": {"path": str(path.parent)}},
    ).execute()
    print(f"notebook ran in {time.monotonic() - started:.1f} s")
    return notebook, out, SCRIPTS[request.param]


def test_the_chapters_notebook_runs_top_to_bottom_with_its_smoke_flags(executed):
    notebook, out, _ = executed
    assert not [
        c
        for c in notebook.cells
        for o in c.get("outputs", [])
        if o.output_type == "error"
    ]
    assert (out / "metrics.json").is_file()


def test_the_notebooks_output_holds_no_warning(executed):
    notebook, _, _ = executed
    warned = [
        text for text in output_texts(notebook) if "Warning" in text or "warn(" in text
    ]
    assert warned == [], warned


def test_the_notebooks_metrics_are_byte_for_byte_the_scripts(executed, tmp_path):
    _, out, script = executed
    done = subprocess.run(
        [sys.executable, script, *FLAGS, "--out", str(tmp_path / "script")],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert (out / "metrics.json").read_bytes() == (
        tmp_path / "script" / "metrics.json"
    ).read_bytes()
