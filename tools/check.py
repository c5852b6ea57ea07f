"""The drift checker (SPEC §5): chapters, tangled files, built pages and results must agree.

Each failure is one line naming the file, the region or key, both hashes and the fix.
Regenerates in memory and compares; never trusts a cache, never writes.
"""

import json
from pathlib import Path

from tools import html_panels, results_store, tangled
from tools.chapter import Chapter
from tools.errors import UserError, UserErrors, read_text
from tools.fingerprint import fingerprint, short
from tools.tangle import load_chapters, planned_files

TANGLE = "python -m tools tangle"
BUILD = "make book"


def check(root: Path, html_dir: Path | None = None) -> tuple[list[str], list[str]]:
    """(failures, notes). The tree agrees when failures is empty."""
    root = root.resolve()
    failures, notes = [], []
    try:
        chapters = load_chapters(root)
    except UserErrors as errors:
        return [str(e) for e in errors.errors], notes
    for chapter in chapters:
        failures += check_tangled(root, chapter)
        if html_dir is not None:
            failures += check_page(root, chapter, html_dir)
        stale, chapter_notes = check_results(root, chapter)
        failures += stale
        notes += chapter_notes
        failures += check_references(root, chapter)
    if html_dir is None:
        notes.append("rendered pages not checked (give --html _build/html after `make book`)")
    try:
        results_store.read_wallclock(root)
    except UserError as error:
        failures.append(str(error))
    return failures, notes


def check_tangled(root: Path, chapter: Chapter) -> list[str]:
    """1. chapter <-> tangled files: every region's fingerprint is equal on both sides."""
    failures = []
    for name, decl in chapter.files.items():
        fix = f"fix: `{TANGLE}` (the chapter wins) or `python -m tools stitch {decl.path}` (the file wins)"
        target = root / decl.path
        if not target.is_file():
            failures.append(f"{decl.path}: missing (declared as {name} in {chapter.rel}:{decl.line}); fix: `{TANGLE}`")
            continue
        try:
            current = read_text(target, decl.path)
            parsed = tangled.parse(current, decl.path)
        except UserError as error:
            failures.append(f"{error}; fix: repair it, or `{TANGLE} --force`")
            continue
        before = len(failures)
        in_file = {r.id: r for r in parsed.regions}
        plan = chapter.file_plan(name)
        for region in plan:
            there = in_file.get(region.id)
            if there is None:
                failures.append(f"{decl.path}: {region.id} missing (chapter {short(region.digest)} at "
                                f"{chapter.rel}:{region.fence_line}); fix: `{TANGLE}`")
            elif fingerprint(there.text) != region.digest:
                failures.append(f"{decl.path}:{there.line}: {region.id}: tangled {short(fingerprint(there.text))} "
                                f"!= chapter {short(region.digest)} ({chapter.rel}:{region.fence_line}); {fix}")
        for extra in set(in_file) - {r.id for r in plan}:
            failures.append(f"{decl.path}:{in_file[extra].line}: {extra} is not a region of this file in "
                            f"{chapter.rel}; fix: `{TANGLE}`")
        if len(failures) == before and current != planned_files(chapter)[decl.path]:
            failures.append(f"{decl.path}: header or markers differ from what tangle writes; fix: `{TANGLE}`")
    return failures


def page_path(html_dir: Path, chapter: Chapter) -> Path:
    return html_dir / (chapter.rel.removesuffix(".md") + ".html")


