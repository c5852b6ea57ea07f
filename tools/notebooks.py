"""notebooks: chapters -> notebooks/<slug>.ipynb, the chapter as a notebook for Colab.

The notebook is a build artifact: regenerate it, never edit it. It is made like this:

1. the chapter's MyST prose becomes plain Markdown (tools/notebook_markdown.py: results
   resolved, the page's own directives rendered the way a notebook can show them);
2. jupytext reads the result as a MyST text notebook: prose cells stay Markdown, each
   `{code-cell}` becomes a code cell with its options as cell metadata;
3. each region cell of a plain file (bc.py) becomes a code cell holding exactly the
   region, under a first-line comment with its id and fingerprint; regions of derived
   (exercise) files would redefine the chapter's code if run in order, so they become
   Markdown listings;
4. a parameters cell and a setup cell go first. The parameters are the script's flags
   and the repository to clone (book/_config.yml's zero2robot_published_repo, the one
   setting the book and the Colab button use too). The setup cell finds the checkout the
   notebook is in, or clones that repository; installs the runtime packages of
   pyproject.toml that this Python lacks, pinned by requirements.lock (a torch already
   installed, as in Colab, stays, with its CUDA libraries); sets MUJOCO_GL=egl on
   Colab's GPU runtime; runs from the checkout's root and sets `sys.argv` for the
   script's argparse.

Cell ids are fixed (cell-0, cell-1, ...) so the same chapter always gives the same
bytes, and `--check` can say exactly which notebooks are stale.
"""

import json
import re
import tomllib
import warnings
from pathlib import Path

import nbformat

from tools import book_config
from tools.chapter import Chapter, load_chapters
from tools.errors import UserError, UserErrors, read_text
from tools.fingerprint import short
from tools.lean_imports import import_jupytext
from tools.notebook_markdown import Context, convert
from tools.writer import Transaction

# without its Jupyter server contents managers (lean_imports says why)
jupytext = import_jupytext()

FOLDER = Path("notebooks")
# Packages the book and the tests need, but not a learner running the chapter's code in
# Colab.
BOOK_ONLY = {
    "jupyter-book",
    "jupytext",
    "nbformat",
    "nbclient",
    "ipykernel",
    "pytest",
    "pytest-xdist",
    "hypothesis",
    "ruff",
}


def region_source(region) -> str:
    """A region's code cell: a comment naming the region and its fingerprint, then the
    region, as on the page."""
    return f"# {region.id} · {short(region.digest)}\n{region.text.rstrip()}"


def notebook_text(
    root: Path,
    chapter: Chapter,
    notes: list[str] | None = None,
    draw: bool = True,
    stale_cache: dict | None = None,
) -> str:
    """The chapter's notebook as .ipynb text; what had no notebook form is appended to
    NOTES. draw=False: each plot image holds only its inputs' seal (compare with
    plots.unsealed).
    """
    settings = book_config.read(root)
    context = Context(
        root,
        chapter,
        list(settings["zero2robot_tiers"]),
        notes if notes is not None else [],
    )
    context.draw = draw
    if stale_cache is not None:
        context.stale_cache = stale_cache
    markdown = convert("".join(chapter.lines), context)
    try:
        # jupytext warns about odd cells: keep its words
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            notebook = jupytext.reads(markdown, fmt="myst")
        context.notes += [f"{chapter.rel}: jupytext: {w.message}" for w in caught]
    # jupytext's own reading of user text; say what it said, no traceback
    except Exception as error:
        raise UserError(
            chapter.rel,
            1,
            "jupytext cannot read this chapter as a MyST notebook:"
            f" {type(error).__name__}:"
            f" {str(error).splitlines()[0] if str(error) else ''}",
        ) from None
    derived = {name for name, decl in chapter.files.items() if decl.base is not None}
    cells = setup_cells(root, chapter, book_config.published(root))
    for cell in notebook.cells:
        region = chapter.regions.get(str(cell.metadata.get("region", "")))
        if cell.cell_type != "code" or region is None:
            cells.append(cell)
            continue
        if region.lead:
            cells.append(nbformat.v4.new_markdown_cell(f"*{region.lead}*"))
        if region.file in derived:
            decl = chapter.files[region.file]
            fence = "`" * max(
                3, 1 + max(map(len, re.findall("`+", region.text)), default=0)
            )
            cells.append(
                nbformat.v4.new_markdown_cell(
                    f"`{region.id}` · {short(region.digest)} · part of"
                    f" {f'`{decl.path}`' if decl.path else decl.name} (an exercise"
                    f" file, not run here):\n\n{fence}python\n{region.text}{fence}",
                    metadata=dict(cell.metadata),
                )
            )
        else:
            cells.append(
                nbformat.v4.new_code_cell(
                    region_source(region), metadata=dict(cell.metadata)
                )
            )
    notebook.cells = cells
    for index, cell in enumerate(notebook.cells):
        # nbformat's ids are random; fixed ones keep --check meaningful
        cell["id"] = f"cell-{index}"
    # a text-pairing hint that means nothing in an .ipynb
    notebook.metadata.pop("jupytext", None)
    notebook.metadata["zero2robot"] = {
        "generated_from": chapter.rel,
        "slug": chapter.slug,
    }
    notebook.metadata.setdefault(
        "kernelspec",
        {"name": "python3", "display_name": "Python 3", "language": "python"},
    )
    try:
        nbformat.validate(notebook)
    except nbformat.ValidationError as error:
        raise UserError(
            chapter.rel, 1, f"the notebook would not be valid: {error.message}"
        ) from None
    return jupytext.writes(notebook, fmt="ipynb")


