"""notebooks: the chapter as a Colab notebook: exactly the chapter's code, readable
prose, results resolved, fixed bytes so `--check` can name each stale notebook, and it
runs."""

import json
import shutil
from pathlib import Path

from helpers import REPO_ROOT

from tools.chapter import parse_chapter
from tools.cli import main
from tools.fingerprint import fingerprint, short
from tools.notebooks import runtime_packages

NOTEBOOK = Path("notebooks") / "ch0-demo.ipynb"


def generated(repo: Path):
    import nbformat

    assert main(["--root", str(repo), "notebooks"]) == 0
    return nbformat.read(repo / NOTEBOOK, as_version=4)


def markdown(notebook) -> str:
    return "\n\n".join(c.source for c in notebook.cells if c.cell_type == "markdown")


def region_cells(notebook):
    return [
        c for c in notebook.cells if c.cell_type == "code" and "region" in c.metadata
    ]


def test_the_committed_fixture_notebook_is_up_to_date(capsys, minirepo):
    assert main(["--root", str(minirepo), "notebooks", "--check"]) == 0, (
        capsys.readouterr().err
    )


def test_region_cells_are_code_cells_of_exactly_the_plain_files_regions(repo):
    chapter = parse_chapter(repo / "chapters" / "demo.md", repo)
    cells = region_cells(generated(repo))
    assert [c.metadata["region"] for c in cells] == [
        r.id for r in chapter.file_plan("hello.py")
    ]
    for cell, region in zip(cells, chapter.file_plan("hello.py"), strict=False):
        header, code = cell.source.split("\n", 1)
        # the region id is visible in the cell
        assert header == f"# {region.id} · {short(region.digest)}"
        assert fingerprint(code) == region.digest


def test_exercise_regions_are_markdown_listings_not_code_that_would_redefine_the_chapter(
    repo,
):
    notebook = generated(repo)
    listing = next(
        c for c in notebook.cells if c.metadata.get("region") == "ex1.py#model"
    )
    assert listing.cell_type == "markdown" and "return 3 * x" in listing.source
    assert (
        "`ex1.py#model`" in listing.source and "ex1_replace_model.py" in listing.source
    )


def test_the_lead_sentence_is_prose_above_its_region(repo):
    cells = generated(repo).cells
    index = next(
        i for i, c in enumerate(cells) if c.metadata.get("region") == "hello.py#setup"
    )
    assert cells[index - 1].cell_type == "markdown"
    assert (
        cells[index - 1].source
        == "*One thing to look for: the seed flag flows everywhere.*"
    )


def test_page_directives_become_readable_markdown_with_the_results_resolved(repo):
    text = markdown(generated(repo))
    # no directive or role survives (the listing's f-string aside)
    assert "{" not in text.replace("{value:.3f}", "")
    assert "success rate of 60% over\n5 episodes" in text  # {result} roles
    assert "| success rate | 60% |\n| final loss | 0.0123 |" in text  # results-table
    # wallclock
    assert (
        "- **cpu-laptop**: ~3 s (measured on fixture runner (2-core x86_64))\n-"
        " **t4**: not yet measured — pending" in text
    )
    assert "> **Objective:** notice that the model was changed" in text  # exercise-card
    assert "> pytest curriculum/demo/exercises/checks.py -k ex1" in text
    # an admonition, roles inside
    assert "> A note holds MyST too: $y = 2x$ over 5 episodes." in text
    assert "- `hello.py#model` sha256:" in text  # colophon


def test_predict_keeps_the_answer_behind_a_details_after_the_options(repo):
    text = markdown(generated(repo))
    options, reveal = (
        text.index("- **A.** The model triples its input."),
        text.index("<details>"),
    )
    assert (
        options < reveal
        and "- **B.** The model doubles its input." in text[options:reveal]
    )
    assert (
        "**Measured answer: B**\n\nThe measured run reports 60%.\n\n</details>"
        in text[reveal:]
    )


def test_a_stale_result_is_marked_in_the_notebook(repo):
    hello = repo / "curriculum" / "demo" / "hello.py"
    # logic changed since the run
    hello.write_text(hello.read_text().replace("return 2 * x if", "return 5 * x if"))
    assert "60% *(stale: the code changed since this run)*" in markdown(generated(repo))


