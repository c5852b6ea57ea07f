"""One command line: `python -m tools {tangle,stitch,check,notebooks,results,book}` (see
tools/README.md)."""

import argparse
import functools
import sys
from pathlib import Path

from tools.errors import UserError, UserErrors

REPO_ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools", description=__doc__)
    parser.add_argument(
        "--root",
        type=Path,
        default=REPO_ROOT,
        help="repo root (default: the one holding tools/)",
    )
    # Every subcommand takes --root too (`python -m tools check --root X`); SUPPRESS
    # keeps the value given before the subcommand when none is given after it.
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--root",
        type=Path,
        default=argparse.SUPPRESS,
        help="repo root (default: the one holding tools/)",
    )
    commands = parser.add_subparsers(dest="command", required=True)

    def command(name: str, **options) -> argparse.ArgumentParser:
        return commands.add_parser(name, parents=[common], **options)

    tangle = command("tangle", help="write the tangled files from the chapters")
    tangle.add_argument(
        "--check",
        action="store_true",
        help="change nothing; exit 1 naming each file that would change",
    )
    tangle.add_argument(
        "--force",
        action="store_true",
        help="overwrite unstitched edits and foreign files",
    )
    stitch = command(
        "stitch", help="carry edits in a tangled file back into its chapter"
    )
    stitch.add_argument(
        "path", type=Path, nargs="+", help="tangled files of one chapter"
    )
    check = command(
        "check",
        help="the drift checker: chapters, tangled files, pages and results agree",
    )
    check.add_argument(
        "--html", type=Path, help="built site to check too (e.g. _build/html)"
    )
    notebooks = command(
        "notebooks", help="generate notebooks/<slug>.ipynb from the chapters"
    )
    notebooks.add_argument(
        "--check",
        action="store_true",
        help="change nothing; exit 1 naming each stale notebook",
    )
    results = command(
        "results",
        help="rerun the chapters' reference runs into results/ (make results)",
        description=(
            "Run each declared run (zero2robot.runs) as `python SCRIPT FLAGS --out"
            " TEMP` from the repo root; as each one succeeds, replace its"
            " results/<slug>/<run>/ (metrics.json, provenance.json, `keep:` files). A"
            " failed run writes nothing and starts no other; a results folder this"
            " command did not write is never replaced."
        ),
    )
    results.add_argument(
        "--chapter",
        metavar="SLUG",
        help="only this chapter's runs (default: every chapter)",
    )
    results.add_argument(
        "--run", metavar="NAME", nargs="+", help="only the runs with these names"
    )
    results.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="runs at once (default: one per core this process may use; 1 with --tier)",
    )
    results.add_argument(
        "--tier",
        metavar="TIER",
        help=(
            "also record each run's wall-clock time in results/wallclock.csv as"
            " measured on TIER (e.g. cpu-laptop): give it only on that hardware;"
            " without it wallclock.csv is left as it is"
        ),
    )
    results.add_argument(
        "--stale",
        action="store_true",
        help=(
            "only the selected runs whose results are missing or that the drift check"
            " finds out of date, each named with why: an interrupted `make results`"
            " resumes with `make results RESULTS_FLAGS=--stale`"
        ),
    )
    results.add_argument(
        "--cost",
        action="store_true",
        help=(
            "run nothing; print what the declared runs cost, per chapter and for the"
            " book: lane-minutes from each run's recorded wall time, and the wall time"
            " at --jobs 1, 2 (and N)"
        ),
    )
    results.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help=(
            "run them as tasks on an existing Ray cluster (its head's HOST:PORT, or"
            " auto for one started on this machine); needs `pip install -e .[cluster]`"
        ),
    )
    new = command(
        "new-chapter",
        help="start a chapter that tangles, builds, checks and runs its smoke as it is",
        description=(
            "Write chapters/PHASE/chNUMBER_NAME.md (the book's sections, a three-region"
            " program, a declared `smoke` run), its book/_toc.yml entry, the tangled"
            " program and the notebook, in one transaction; then run its smoke with"
            " `python -m tools results --chapter SLUG --run smoke`."
        ),
    )
    new.add_argument("--number", required=True, help="PHASE.INDEX, e.g. 0.4")
    new.add_argument("--name", required=True, help="a file stem, e.g. teleop")
    new.add_argument("--title", required=True, help='e.g. "Teleoperation"')
    new.add_argument(
        "--phase", required=True, help="its folder under chapters/ (phase0_foundations)"
    )
    new.add_argument(
        "--part",
        help="the caption of a new part in the toc, when no chapter of PHASE is listed",
    )
    book = command("book", help="build the site into OUTPUT/_build/html (make book)")
    book.add_argument(
        "--output",
        type=Path,
        metavar="OUTPUT",
        help="where _build/ goes (default: the repo root, so the site is _build/html)",
    )
    args = parser.parse_args(argv)
    root = args.root.resolve()
    try:
        require_repo(root)
        return COMMANDS[args.command](root, args)
    except UserErrors as errors:
        for error in errors.errors:
            print(f"error: {error}", file=sys.stderr)
    except UserError as error:
        print(f"error: {error}", file=sys.stderr)
    return 1


