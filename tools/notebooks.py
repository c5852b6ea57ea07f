"""notebooks: chapters -> notebooks/<slug>.ipynb, the chapter as a notebook for Colab.

The notebook is a build artifact: regenerate it, never edit it. It is made like this:

1. the chapter's MyST prose becomes plain Markdown (below in this module: results resolved,
   the page's own directives rendered the way a notebook can show them);
2. jupytext reads the result as a MyST text notebook: prose cells stay Markdown, each
   `{code-cell}` becomes a code cell with its options as cell metadata;
3. each region cell of a plain file (bc.py) becomes a code cell holding exactly the region,
   under a first-line comment with its id and fingerprint; regions of derived (exercise)
   files would redefine the chapter's code if run in order, so they become Markdown listings;
4. a parameters cell and a setup cell go first. The parameters are the script's flags and the
   repository to clone (book/_config.yml's zero2robot_published_repo, the one setting the book
   and the Colab button use too). The setup cell finds the checkout the notebook is in, or
   clones that repository; installs the runtime packages of pyproject.toml that this Python
   lacks, pinned by requirements.lock (a torch already installed, as in Colab, stays, with its
   CUDA libraries); sets MUJOCO_GL=egl on Colab's GPU runtime; runs from the checkout's root
   and sets `sys.argv` for the script's argparse.

Cell ids are fixed (cell-0, cell-1, ...) so the same chapter always gives the same bytes, and
`--check` can say exactly which notebooks are stale.
"""

import json
import re
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import nbformat

from tools import book_config, directives, provenance, results
from tools.chapter import MARKDOWN, Chapter, load_chapters, split_lines
from tools.errors import UserError, UserErrors, read_text
from tools.fingerprint import short
from tools.lean_imports import import_jupytext
from tools.writer import Transaction

jupytext = import_jupytext()  # without its Jupyter server contents managers (lean_imports says why)

FOLDER = Path("notebooks")
# Packages the book and the tests need, but not a learner running the chapter's code in Colab.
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
    """A region's code cell: a comment naming the region and its fingerprint, then the region, as on the page."""
    return f"# {region.id} · {short(region.digest)}\n{region.text.rstrip()}"