def test_the_notebook_runs_top_to_bottom_in_a_fresh_kernel(repo):
    from nbclient import NotebookClient

    notebook = generated(repo)
    # as Jupyter opens it
    NotebookClient(
        notebook,
        kernel_name="python3",
        timeout=60,
        resources={"metadata": {"path": str(repo / "notebooks")}},
    ).execute()
    main_cell = next(
        c for c in notebook.cells if c.metadata.get("region") == "hello.py#main"
    )
    assert [o.get("text") for o in main_cell.outputs] == ["model(0) = 0\n"]


def test_the_same_chapter_gives_the_same_bytes(repo):
    generated(repo)
    first = (repo / NOTEBOOK).read_bytes()
    (repo / NOTEBOOK).unlink()
    generated(repo)
    assert (repo / NOTEBOOK).read_bytes() == first


def test_check_names_a_notebook_whose_chapter_changed_and_writes_nothing(repo, capsys):
    chapter = repo / "chapters" / "demo.md"
    chapter.write_text(
        chapter.read_text().replace("return 2 * x if", "return 9 * x if")
    )
    before = (repo / NOTEBOOK).read_bytes()
    assert main(["--root", str(repo), "notebooks", "--check"]) == 1
    assert "stale: notebooks/ch0-demo.ipynb" in capsys.readouterr().err
    assert (repo / NOTEBOOK).read_bytes() == before


def test_check_names_a_notebook_whose_results_changed(repo, capsys):
    metrics = repo / "results" / "ch0-demo" / "default" / "metrics.json"
    metrics.write_text(
        metrics.read_text().replace('"success_rate": 0.6', '"success_rate": 0.8')
    )
    assert main(["--root", str(repo), "notebooks", "--check"]) == 1
    assert "stale: notebooks/ch0-demo.ipynb" in capsys.readouterr().err


def test_a_generated_notebook_no_chapter_makes_is_named_by_check_and_removed_by_a_write(
    repo, capsys
):
    orphan = repo / "notebooks" / "ch9-gone.ipynb"
    shutil.copy(repo / NOTEBOOK, orphan)
    assert main(["--root", str(repo), "notebooks", "--check"]) == 1
    assert (
        "stale: notebooks/ch9-gone.ipynb (no chapter makes it any more)"
        in capsys.readouterr().err
    )
    assert main(["--root", str(repo), "notebooks"]) == 0
    assert not orphan.exists() and (repo / NOTEBOOK).exists()


def test_a_notebook_this_tool_did_not_make_is_left_alone(repo):
    import nbformat

    mine = repo / "notebooks" / "scratch.ipynb"
    nbformat.write(nbformat.v4.new_notebook(), mine)
    assert main(["--root", str(repo), "notebooks"]) == 0
    assert main(["--root", str(repo), "notebooks", "--check"]) == 0 and mine.exists()


def test_a_missing_result_is_a_chapter_line_error_and_nothing_is_written(repo, capsys):
    chapter = repo / "chapters" / "demo.md"
    text = chapter.read_text().replace(
        "final loss = final_loss:.4f", "final loss = final_lost:.4f"
    )
    chapter.write_text(text)
    before = (repo / NOTEBOOK).read_bytes()
    assert main(["--root", str(repo), "notebooks"]) == 1
    err = capsys.readouterr().err
    line = text.splitlines().index("final loss = final_lost:.4f") + 1
    assert err.startswith(
        f"error: chapters/demo.md:{line}: missing result 'default/final_lost:.4f'"
    )
    assert "Traceback" not in err and (repo / NOTEBOOK).read_bytes() == before


def test_a_misused_page_directive_is_a_chapter_line_error(repo, capsys):
    chapter = repo / "chapters" / "demo.md"
    text = chapter.read_text().replace(":answer-from: default/best_option\n", "")
    chapter.write_text(text)
    assert main(["--root", str(repo), "notebooks"]) == 1
    line = text.splitlines().index("::::{predict}") + 1
    assert (
        capsys.readouterr().err
        == f"error: chapters/demo.md:{line}: predict: give `:answer:` or `:answer-from:"
        " RUN/KEY`\n"
    )


def tagged(notebook, tag: str):
    """The one cell with TAG."""
    (cell,) = [c for c in notebook.cells if tag in c.metadata.get("tags", [])]
    return cell


def test_a_parameters_cell_before_the_setup_cell_holds_the_scripts_flags(repo):
    notebook = generated(repo)
    parameters, setup = tagged(notebook, "parameters"), tagged(notebook, "setup")
    assert notebook.cells.index(parameters) + 1 == notebook.cells.index(setup)
    assert parameters.source.splitlines()[-1] == "argv = []"


