"""notebooks: chapters -> notebooks/<slug>.ipynb, the chapter as a notebook for Colab (SPEC §6).

The notebook is a build artifact: regenerate it, never edit it. It is made like this:

1. the chapter's MyST prose becomes plain Markdown (tools/myst_markdown.py: results resolved,
   the page's own directives rendered the way a notebook can show them);
2. jupytext reads the result as a MyST text notebook: prose cells stay Markdown, each
   `{code-cell}` becomes a code cell with its options as cell metadata;
3. each region cell of a plain file (bc.py) becomes a code cell holding exactly the region,
   under a first-line comment with its id and fingerprint; regions of derived (exercise)
   files would redefine the chapter's code if run in order, so they become Markdown listings;
4. a setup cell goes first: it finds the repository (or, in Colab, clones the published one
   named in book/_config.yml and installs the pinned runtime packages from pyproject.toml),
   runs from its root, and sets `sys.argv` for the script's argparse.

Cell ids are fixed (cell-0, cell-1, ...) so the same chapter always gives the same bytes, and
`--check` can say exactly which notebooks are stale.
"""

import json
import re
import sys
import tomllib
import warnings
from pathlib import Path

import jupytext
import nbformat

from tools import book_config
from tools.chapter import Chapter
from tools.errors import UserError, UserErrors, read_text
from tools.fingerprint import short
from tools.myst_markdown import Context, convert
from tools.tangle import load_chapters
from tools.writer import Transaction

FOLDER = Path("notebooks")
# Packages the book and the tests need, but not a learner running the chapter's code in Colab.
BOOK_ONLY = {"jupyter-book", "jupytext", "nbformat", "nbclient", "ipykernel", "pytest", "pytest-xdist", "hypothesis"}


def region_source(region) -> str:
    """A region's code cell: a comment naming the region and its fingerprint, then the region, as on the page."""
    return f"# {region.id} · {short(region.digest)}\n{region.text.rstrip()}"


def notebook_text(root: Path, chapter: Chapter, notes: list[str] | None = None) -> str:
    """The chapter's notebook as .ipynb text; what had no notebook form is appended to NOTES."""
    settings = book_config.read(root)
    context = Context(root, chapter, list(settings["zero2robot_tiers"]), notes if notes is not None else [])
    markdown = convert("".join(chapter.lines), context)
    try:
        with warnings.catch_warnings(record=True) as caught:  # jupytext warns about odd cells: keep its words
            warnings.simplefilter("always")
            notebook = jupytext.reads(markdown, fmt="myst")
        context.notes += [f"{chapter.rel}: jupytext: {w.message}" for w in caught]
    except Exception as error:  # jupytext's own reading of user text; say what it said, no traceback
        raise UserError(chapter.rel, 1, f"jupytext cannot read this chapter as a MyST notebook: "
                        f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}")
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
            fence = "`" * max(3, 1 + max(map(len, re.findall("`+", region.text)), default=0))
            cells.append(nbformat.v4.new_markdown_cell(
                f"`{region.id}` · {short(region.digest)} · part of `{decl.path}` (an exercise file, "
                f"not run here):\n\n{fence}python\n{region.text}{fence}", metadata=dict(cell.metadata)))
        else:
            cells.append(nbformat.v4.new_code_cell(region_source(region), metadata=dict(cell.metadata)))
    notebook.cells = cells
    for index, cell in enumerate(notebook.cells):
        cell["id"] = f"cell-{index}"  # nbformat's ids are random; fixed ones keep --check meaningful
    notebook.metadata.pop("jupytext", None)  # a text-pairing hint that means nothing in an .ipynb
    notebook.metadata["zero2robot"] = {"generated_from": chapter.rel, "slug": chapter.slug}
    notebook.metadata.setdefault("kernelspec", {"name": "python3", "display_name": "Python 3", "language": "python"})
    try:
        nbformat.validate(notebook)
    except nbformat.ValidationError as error:
        raise UserError(chapter.rel, 1, f"the notebook would not be valid: {error.message}")
    return jupytext.writes(notebook, fmt="ipynb")