def notebook_text(
    root: Path,
    chapter: Chapter,
    notes: list[str] | None = None,
    draw: bool = True,
    stale_cache: dict | None = None,
) -> str:
    """The chapter's notebook as .ipynb text; what had no notebook form is appended to NOTES.
    draw=False: each plot image holds only its inputs' seal (compare with plots.unsealed)."""
    settings = book_config.read(root)
    context = Context(
        root, chapter, list(settings["zero2robot_tiers"]), notes if notes is not None else []
    )
    context.draw = draw
    if stale_cache is not None:
        context.stale_cache = stale_cache
    markdown = convert("".join(chapter.lines), context)
    try:
        with warnings.catch_warnings(
            record=True
        ) as caught:  # jupytext warns about odd cells: keep its words
            warnings.simplefilter("always")
            notebook = jupytext.reads(markdown, fmt="myst")
        context.notes += [f"{chapter.rel}: jupytext: {w.message}" for w in caught]
    except (
        Exception
    ) as error:  # jupytext's own reading of user text; say what it said, no traceback
        raise UserError(
            chapter.rel,
            1,
            f"jupytext cannot read this chapter as a MyST notebook: "
            f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}",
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
            fence = "`" * max(3, 1 + max(map(len, re.findall("`+", region.text)), default=0))
            cells.append(
                nbformat.v4.new_markdown_cell(
                    f"`{region.id}` · {short(region.digest)} · part of `{decl.path}` (an exercise file, "
                    f"not run here):\n\n{fence}python\n{region.text}{fence}",
                    metadata=dict(cell.metadata),
                )
            )
        else:
            cells.append(
                nbformat.v4.new_code_cell(region_source(region), metadata=dict(cell.metadata))
            )
    notebook.cells = cells
    for index, cell in enumerate(notebook.cells):
        cell["id"] = (
            f"cell-{index}"  # nbformat's ids are random; fixed ones keep --check meaningful
        )
    notebook.metadata.pop("jupytext", None)  # a text-pairing hint that means nothing in an .ipynb
    notebook.metadata["zero2robot"] = {"generated_from": chapter.rel, "slug": chapter.slug}
    notebook.metadata.setdefault(
        "kernelspec", {"name": "python3", "display_name": "Python 3", "language": "python"}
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
        f"This notebook is generated from the chapter `{chapter.rel}` by `python -m tools notebooks`; "
        "the chapter is the source, so edits made here are not carried back. "
        + (
            f"Set {script.name}'s flags in the parameters cell (`argv`), run it and the setup cell, then the "
            "cells in order."
            if script
            else "Run the setup cell first, then the cells in order."
        )
        + " The setup cell works in a bare Python too (Colab): it clones the repository, installs "
        "what is missing from its `requirements.lock` (a torch already installed stays) and picks "
        "MuJoCo's GL backend."
    )
    if script:
        intro += (
            f" The code cells are the regions of `{script.name}`, exactly the code of "
            f"`{script.path}`, each under a comment naming the region and its fingerprint."
        )
    url = book_config.repo_url(published)
    missing = (
        "run this notebook from a clone of the zero2robot repository"
        if url
        else "run this notebook from a clone of the zero2robot repository (the repository is not "
        "published yet, so there is nothing to clone)"
    )
    lines = [
        "# Setup: the zero2robot checkout this notebook is in, or a clone of repo_url; then",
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
        'root = next((d for d in candidates if os.path.isdir(os.path.join(d, "curriculum"))), None)',
        "if root is None and repo_url:",
        '    subprocess.run(["git", "clone", "--quiet", "--depth", "1", "--branch", branch,',
        '                    repo_url, "zero2robot"], check=True)',
        '    root = os.path.abspath("zero2robot")',
        "if root is None:",
        f"    raise RuntimeError({_q(missing)})",
        "",
        "",
        "def _name(requirement):  # `lerobot[dataset]==0.6.1` -> `lerobot`",
        '    return re.split(r"[\\s\\[<>=!~;@]", requirement, maxsplit=1)[0].lower().replace("_", "-")',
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
        '    with open(os.path.join(root, "requirements.lock"), encoding="utf-8") as lock:',
        '        pins = [line.strip() for line in lock if line.strip() and line[0] not in "#-"]',
        '    if _installed("torch"):  # keep the torch that is here (Colab\'s GPU build) and its libraries',
        '        torch_own = re.compile(r"^(torch|torchvision|torchaudio|triton|nvidia-.*)$")',
        "        pins = [pin for pin in pins if not torch_own.match(_name(pin))]",
        '    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as constraints:',
        '        constraints.write("\\n".join(pins) + "\\n")',
        '    print("installing from requirements.lock:", ", ".join(wanted))',
        '    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "-c", constraints.name,',
        "                    *wanted], check=True)",
        "# GL: Colab's GPU runtime renders with EGL; elsewhere PushTEnv chooses (none until a frame",
        "# is drawn, then OSMesa). A MUJOCO_GL you set yourself is kept.",
        'if "MUJOCO_GL" not in os.environ and "google.colab" in sys.modules and shutil.which("nvidia-smi"):',
        '    os.environ["MUJOCO_GL"] = "egl"',
        'print("zero2robot at", root, "· MUJOCO_GL:", os.environ.get("MUJOCO_GL", "not set (PushTEnv chooses)"))',
        "os.chdir(root)",
        "if root not in sys.path:",
        "    sys.path.insert(0, root)",
    ]
    if script:  # the code cells below are that script: let them see what it would see
        lines += [
            f"__file__ = os.path.join(root, {_q(script.path)})",
            f"sys.argv = [{_q(script.name)}, *argv]  # the command line {script.name}'s argparse reads below",
        ]
    return [
        nbformat.v4.new_markdown_cell(intro),
        *parameters_cells(script, url, published.branch),
        nbformat.v4.new_code_cell("\n".join(lines), metadata={"tags": ["setup"]}),
    ]