def require_repo(root: Path) -> None:
    """A root with no chapters is an error for every command: `--check` passing over
    nothing proves nothing."""
    from tools.chapter import find_chapters

    if not root.is_dir():
        raise UserError(
            root, None, "no such folder (give --root the repository's root)"
        )
    if not find_chapters(root):
        raise UserError(
            root / "chapters",
            None,
            "no chapters here (chapters/**/*.md), so there is nothing to do",
        )


def run_tangle(root: Path, args) -> int:
    from tools import tangle

    transaction = tangle.plan(root, force=args.force)
    changed = transaction.changes()
    if args.check:
        for path in changed:
            print(f"would change: {rel(root, path)}", file=sys.stderr)
        if changed:
            print(
                f"tangle --check: {len(changed)} file(s) out of date; fix: python -m"
                " tools tangle",
                file=sys.stderr,
            )
            return 1
        print(f"tangle --check: {len(transaction.planned)} file(s) up to date")
        return 0
    for path in transaction.commit():
        print(f"tangled: {rel(root, path)}")
    return 0


def run_stitch(root: Path, args) -> int:
    from tools.tangle import stitch

    taken = stitch(root, *args.path)
    names = " ".join(str(path) for path in args.path)
    print(
        f"stitched: {', '.join(taken)}"
        if taken
        else f"stitch: {names} has no edits to carry back"
    )
    return 0


def run_check(root: Path, args) -> int:
    from tools.check import check

    html = None
    if args.html is not None:
        html = args.html if args.html.is_absolute() else Path.cwd() / args.html
        if not html.is_dir():
            raise UserError(args.html, None, "no built site here; fix: make book")
    failures, notes = check(root, html)
    for note in notes:
        print(f"note: {note}")
    for failure in failures:
        print(f"DRIFT: {failure}", file=sys.stderr)
    if failures:
        print(f"drift check: {len(failures)} problem(s)", file=sys.stderr)
        return 1
    print(
        "drift check: chapters, tangled files"
        + (", pages" if html else "")
        + " and results agree"
    )
    return 0


def run_notebooks(root: Path, args) -> int:
    from tools import notebooks

    transaction, orphans, notes = notebooks.plan(root)
    for note in notes:
        print(f"note: {note}")
    if args.check:
        stale = [f"stale: {rel(root, p)}" for p in transaction.changes()]
        stale += [
            f"stale: {rel(root, p)} (no chapter makes it any more)" for p in orphans
        ]
        for line in stale:
            print(line, file=sys.stderr)
        if stale:
            print(
                f"notebooks --check: {len(stale)} notebook(s) stale; fix: python -m"
                " tools notebooks",
                file=sys.stderr,
            )
            return 1
        print(f"notebooks --check: {len(transaction.planned)} notebook(s) up to date")
        return 0
    for path in orphans:
        # only notebooks this tool generated (their metadata says so)
        transaction.remove(path)
    for path in transaction.commit():
        print(f"wrote: {rel(root, path)}")
    for path in orphans:
        print(f"removed: {rel(root, path)} (no chapter makes it any more)")
    return 0


def rel(root: Path, path: Path) -> str:
    return path.relative_to(root).as_posix()


def run_results(root: Path, args) -> int:
    if args.cost:
        from tools.costs import report

        if args.jobs is not None and args.jobs < 1:
            raise UserError("--jobs", None, f"must be at least 1, not {args.jobs}")
        print(report(root, args.jobs))
        return 0
    from tools.runs import rerun

    cluster = None
    if args.cluster is not None:
        from tools.cluster import rerun_on_cluster  # the one module that imports ray

        cluster = functools.partial(rerun_on_cluster, address=args.cluster)
    return rerun(
        root, args.chapter, args.run, args.jobs, args.tier, cluster, args.stale
    )


def run_new_chapter(root: Path, args) -> int:
    from tools.scaffold import plan

    transaction = plan(root, args.number, args.name, args.title, args.phase, args.part)
    for path in transaction.commit():
        print(f"wrote: {rel(root, path)}")
    return 0


def run_book(root: Path, args) -> int:
    from tools.book_build import build

    output = root if args.output is None else Path.cwd() / args.output
    status = build(root, output)
    if status == 0:
        print(f"site: {output / '_build' / 'html' / 'index.html'}")
    return status


COMMANDS = {
    "tangle": run_tangle,
    "stitch": run_stitch,
    "check": run_check,
    "notebooks": run_notebooks,
    "results": run_results,
    "book": run_book,
    "new-chapter": run_new_chapter,
}