def setup_cells(root: Path, chapter: Chapter, published: book_config.Published) -> list:
    plain = [decl for decl in chapter.files.values() if decl.base is None]
    script = plain[0] if plain else None
    intro = (f"This notebook is generated from the chapter `{chapter.rel}` by `python -m tools notebooks`; "
             "the chapter is the source, so edits made here are not carried back. Run the setup cell first, "
             "then the cells in order.")
    if script:
        intro += (f" The code cells are the regions of `{script.name}`, exactly the code of "
                  f"`{script.path}`, each under a comment naming the region and its fingerprint.")
    lines = ["# Setup: run from the root of the zero2robot repository; in Colab, fetch it first.",
             "import os", *(["import subprocess"] if published.repo else []), "import sys", "",
             "here = os.getcwd()",
             "candidates = (here, os.path.dirname(here), os.path.join(here, \"zero2robot\"))",
             'root = next((d for d in candidates if os.path.isdir(os.path.join(d, "curriculum"))), None)']
    if published.repo:
        url = f"https://github.com/{published.repo}.git"
        packages = runtime_packages(root)
        lines += ['if root is None and "google.colab" in sys.modules:',
                  f'    subprocess.run(["git", "clone", "--depth", "1", "--branch", {_q(published.branch)}, {_q(url)}, '
                  '"zero2robot"], check=True)']
        if packages:
            lines += ["    # the pinned runtime packages of pyproject.toml (the book's own tooling left out)",
                      '    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet",',
                      *[f"                    {_q(p)}," for p in packages], "                    ], check=True)"]
        lines += ['    root = os.path.abspath("zero2robot")']
        missing = "run this notebook from a clone of the zero2robot repository, or in Colab"
    else:
        missing = ("run this notebook from a clone of the zero2robot repository (the repository is not "
                   "published yet, so Colab cannot fetch it)")
    lines += ["if root is None:", f"    raise RuntimeError({_q(missing)})", "os.chdir(root)",
              "if root not in sys.path:", "    sys.path.insert(0, root)"]
    if script:  # the code cells below are that script: let them see what it would see
        lines += [f"__file__ = os.path.join(root, {_q(script.path)})",
                  f"sys.argv = [{_q(script.name)}]  # the command line {script.name}'s argparse reads below: "
                  'add flags here, e.g. "--smoke"']
    return [nbformat.v4.new_markdown_cell(intro),
            nbformat.v4.new_code_cell("\n".join(lines), metadata={"tags": ["setup"]})]


def _q(text: str) -> str:
    """A Python string literal in double quotes (JSON's escaping is valid Python for these)."""
    return json.dumps(text, ensure_ascii=False)


def runtime_packages(root: Path) -> list[str]:
    """pyproject.toml's dependencies minus the book's tooling (BOOK_ONLY); [] without a pyproject."""
    path = root / "pyproject.toml"
    if not path.is_file():
        return []
    try:
        project = tomllib.loads(read_text(path, "pyproject.toml")).get("project", {})
    except tomllib.TOMLDecodeError as error:
        raise UserError("pyproject.toml", None, f"not valid TOML: {error}")
    return [r for r in project.get("dependencies", []) if _distribution(r) not in BOOK_ONLY]


def _distribution(requirement: str) -> str:
    """`lerobot[dataset]==0.6.1` -> `lerobot` (PEP 503 normalized, enough for the names in BOOK_ONLY)."""
    return re.split(r"[\s\[<>=!~;@]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def generated_notebooks(root: Path) -> dict[Path, str]:
    """notebooks/*.ipynb this tool made (by their metadata) -> the chapter they say they came from."""
    found = {}
    for path in sorted((root / FOLDER).glob("*.ipynb")):
        try:
            metadata = json.loads(path.read_text(encoding="utf-8")).get("metadata", {})
        except (ValueError, AttributeError):
            continue  # not ours to judge
        source = (metadata.get("zero2robot") or {}).get("generated_from") if isinstance(metadata, dict) else None
        if source:
            found[path] = source
    return found


def notebooks(root: Path, check: bool = False) -> int:
    """Write (or, with check, compare) every chapter's notebook; a generated notebook no chapter makes
    any more is an orphan: --check names it, a write removes it."""
    root = root.resolve()
    transaction, errors, notes = Transaction(root), [], []
    for chapter in load_chapters(root):
        if not (chapter.slug and chapter.regions):
            continue  # nothing to run yet
        try:
            transaction.write(FOLDER / f"{chapter.slug}.ipynb", notebook_text(root, chapter, notes))
        except UserError as error:
            errors.append(error)
    if errors:
        raise UserErrors(errors)
    for note in notes:
        print(f"note: {note}")
    changed = transaction.changes()
    orphans = [p for p in generated_notebooks(root) if p not in transaction.planned]
    if check:
        for path in changed:
            print(f"stale: {path.relative_to(root).as_posix()}", file=sys.stderr)
        for path in orphans:
            print(f"stale: {path.relative_to(root).as_posix()} (no chapter makes it any more)", file=sys.stderr)
        if changed or orphans:
            print(f"notebooks --check: {len(changed) + len(orphans)} notebook(s) stale; "
                  "fix: python -m tools notebooks", file=sys.stderr)
            return 1
        print(f"notebooks --check: {len(transaction.planned)} notebook(s) up to date")
        return 0
    for path in transaction.commit():
        print(f"wrote: {path.relative_to(root).as_posix()}")
    for path in orphans:
        path.unlink()
        print(f"removed: {path.relative_to(root).as_posix()} (no chapter makes it any more)")
    return 0