def parameters_cells(script, url: str | None, branch: str) -> list:
    """The notebook's parameters cell (papermill's `parameters` tag): the flags of the script's command
    line, and the repository the setup cell clones when the notebook runs outside a checkout (from
    book/_config.yml's zero2robot_published_repo). A tool that runs the notebook (papermill, or the
    tests) puts a cell after it that sets them again; the setup cell reads them."""
    lines = [
        "# Parameters: where the repository is (cloned when this notebook runs outside a checkout)",
        f"repo_url = {_q(url) if url else 'None'}  # book/_config.yml: zero2robot_published_repo",
        f"branch = {_q(branch)}",
    ]
    if script is not None:
        lines += [
            f'# the flags for {script.name}\'s command line, e.g. argv = ["--smoke"]',
            "argv = []",
        ]
    return [nbformat.v4.new_code_cell("\n".join(lines), metadata={"tags": ["parameters"]})]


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
        raise UserError("pyproject.toml", None, f"not valid TOML: {error}") from None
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
        except (
            OSError,
            ValueError,
            AttributeError,
        ):  # a folder named x.ipynb, bytes that are not JSON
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
    """(every chapter's notebook as a planned write, generated notebooks no chapter makes any more,
    notes on what had no notebook form). Writes nothing; the CLI reports, commits and removes orphans.
    draw=False plans notebooks whose plots are seals only, for plots.unsealed comparisons."""
    root = root.resolve()
    transaction, errors, notes = Transaction(root), [], []
    for chapter in load_chapters(root) if chapters is None else chapters:
        if not (chapter.slug and chapter.regions):
            continue  # nothing to run yet
        try:
            transaction.write(
                FOLDER / f"{chapter.slug}.ipynb", notebook_text(root, chapter, notes, draw)
            )
        except UserError as error:
            errors.append(error)
    if errors:
        raise UserErrors(errors)
    orphans = [p for p in generated_notebooks(root) if p not in transaction.planned]
    return transaction, orphans, notes


STALE = f" *({provenance.STALE_NOTE})*"  # how a notebook marks a stale value
MYST_ONLY_LINE = re.compile(r"^\s*(\([^()\s]+\)=|%.*)\s*$")  # `(target)=` labels and `% comments`
ADMONITIONS = {
    "note",
    "tip",
    "hint",
    "important",
    "warning",
    "caution",
    "attention",
    "danger",
    "error",
    "seealso",
    "admonition",
    "margin",
    "sidebar",
    "topic",
    "epigraph",
    "pull-quote",
}
DROPDOWNS = {"dropdown", "toggle", "details"}
LITERAL_ROLES = {"code", "file", "command", "samp", "literal", "kbd", "program", "envvar", "option"}


@dataclass
class Context:
    root: Path
    chapter: Chapter
    tiers: list[str]
    notes: list[str] = field(
        default_factory=list
    )  # what had no notebook form, for the command's output
    stale_cache: dict = field(default_factory=dict)  # {(slug, run): stale?} for results.resolve
    draw: bool = True  # False: a plot's image is its inputs' seal only (see plots.from_results)


def convert(text: str, context: Context, first_line: int = 1) -> str:
    """MyST text (whose line 1 is chapter line `first_line`) -> notebook Markdown."""
    lines = split_lines(text)
    found, verbatim = directives.blocks(text, first_line)
    replaced: dict[int, tuple[int, str]] = {  # start line -> (end line, replacement)
        block.token.map[0]: (
            block.token.map[1],
            _directive(block.name, block.argument, block.token, context, block.line),
        )
        for block in found
    }
    out, index = [], 0
    while index < len(lines):
        if index in replaced:
            end, replacement = replaced[index]
            if replacement.strip():  # its own block, with one blank line before and after
                if not _ends_blank(out):
                    out.append("\n")
                out.append(replacement.strip() + "\n\n")
            index = end
            while _ends_blank(out) and index < len(lines) and not lines[index].strip():
                index += 1  # the blank line is there already
            continue
        span = next(((start, end) for start, end in verbatim if start <= index < end), None)
        if span:
            out.extend(lines[index : span[1]])
            index = span[1]
            continue
        line = lines[index]
        if not MYST_ONLY_LINE.match(line):
            out.append(_roles(line, context, first_line + index))
        index += 1
    return "".join(out)


def _ends_blank(out: list[str]) -> bool:
    return not out or out[-1].endswith("\n\n") or not out[-1].strip()


def _roles(line: str, context: Context, number: int) -> str:
    def replace(match):
        name, text = match["name"], match["text"]
        if name == "result":
            return _value(text, context, number)
        if name == "math":
            return f"${text}$"
        if name in LITERAL_ROLES:
            return f"`{text}`"
        title = re.match(r"^(?P<title>.+?)\s*<[^<>]+>$", text)  # {ref}`the title <target>`
        return title["title"] if title else text

    return directives.ROLE.sub(replace, line)