def check_page(root: Path, chapter: Chapter, html_dir: Path) -> list[str]:
    """2. rendered page <-> source: code read back from the HTML hashes to what the panel and source say."""
    if not chapter.regions:
        return []
    page = page_path(html_dir, chapter)
    fix = f"fix: `{BUILD}`"
    if not page.is_file():
        return [f"{page}: page of {chapter.rel} not built; {fix}"]
    panels, colophon = html_panels.read_page(page.read_text(encoding="utf-8"))
    failures, seen = [], set()
    for panel in panels:
        digest = fingerprint(panel.code)
        source = chapter.regions.get(panel.region)
        if source is None:
            failures.append(f"{page}: panel {panel.region!r} is not a region of {chapter.rel}; {fix}")
            continue
        seen.add(panel.region)
        if panel.shown != short(digest):
            failures.append(f"{page}: {panel.region}: panel code hashes to {short(digest)} but the panel shows "
                            f"{panel.shown}; {fix}")
        if digest != source.digest:
            failures.append(f"{page}: {panel.region}: page code {short(digest)} != source {short(source.digest)} "
                            f"({chapter.rel}:{source.fence_line}); {fix}")
    for region_id, region in chapter.regions.items():
        if region_id not in seen:
            failures.append(f"{page}: {region_id} ({chapter.rel}:{region.fence_line}) is not shown on the page; {fix}")
    listed = dict(colophon)
    if colophon and len(listed) != len(colophon):
        failures.append(f"{page}: the colophon lists a region twice; {fix}")
    for region_id, region in chapter.regions.items():
        if region_id not in listed:
            failures.append(f"{page}: colophon does not list {region_id}; add ```{{colophon}}``` to "
                            f"{chapter.rel} and `{BUILD}`")
        elif listed[region_id] != short(region.digest):
            failures.append(f"{page}: colophon {region_id}: shows {listed[region_id]} != source "
                            f"{short(region.digest)}; {fix}")
    for region_id in set(listed) - set(chapter.regions):
        failures.append(f"{page}: colophon lists {region_id}, which is not a region of {chapter.rel}; {fix}")
    return failures


def check_results(root: Path, chapter: Chapter) -> tuple[list[str], list[str]]:
    """3. results <-> code: every recorded code fingerprint still matches the code."""
    if not chapter.slug:
        return [], []
    folder = root / "results" / chapter.slug
    provenances = sorted(folder.glob("*/provenance.json")) if folder.is_dir() else []
    if not provenances and not chapter.runs:
        return [], [f"{chapter.rel}: no results declared"]
    failures, notes = [], []
    for run in chapter.runs:
        if not (folder / run / "provenance.json").is_file():
            notes.append(f"{chapter.rel}: run {run!r} declared but not yet run (results/{chapter.slug}/{run}/)")
    for path in provenances:
        rel = path.relative_to(root).as_posix()
        run = path.parent.name
        try:
            provenance = json.loads(read_text(path, rel))
        except UserError as error:
            failures.append(str(error))
            continue
        except json.JSONDecodeError as error:
            failures.append(f"{rel}:{error.lineno}: not valid JSON ({error.msg})")
            continue
        if not isinstance(provenance, dict):
            failures.append(f"{rel}:1: must be a JSON object")
            continue
        if not provenance.get("code"):
            failures.append(f"{rel}: records no code fingerprints; fix: `make results`")
        script = chapter.run_script(run) if isinstance(chapter.runs.get(run), dict) else None
        if script is not None and script not in (provenance.get("code") or {}):
            failures.append(f"{rel}: does not record the fingerprint of its script {script}; "
                            "fix: `make results`")
        for file_rel, recorded, now in results_store.stale_code(root, provenance):
            failures.append(f"{rel}: stale: {file_rel} recorded {recorded[:22]} but the code is now {now[:22]}; "
                            f"fix: `make results` (reruns {run})")
    return failures, notes


def check_references(root: Path, chapter: Chapter) -> list[str]:
    """4. page <-> results: every value the page renders from results/ resolves."""
    failures = []
    for line, ref in results_store.references(chapter):
        where = f"{chapter.rel}:{line}"
        if isinstance(ref, str):
            failures.append(f"{where}: bad result reference {ref!r}: expected RUN/KEY[:FORMAT]")
            continue
        try:
            results_store.render(results_store.lookup(root, chapter.slug, ref), ref.fmt)
        except results_store.MissingResult as error:
            failures.append(f"{where}: {ref.run}/{ref.key}: {error}")
    return failures