def setup_cells(root: Path, chapter: Chapter, published: book_config.Published) -> list:
    plain = [decl for decl in chapter.files.values() if decl.base is None]
    script = plain[0] if plain else None
    intro = (
        f"This notebook is generated from the chapter `{chapter.rel}` by `python -m tools notebooks`; the chapter is the source, so edits made here are not carried back. "
        + (
            f"Set {script.name}'s flags in the parameters cell (`argv`), run it and the"
            " setup cell, then the cells in order."
            if script
            else "Run the setup cell first, then the cells in order."
        )
        + (
            " The setup cell works in a bare Python too (Colab): it clones the repository,"
            " installs what is missing from its `requirements.lock` (a torch already"
            " installed stays) and picks MuJoCo's GL backend."
        )
    )
    if script:
        intro += (
            f" The code cells are the regions of `{script.name}`, exactly the code of"
            f" `{script.path}`, each under a comment naming the region and its"
            " fingerprint."
        )
    url = book_config.repo_url(published)
    missing = (
        "run this notebook from a clone of the zero2robot repository"
        if url
        else (
            "run this notebook from a clone of the zero2robot repository (the"
            " repository is not published yet, so there is nothing to clone)"
        )
    )
    lines = [
        (
            "# Setup: the zero2robot checkout this notebook is in, or a clone of"
            " repo_url; then"
        ),
        "# what this Python lacks from the lock, and MuJoCo's GL backend.",
        "import importlib.metadata",
        "import os",
        "import re",
        "import shutil",
        "import subprocess",
        "import sys",
        "import tempfile",
        "",
        "here = os.getcwd()",
        'candidates = (here, os.path.dirname(here), os.path.join(here, "zero2robot"))',
        (
            "root = next((d for d in candidates if os.path.isdir(os.path.join(d,"
            ' "curriculum"))), None)'
        ),
        "if root is None and repo_url:",
        (
            '    subprocess.run(["git", "clone", "--quiet", "--depth", "1", "--branch",'
            " branch,"
        ),
        '                    repo_url, "zero2robot"], check=True)',
        '    root = os.path.abspath("zero2robot")',
        "if root is None:",
        f"    raise RuntimeError({_q(missing)})",
        "",
        "",
        "def _name(requirement):  # `lerobot[dataset]==0.6.1` -> `lerobot`",
        (
            '    return re.split(r"[\\s\\[<>=!~;@]", requirement,'
            ' maxsplit=1)[0].lower().replace("_", "-")'
        ),
        "",
        "",
        "def _installed(name):",
        "    try:",
        "        return bool(importlib.metadata.version(name))",
        "    except importlib.metadata.PackageNotFoundError:",
        "        return False",
        "",
        "",
        "# pyproject.toml's dependencies, the book's own tooling left out",
        f"runtime = {json.dumps(runtime_packages(root))}",
        "wanted = [r for r in runtime if not _installed(_name(r))]",
        "if wanted:",
        (
            '    with open(os.path.join(root, "requirements.lock"), encoding="utf-8")'
            " as lock:"
        ),
        (
            "        pins = [line.strip() for line in lock if line.strip() and line[0]"
            ' not in "#-"]'
        ),
        (
            '    if _installed("torch"):  # keep the torch that is here (Colab\'s GPU'
            " build) and its libraries"
        ),
        (
            "        torch_own ="
            ' re.compile(r"^(torch|torchvision|torchaudio|triton|nvidia-.*)$")'
        ),
        "        pins = [pin for pin in pins if not torch_own.match(_name(pin))]",
        (
            '    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as'
            " constraints:"
        ),
        '        constraints.write("\\n".join(pins) + "\\n")',
        '    print("installing from requirements.lock:", ", ".join(wanted))',
        (
            '    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet",'
            ' "-c", constraints.name,'
        ),
        "                    *wanted], check=True)",
        (
            "# GL: Colab's GPU runtime renders with EGL; elsewhere PushTEnv chooses"
            " (none until a frame"
        ),
        "# is drawn, then OSMesa). A MUJOCO_GL you set yourself is kept.",
        (
            'if "MUJOCO_GL" not in os.environ and "google.colab" in sys.modules and'
            ' shutil.which("nvidia-smi"):'
        ),
        '    os.environ["MUJOCO_GL"] = "egl"',
        (
            'print("zero2robot at", root, "· MUJOCO_GL:", os.environ.get("MUJOCO_GL",'
            ' "not set (PushTEnv chooses)"))'
        ),
        "os.chdir(root)",
        "if root not in sys.path:",
        "    sys.path.insert(0, root)",
    ]
    if script:  # the code cells below are that script: let them see what it would see
        lines += [
            f"__file__ = os.path.join(root, {_q(script.path)})",
            (
                f"sys.argv = [{_q(script.name)}, *argv]  # the command line"
                f" {script.name}'s argparse reads below"
            ),
        ]
    return [
        nbformat.v4.new_markdown_cell(intro),
        *parameters_cells(script, url, published.branch),
        nbformat.v4.new_code_cell("\n".join(lines), metadata={"tags": ["setup"]}),
    ]