def _value(ref_text: str, context: Context, number: int) -> str:
    try:
        value, stale = results.resolve(
            context.root, context.chapter.slug, ref_text, context.stale_cache
        )
    except results.MissingResult as error:
        raise UserError(
            context.chapter.rel, number, f"missing result {ref_text!r}: {error}"
        ) from None
    return value + (STALE if stale else "")


def _parse(name: str, argument: str, token, context: Context, number: int, strict: bool):
    return directives.read(name, argument, token.content, context.chapter.rel, number, strict)


def _directive(name: str, argument: str, token, context: Context, number: int) -> str:
    if name in directives.SPECS:
        parsed, body_line = _parse(name, argument, token, context, number, strict=True)
        options = {**parsed.options, "_arguments": parsed.arguments}  # plot: its kind
        return RENDERERS[name](options, parsed.body, context, number, body_line)
    parsed, body_line = _parse(name, argument, token, context, number, strict=False)
    body = convert("\n".join(parsed.body) + "\n", context, body_line) if parsed.body else ""
    title = " ".join(parsed.arguments).strip()
    if name in ADMONITIONS:
        heading = f"**{name.capitalize()}**" if name != "admonition" else f"**{title}**"
        if title and name != "admonition":
            heading += f" · {title}"
        return _quote(heading + "\n\n" + body)
    if name in DROPDOWNS:
        return f"<details><summary>{title or 'Details'}</summary>\n\n{body.strip()}\n\n</details>"
    if name == "math":
        return "$$\n" + "\n".join(parsed.body).strip() + "\n$$"
    context.notes.append(
        f"{context.chapter.rel}:{number}: {{{name}}} has no notebook form; the notebook says so"
    )
    return f"*(On the book's web page a `{name}` element stands here; it has no notebook form.)*"


def _quote(markdown: str) -> str:
    return "".join(f"> {line}".rstrip() + "\n" for line in markdown.strip().split("\n"))


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _results_table(options, body, context, number, body_line) -> str:
    try:
        runs, header, rows = directives.table_plan(options, body)
    except directives.DirectiveProblem as problem:
        line = number if problem.offset is None else body_line + problem.offset
        raise UserError(context.chapter.rel, line, problem.message) from None
    summary = options.get("summary")
    header = header + ([summary] if summary else [])
    table = ["| | " + " | ".join(map(_cell, header)) + " |", "|---" * (len(header) + 1) + "|"]
    for offset, label, key in rows:
        values = [_value(f"{run}/{key}", context, body_line + offset) for run in runs]
        if summary:  # mean ± sd over the table's runs
            values.append(_value(f"{'+'.join(runs)}/{key}", context, body_line + offset))
        table.append(f"| {_cell(label)} | " + " | ".join(map(_cell, values)) + " |")
    return "\n".join(table)


def _wallclock(options, body, context, number, body_line) -> str:
    run, tiers = directives.wallclock_plan(options, context.tiers)
    try:
        rows = results.read_wallclock(context.root)
    except UserError as error:
        raise UserError(context.chapter.rel, number, str(error)) from None
    entries = [
        f"- **{tier}**: {results.wallclock_entry(rows, context.chapter.slug or '', run, tier)[0]}"
        for tier in tiers
    ]
    return "Wall-clock (from `results/wallclock.csv`):\n\n" + "\n".join(entries)


def _exercise_card(options, body, context, number, body_line) -> str:
    missing = directives.exercise_missing(options)
    if missing:
        raise UserError(context.chapter.rel, number, f"exercise-card: missing {', '.join(missing)}")
    head = f"**{options['title']}** · " if options.get("title") else ""
    parts = [
        f"{head}*{options['kind']}* · {options['time']}",
        f"**Objective:** {options['objective']}",
    ]
    if body:
        parts.append(convert("\n".join(body) + "\n", context, body_line).strip())
    for label, key in (("Run", "run"), ("Check", "check")):
        parts.append(f"**{label}:**\n\n```bash\n{directives.shell_lines(options[key])}\n```")
    return _quote("\n\n".join(parts))


