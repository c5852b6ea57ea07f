"""The drift checker: chapters, tangled files, built pages and results must agree.

Each failure is one line naming the file, the region or key, both hashes and the fix.
Regenerates in memory and compares; never trusts a cache, never writes.
"""

import os
from pathlib import Path

from tools import consistency, directives, provenance, results, writer
from tools.built_page import check_page, page_path, read_page  # noqa: F401 (re-export)
from tools.chapter import (
    Chapter,
    load_book_pages,
    load_chapters,
    run_script,
    run_uses,
)
from tools.errors import UserError, UserErrors
from tools.tangle import HEADER_PREFIX, check_tangled

LINKED = "{rel}: a link; results are plain folders and files inside the repo"


def check(root: Path, html_dir: Path | None = None) -> tuple[list[str], list[str]]:
    """(failures, notes). The tree agrees when failures is empty.

    A root that is not a repo of chapters is an error (UserError), never "agree": with
    nothing to check, agreement would mean nothing.
    """
    root = root.resolve()
    if not root.is_dir():
        raise UserError(
            root, None, "no such folder (give --root the repository's root)"
        )
    failures, notes = [], []
    try:
        chapters = load_chapters(root)
    except UserErrors as errors:
        return [str(e) for e in errors.errors], notes
    if not chapters:
        raise UserError(
            root / "chapters",
            None,
            "no chapters here (chapters/**/*.md), so there is nothing to check",
        )
    try:
        pages = load_book_pages(root)
    except UserErrors as errors:
        failures += [str(e) for e in errors.errors]
        pages = []
    declared = {(c.slug, run) for c in chapters if c.slug for run in c.runs}
    # {(slug, run): stale?} and each claim judged, once for every check below
    stale_cache = {}
    for chapter in chapters:
        failures += check_tangled(root, chapter)
        if html_dir is not None:
            failures += check_page(root, chapter, html_dir, stale_cache)
        stale, chapter_notes = check_results(root, chapter, stale_cache)
        failures += stale
        notes += chapter_notes
    # what every page says (a book page's references name their chapter's slug)
    for chapter in chapters + pages:
        failures += check_references(root, chapter, stale_cache)
        failures += check_claims(root, chapter, stale_cache)
        refused, chapter_notes = check_comparisons(root, chapter, chapters)
        failures += refused
        notes += chapter_notes
        failures += check_plots(root, chapter, stale_cache)
        failures += check_wallclock_runs(chapter, declared)
    if html_dir is not None:
        from tools import site_files

        failures += site_files.check_static(root, html_dir)
        failures += site_files.check_copies(root, html_dir)
    from tools import chapter_refs

    failures += chapter_refs.problems(root, chapters)
    failures += check_orphans(root, chapters)
    failures += check_notebooks(root, stale_cache, chapters)
    if html_dir is None:
        notes.append(
            "rendered pages not checked (give --html _build/html after `make book`)"
        )
    failures += check_wallclock(root, chapters, notes)
    return failures, notes


def check_wallclock(
    root: Path, chapters: list[Chapter], notes: list[str] | None = None
) -> list[str]:
    """results/wallclock.csv reads (a plain file, valid rows), every row names a
    declared run, and a measured row agrees with the provenance of the run it timed
    (NOTES names the rows an earlier run measured, which no record binds)."""
    try:
        rows = results.read_wallclock(root)
    except UserError as error:
        return [str(error)]
    declared = {(c.slug, run) for c in chapters if c.slug for run in c.runs}
    failures, earlier = [], []
    for line, row in enumerate(rows, start=2):
        where = f"results/wallclock.csv:{line}"
        name = f"{row['chapter']}/{row['run']}"
        if (row["chapter"], row["run"]) not in declared:
            failures.append(
                f"{where}: {name} is not a run any chapter declares"
                " (zero2robot.runs); fix: remove the row, or declare the run"
            )
            continue
        if row["status"] != "measured":
            continue
        folder = provenance.run_folder(row["chapter"], row["run"])
        try:
            record = provenance.read_provenance(root / folder, folder)
        except UserError:
            continue  # check_results reports it
        problem = consistency.wallclock_problem(row, record)
        if problem:
            failures.append(
                f"{where}: {name} {row['tier']} {problem}; fix: `python -m tools"
                f" results --chapter {row['chapter']} --run {row['run']} --tier"
                f" {row['tier']}`"
            )
        elif not consistency.wallclock_measured_by(row, record):
            earlier.append(f"{line} ({name} {row['tier']})")
    if earlier and notes is not None:
        notes.append(
            "results/wallclock.csv: rows measured by an earlier run than the committed"
            " one, so no provenance binds their minutes: line " + ", ".join(earlier)
        )
    return failures