def parameters_cells(script, url: str | None, branch: str) -> list:
    """The notebook's parameters cell (papermill's `parameters` tag): the flags of the
    script's command line, and the repository the setup cell clones when the notebook
    runs outside a checkout (from book/_config.yml's zero2robot_published_repo). A tool
    that runs the notebook (papermill, or the tests) puts a cell after it that sets them
    again; the setup cell reads them."""
    lines = [
        (
            "# Parameters: where the repository is (cloned when this notebook runs"
            " outside a checkout)"
        ),
        (
            f"repo_url = {_q(url) if url else 'None'}  # book/_config.yml:"
            " zero2robot_published_repo"
        ),
        f"branch = {_q(branch)}",
    ]
    if script is not None:
        lines += [
            f'# the flags for {script.name}\'s command line, e.g. argv = ["--smoke"]',
            "argv = []",
        ]
    return [
        nbformat.v4.new_code_cell("\n".join(lines), metadata={"tags": ["parameters"]})
    ]


def _q(text: str) -> str:
    """A Python string literal in double quotes (JSON's escaping is valid Python for
    these)."""
    return json.dumps(text, ensure_ascii=False)


def runtime_packages(root: Path) -> list[str]:
    """pyproject.toml's dependencies minus the book's tooling (BOOK_ONLY); [] without a
    pyproject."""
    path = root / "pyproject.toml"
    if not path.is_file():
        return []
    try:
        project = tomllib.loads(read_text(path, "pyproject.toml")).get("project", {})
    except tomllib.TOMLDecodeError as error:
        raise UserError("pyproject.toml", None, f"not valid TOML: {error}") from None
    return [
        r for r in project.get("dependencies", []) if _distribution(r) not in BOOK_ONLY
    ]


def _distribution(requirement: str) -> str:
    """`lerobot[dataset]==0.6.1` -> `lerobot` (PEP 503 normalized, enough for the names
    in BOOK_ONLY)."""
    return (
        re.split(r"[\s\[<>=!~;@]", requirement, maxsplit=1)[0].lower().replace("_", "-")
    )


def generated_notebooks(root: Path) -> dict[Path, str]:
    """notebooks/*.ipynb this tool made (by their metadata) -> the chapter they say they
    came from."""
    found = {}
    for path in sorted((root / FOLDER).glob("*.ipynb")):
        try:
            metadata = json.loads(path.read_text(encoding="utf-8")).get("metadata", {})
        # a folder named x.ipynb, bytes that are not JSON
        except (
            OSError,
            ValueError,
            AttributeError,
        ):
            continue  # not ours to judge
        source = (
            (metadata.get("zero2robot") or {}).get("generated_from")
            if isinstance(metadata, dict)
            else None
        )
        if source:
            found[path] = source
    return found


def plan(
    root: Path,
    draw: bool = True,
    stale_cache: dict | None = None,
    chapters: list[Chapter] | None = None,
) -> tuple[Transaction, list[Path], list[str]]:
    """(every chapter's notebook as a planned write, generated notebooks no chapter
    makes any more, notes on what had no notebook form). Writes nothing; the CLI
    reports, commits and removes orphans. draw=False plans notebooks whose plots are
    seals only, for plots.unsealed comparisons.
    """
    root = root.resolve()
    transaction, errors, notes = Transaction(root), [], []
    for chapter in load_chapters(root) if chapters is None else chapters:
        if not (chapter.slug and chapter.regions):
            continue  # nothing to run yet
        try:
            transaction.write(
                FOLDER / f"{chapter.slug}.ipynb",
                notebook_text(root, chapter, notes, draw, stale_cache),
            )
        except UserError as error:
            errors.append(error)
    if errors:
        raise UserErrors(errors)
    orphans = [p for p in generated_notebooks(root) if p not in transaction.planned]
    return transaction, orphans, notes