def _predict(options, body, context, number, body_line) -> str:
    split = directives.predict_split(body)
    choices_text = "\n".join(body[:split]) + "\n"
    items = _first_bullet_list_items(choices_text)
    if not items:
        raise UserError(
            context.chapter.rel, number, "predict: list the options as a bullet list before `+++`"
        )
    labels = directives.predict_labels(len(items))
    answer = None
    if "answer-from" in options:
        answer = _value(options["answer-from"], context, number).removesuffix(STALE)
    elif "answer" in options:
        answer = options["answer"]
    problem = directives.predict_problem(options, answer, labels)
    if problem:
        raise UserError(context.chapter.rel, number, problem)
    choice_lines = split_lines(choices_text)
    for label, item in zip(labels, items, strict=False):  # "- text" -> "- **A.** text"
        first = item.map[0]
        choice_lines[first] = re.sub(
            r"^(\s*[-*+]\s+)", rf"\g<1>**{label}.** ", choice_lines[first], count=1
        )
    choices = convert("".join(choice_lines), context, body_line).strip()
    reveal = convert("\n".join(body[split + 1 :]) + "\n", context, body_line + split + 1).strip()
    return (
        "**Predict, then commit:** pick the outcome you expect, then open the measured answer.\n\n"
        f"{choices}\n\n<details><summary>Reveal the measured answer</summary>\n\n"
        f"**Measured answer: {answer}**\n\n{reveal}\n\n</details>"
    )


def _first_bullet_list_items(text: str) -> list:
    """The item tokens of the first top-level bullet list (what the page takes as the options)."""
    tokens = MARKDOWN.parse(text)
    start = next(
        (i for i, t in enumerate(tokens) if t.type == "bullet_list_open" and t.level == 0), None
    )
    if start is None:
        return []
    end = next(
        i
        for i in range(start, len(tokens))
        if tokens[i].type == "bullet_list_close" and tokens[i].level == 0
    )
    return [t for t in tokens[start:end] if t.type == "list_item_open" and t.level == 1]


def _colophon(options, body, context, number, body_line) -> str:
    entries = "\n".join(
        f"- `{region.id}` {short(region.digest)}" for region in context.chapter.regions.values()
    )
    return (
        "**Colophon** · each code cell that starts with a region id is that region of a tangled file; "
        "these are their sha256 fingerprints, as on the page:\n\n" + entries
    )


def _claim(options, body, context, number, body_line) -> str:
    try:
        condition, _ = directives.claim_plan(options, body)
        holds, _, stale = results.claim_holds(
            context.root, context.chapter.slug, condition, context.stale_cache
        )
    except (directives.DirectiveProblem, results.MissingResult, ValueError) as error:
        raise UserError(context.chapter.rel, number, f"claim: {error}") from None
    if not holds:
        raise UserError(
            context.chapter.rel,
            number,
            f"claim does not hold over the committed results: {condition}",
        )
    sentence = convert("\n".join(body) + "\n", context, body_line).strip()
    return f"{sentence} *(✓ checked against the committed runs)*" + (STALE if stale else "")


def _plot(options, body, context, number, body_line) -> str:
    """The same SVG as the page, as an image in the Markdown cell, then its caption."""
    import base64

    from tools import plots

    try:
        plan = directives.plot_plan(options.get("_arguments", []), options)
        svg, stale = plots.from_results(
            context.root, context.chapter.slug, plan, context.stale_cache, context.draw
        )
    except (directives.DirectiveProblem, results.MissingResult) as error:
        raise UserError(context.chapter.rel, number, f"plot: {error}") from None
    data = base64.b64encode(svg.encode()).decode()
    caption = convert("\n".join(body) + "\n", context, body_line).strip()
    alt = options["alt"].replace('"', "&quot;")
    return f'<img alt="{alt}" src="data:image/svg+xml;base64,{data}"/>\n\n{caption}' + (
        STALE if stale else ""
    )


def _colab(options, body, context, number, body_line) -> str:
    return ""  # the reader is in the notebook already


RENDERERS = {
    "results-table": _results_table,
    "wallclock": _wallclock,
    "exercise-card": _exercise_card,
    "predict": _predict,
    "colophon": _colophon,
    "colab": _colab,
    "repository": _colab,  # the notebook's first cell has fetched the repository already
    "claim": _claim,
    "plot": _plot,
}