def test_flags_injected_after_the_parameters_cell_reach_the_scripts_argparse(repo):
    import nbformat
    from nbclient import NotebookClient

    notebook = generated(repo)
    at = notebook.cells.index(tagged(notebook, "parameters")) + 1
    notebook.cells.insert(
        at,
        nbformat.v4.new_code_cell(
            'argv = ["--seed", "7"]', metadata={"tags": ["injected-parameters"]}
        ),
    )
    NotebookClient(
        notebook,
        kernel_name="python3",
        timeout=60,
        resources={"metadata": {"path": str(repo / "notebooks")}},
    ).execute()
    main_cell = next(
        c for c in notebook.cells if c.metadata.get("region") == "hello.py#main"
    )
    assert [o.get("text") for o in main_cell.outputs] == ["model(7) = 14\n"]


def test_unpublished_the_setup_cell_explains_that_there_is_nothing_to_clone(repo):
    notebook = generated(repo)
    setup = tagged(notebook, "setup")
    assert "repo_url = None" in tagged(notebook, "parameters").source
    assert (
        setup.metadata["tags"] == ["setup"]
        and "if root is None and repo_url:" in setup.source
    )
    assert (
        "not published yet" in setup.source
        and 'sys.argv = ["hello.py", *argv]' in setup.source
    )


def test_published_the_parameters_name_the_repo_and_branch_the_setup_cell_clones(repo):
    (repo / "book").mkdir(exist_ok=True)
    (repo / "book" / "_config.yml").write_text(
        "sphinx:\n  config:\n    zero2robot_published_repo: octo/zero2robot\n   "
        " zero2robot_published_branch: v1\n"
    )
    (repo / "pyproject.toml").write_text(
        '[project]\nname = "x"\ndependencies = ["mujoco==3.14.0", "pytest==9.2.0"]\n'
    )
    notebook = generated(repo)
    setup, parameters = (
        tagged(notebook, "setup").source,
        tagged(notebook, "parameters").source,
    )
    compile(setup, "setup cell", "exec")
    assert 'repo_url = "https://github.com/octo/zero2robot.git"' in parameters
    assert 'branch = "v1"' in parameters
    assert '"--branch", branch,' in setup and "repo_url" in setup
    # the runtime pins, not the test tooling
    assert 'runtime = ["mujoco==3.14.0"]' in setup and "pytest" not in setup


def test_a_bad_published_repo_setting_names_the_config_line(repo, capsys):
    (repo / "book").mkdir(exist_ok=True)
    (repo / "book" / "_config.yml").write_text(
        "sphinx:\n  config:\n    zero2robot_published_repo: not a repo\n"
    )
    assert main(["--root", str(repo), "notebooks"]) == 1
    assert capsys.readouterr().err.startswith(
        "error: book/_config.yml:3: zero2robot_published_repo must be OWNER/NAME"
    )


def test_runtime_packages_are_the_pyproject_pins_without_the_book_tooling():
    packages = runtime_packages(REPO_ROOT)
    assert "mujoco==3.14.0" in packages and any(
        p.startswith("lerobot[dataset]") for p in packages
    )
    assert not any(
        p.split("=")[0] in ("jupyter-book", "pytest", "ipykernel") for p in packages
    )


def test_the_notebook_records_which_chapter_made_it(repo):
    metadata = json.loads((repo / NOTEBOOK).read_text())["metadata"]
    assert metadata["zero2robot"] == {
        "generated_from": "chapters/demo.md",
        "slug": "ch0-demo",
    }
    assert "jupytext" not in metadata and metadata["kernelspec"]["name"] == "python3"


def test_planning_the_notebooks_shares_the_checks_cache(monkeypatch):
    """tools check hands its cache to notebooks.plan, so each claim and each run's
    staleness is judged once for the page, the notebook and the claim check (the
    notebooks judged every claim again)."""
    from tools import notebooks

    seen = []

    def fake(root, chapter, notes=None, draw=True, stale_cache=None):
        seen.append(stale_cache)
        return "{}"

    monkeypatch.setattr(notebooks, "notebook_text", fake)
    cache = {}
    notebooks.plan(REPO_ROOT, False, cache)
    assert seen and all(passed is cache for passed in seen)