def check_wallclock_runs(chapter: Chapter, declared: set) -> list[str]:
    """Every wallclock directive of the page names a declared run (`:run: RUN` of the
    chapter, or `SLUG/RUN` of any): an undeclared one would show "pending" forever."""
    failures = []
    try:
        for block, parsed, _ in directives.walk("".join(chapter.lines), chapter.rel):
            if block.name != "wallclock":
                continue
            run, _ = directives.wallclock_plan(parsed.options, [])
            slug, name = run.split("/", 1) if "/" in run else (chapter.slug, run)
            if slug is None:
                failures.append(
                    f"{chapter.rel}:{block.line}: wallclock: run {run!r} names no"
                    " chapter, and this page declares no slug; fix: `:run: SLUG/RUN`"
                )
            elif (slug, name) not in declared:
                failures.append(
                    f"{chapter.rel}:{block.line}: wallclock: {slug}/{name} is not a run"
                    " any chapter declares (zero2robot.runs); fix: name a declared run"
                )
    except UserError as error:
        failures.append(str(error))
    return failures


def check_plots(
    root: Path, chapter: Chapter, stale_cache: dict | None = None
) -> list[str]:
    """Every plot's options read (kind, runs, labels, finite increasing `:bins:`) and
    its data resolves to the shape it needs; compared by its inputs, so nothing is drawn
    here."""
    from tools import plots

    failures = []
    try:
        for block, parsed, _ in directives.walk("".join(chapter.lines), chapter.rel):
            if block.name != "plot":
                continue
            try:
                plan = directives.plot_plan(parsed.arguments, parsed.options)
                plots.from_results(root, chapter.slug, plan, stale_cache, draw=False)
            except (directives.DirectiveProblem, results.MissingResult) as error:
                failures.append(f"{chapter.rel}:{block.line}: plot: {error}")
    except UserError as error:
        failures.append(str(error))
    return failures


def check_results(
    root: Path, chapter: Chapter, stale_cache: dict | None = None
) -> tuple[list[str], list[str]]:
    """3. results <-> code: every results folder is a declared run whose provenance
       reads, records its
    script's code and data, still matches them, and binds every file in the folder by
    its sha256.
    """
    if not chapter.slug:
        return [], []
    folder = root / provenance.slug_folder(chapter.slug)
    for linked in (folder.parent, folder):
        if linked.is_symlink():
            return [LINKED.format(rel=linked.relative_to(root).as_posix())], []
    entries = sorted(folder.iterdir()) if folder.is_dir() else []
    if not entries and not chapter.runs:
        return [], [f"{chapter.rel}: no results declared"]
    failures, notes = [], []
    for run in chapter.runs:
        for script in [run_script(chapter, run), *run_uses(chapter, run)]:
            if not (root / script).is_file():
                failures.append(
                    f"{chapter.rel}: run {run!r} names {script}, which does not exist;"
                    " fix: the chapter's zero2robot.runs"
                )
        run_folder = provenance.run_folder(chapter.slug, run)
        if not (root / run_folder).exists():
            notes.append(
                f"{chapter.rel}: run {run!r} declared but not yet run ({run_folder}/)"
            )
    # (script, uses) -> (code files, data files): many runs share a script
    closures = {}
    for entry in entries:
        rel = entry.relative_to(root).as_posix()
        run = entry.name
        if entry.is_symlink():
            failures.append(LINKED.format(rel=rel))
            continue
        if writer.leftover(entry):
            failures.append(
                f"{rel}: left by an interrupted `python -m tools results` (staged or"
                " previous results); fix: the next `python -m tools results` removes a"
                " staged one; restore or remove it"
            )
            continue
        if run not in chapter.runs or not entry.is_dir():
            failures.append(
                f"{rel}: not a run that {chapter.rel} declares (zero2robot.runs); fix:"
                " declare it, or remove it"
            )
            continue
        fix = f"fix: `make results` (reruns {run})"
        try:
            record = provenance.read_provenance(entry, rel)
        except UserError as error:
            failures.append(f"{error}; {fix}")
            continue
        problems = provenance.problems(root, entry, record)
        if stale_cache is not None:  # what provenance.stale would compute again
            stale_cache[chapter.slug, run] = bool(problems)
        failures += [
            f"{rel}/provenance.json: {problem}; {fix}"
            for problem in (
                provenance.declaration_problems(root, chapter, run, record, closures)
                + consistency.record_problems(record)
                + problems
            )
        ]
        failures += metrics_problems(root, chapter.slug, run, fix)
    return failures, notes


def metrics_problems(root: Path, slug: str, run: str, fix: str) -> list[str]:
    """A run's metrics.json consistent in itself (consistency.metric_problems)."""
    rel = f"{provenance.run_folder(slug, run)}/metrics.json"
    if not (root / rel).is_file():
        return []  # the artifact check says so
    try:
        _, document = results.document(root, slug, run)
    except results.MissingResult as error:
        return [f"{error}"]
    return [
        f"{rel}: {problem}; {fix}" for problem in consistency.metric_problems(document)
    ]


def check_orphans(root: Path, chapters: list[Chapter]) -> list[str]:
    """Nothing generated outlives its chapter: every results/ set and every tangled file
    belongs to one."""
    failures = []
    slugs = {c.slug for c in chapters if c.slug}
    results_dir = root / provenance.RESULTS
    if results_dir.is_symlink():
        return [LINKED.format(rel=provenance.RESULTS)] + failures
    for entry in sorted(results_dir.iterdir()) if results_dir.is_dir() else []:
        if entry.name in slugs and entry.is_symlink():
            continue  # check_results says so
        if entry.name != "wallclock.csv" and not (
            entry.is_dir() and entry.name in slugs
        ):
            failures.append(
                f"{entry.relative_to(root).as_posix()}: no chapter has slug"
                f" {entry.name!r}, so nothing declares these results; fix: remove it,"
                " or declare its runs in a chapter"
            )
    declared = {
        d.path for c in chapters for d in c.files.values() if d.path is not None
    }
    for path in tangled_files(root):
        rel = path.relative_to(root).as_posix()
        if rel not in declared:
            failures.append(
                f"{rel}: a tangled file no chapter declares any more"
                " (zero2robot.files); fix: remove it, or declare it again"
            )
    return failures


def tangled_files(root: Path) -> list[Path]:
    """Every .py file under the repo (hidden folders and virtualenvs aside) that starts
    with tangle's header.

    One walk that prunes what it skips (a virtualenv holds tens of thousands of files),
    so the cost is the repo's own files, not everything under it.
    """
    found = []
    for folder, subfolders, files in os.walk(root):
        here = Path(folder)
        subfolders[:] = sorted(
            name
            for name in subfolders
            if not (name.startswith(".") or name in ("node_modules", "_build", "venv"))
            # a nested book of its own (a test fixture) answers for its files
            and not (here / name / "chapters").is_dir()
        )
        for name in sorted(files):
            if not name.endswith(".py"):
                continue
            path = here / name
            try:
                with path.open("rb") as handle:
                    first = handle.readline(200)
            except OSError:
                continue
            if first.startswith(HEADER_PREFIX.encode()):
                found.append(path)
    return sorted(found)


def check_notebooks(
    root: Path, stale_cache: dict | None = None, chapters: list[Chapter] | None = None
) -> list[str]:
    """5. notebooks <-> chapters: each notebook is exactly what `python -m tools
       notebooks` writes
    (a hand edit to one of its cells is drift), and none outlives its chapter."""
    from tools import notebooks, plots  # jupytext and nbformat load only here

    fix = "fix: `python -m tools notebooks`"
    try:
        # plots compared by their seals, not drawn
        transaction, orphans, _ = notebooks.plan(root, False, stale_cache, chapters)
    # what the notebook cannot show (usually reported above too)
    except (
        UserError,
        UserErrors,
    ) as error:
        return [
            f"{notebooks.FOLDER.as_posix()}/: cannot be regenerated: {line}"
            for line in str(error).splitlines()
        ]
    changed = [
        path
        for path, content in sorted(transaction.planned.items())
        if not path.is_file() or plots.unsealed(_text_or_empty(path)) != content
    ]
    return [
        f"{path.relative_to(root).as_posix()}: differs from what its chapter makes"
        f" (edited by hand, or the chapter or results changed); {fix}"
        for path in changed
    ] + [
        f"{path.relative_to(root).as_posix()}: a generated notebook no chapter makes"
        f" any more; {fix}"
        for path in orphans
    ]


def _text_or_empty(path: Path) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError):
        return ""  # differs from any notebook


def check_claims(
    root: Path, chapter: Chapter, stale_cache: dict | None = None
) -> list[str]:
    """6. claims: every claim block's condition holds over the committed results."""
    from tools.claims import ClaimError

    failures, stale_cache = [], {} if stale_cache is None else stale_cache
    try:
        found = list(directives.claims("".join(chapter.lines), chapter.rel))
    except UserError as error:
        return [str(error)]
    for line, condition, sentence in found:
        try:
            holds, values, _ = results.claim_holds(
                root, chapter.slug, condition, stale_cache
            )
        except (results.MissingResult, ClaimError) as error:
            failures.append(f"{chapter.rel}:{line}: claim {sentence!r}: {error}")
            continue
        if not holds:
            shown = ", ".join(f"{ref} = {value}" for ref, value in values.items())
            failures.append(
                f"{chapter.rel}:{line}: claim does not hold: {sentence!r} needs"
                f" {condition}, but {shown}; fix: change the sentence to what the runs"
                " measured"
            )
    return failures


def check_comparisons(
    root: Path, chapter: Chapter, chapters: list[Chapter]
) -> tuple[list[str], list[str]]:
    """7. comparisons: every paired comparison declares what its runs differ in
    (tools/comparisons.py)."""
    from tools import comparisons

    text = "".join(chapter.lines)
    try:
        roles = list(directives.result_references(text, chapter.rel))
        found = directives.walk(text, chapter.rel)
        claims = [(b.line, p.options) for b, p, _ in found if b.name == "claim"]
    except UserError:
        return [], []  # check_references and check_claims report it
    return comparisons.problems(root, chapter, chapters, roles, claims)


def check_references(
    root: Path, chapter: Chapter, stale_cache: dict | None = None
) -> list[str]:
    """4. page <-> results: every value the page renders from results/ resolves."""
    failures, stale_cache = [], {} if stale_cache is None else stale_cache
    try:
        references = list(
            directives.result_references("".join(chapter.lines), chapter.rel)
        )
    except UserError as error:
        return [str(error)]
    for line, ref_text in references:
        try:
            results.resolve(root, chapter.slug, ref_text, stale_cache)
        except results.MissingResult as error:
            failures.append(f"{chapter.rel}:{line}: {ref_text.strip()}: {error}")
    return failures
