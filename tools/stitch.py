"""stitch: edits made in a tangled file go back into its chapter; the prose is left untouched.

Who changed what is read from the marker's fingerprint (the region as last tangled):
the file changed if its text no longer matches the marker, the chapter changed if its
region no longer matches it. Both changed, differently: refused, never merged.
"""

from pathlib import Path

from tools import tangle, tangled
from tools.chapter import parse_chapter
from tools.errors import UserError, read_text
from tools.fingerprint import SHORT_HEX, fingerprint
from tools.writer import Transaction


def stitch(root: Path, file_path: Path) -> list[str]:
    """Carry the file's edits into its chapter and re-tangle; returns the ids of the regions taken."""
    root = root.resolve()
    target = (file_path if file_path.is_absolute() else Path.cwd() / file_path).resolve()
    if not target.is_relative_to(root):
        raise UserError(file_path, None, "is outside the repo")
    file_rel = target.relative_to(root).as_posix()
    if not target.is_file():
        raise UserError(file_rel, None, "no such file")
    parsed = tangled.parse(read_text(target, file_rel), file_rel)
    chapter_path = root / parsed.chapter_rel
    if not chapter_path.is_file():
        raise UserError(file_rel, 1, f"its header names chapter {parsed.chapter_rel}, which does not exist")
    chapter = parse_chapter(chapter_path, root)
    decl = next((d for d in chapter.files.values() if d.path == file_rel), None)
    if decl is None:
        raise UserError(file_rel, 1, f"{parsed.chapter_rel} declares no file with this path")

    expected = [r.id for r in chapter.file_plan(decl.name)]
    found = [r.id for r in parsed.regions]
    if found != expected:
        line = next((r.line for r, e in zip(parsed.regions, expected) if r.id != e), parsed.regions[-1].line)
        raise UserError(file_rel, line, f"damaged markers: the file has regions {', '.join(found)} but "
                        f"{chapter.rel} makes it from {', '.join(expected)}; repair the markers, or "
                        "`python -m tools tangle --force` to discard the file's edits")

    taken: dict[str, str] = {}  # region id -> new text
    for region in parsed.regions:
        if not region.edited:
            continue
        source = chapter.regions[region.id]
        file_digest = fingerprint(region.text)
        chapter_changed = source.digest[:SHORT_HEX] != region.marker_hex
        if chapter_changed and source.digest != file_digest:
            raise UserError(file_rel, region.line, f"conflict in {region.id}: edited both here (now "
                            f"sha256:{file_digest[:SHORT_HEX]}…) and in {chapter.rel}:{source.fence_line} (now "
                            f"sha256:{source.digest[:SHORT_HEX]}…) since it was tangled as sha256:{region.marker_hex}…; "
                            "keep one side by hand, then re-run")
        if region.id in taken and taken[region.id] != region.text:
            raise UserError(file_rel, region.line, f"conflict in {region.id}: two different edits in one file")
        if source.text != region.text:
            taken[region.id] = region.text

    lines = list(chapter.lines)
    # Replace bottom-up so earlier line numbers stay valid; keep a blank line after the options.
    for region_id in sorted(taken, key=lambda i: chapter.regions[i].body_start, reverse=True):
        source = chapter.regions[region_id]
        keep_blank = source.body_start < source.body_end and not lines[source.body_start].strip()
        new_body = (["\n"] if keep_blank else []) + taken[region_id].splitlines(keepends=True)
        lines[source.body_start:source.body_end] = new_body

    transaction = Transaction(root)
    new_chapter_text = "".join(lines)
    transaction.write(Path(chapter.rel), new_chapter_text)
    # Re-tangle this chapter from the new text (in memory first), so every marker is fresh.
    try:
        restitched = parse_chapter(chapter_path, root, text=new_chapter_text)
    except UserError as error:
        restitched, broken_by = None, error
    for region_id, text in taken.items():
        # Code can change how the chapter parses (a line of ``` closes the fence early, a first
        # line starting with ':' reads as an option): refuse rather than write a different chapter.
        if (restitched is None or list(restitched.regions) != list(chapter.regions)
                or restitched.regions[region_id].text != text):
            raise UserError(file_rel, next(r.line for r in parsed.regions if r.id == region_id),
                            f"{region_id}: this code cannot be stored in {chapter.rel} as is (it would end the "
                            "fence or read as cell options); use a longer fence there, or change the first line"
                            + (f" ({broken_by})" if restitched is None else ""))
    for other_rel, content in tangle.planned_files(restitched).items():
        if other_rel != file_rel:
            tangle.guard_existing(root, other_rel, chapter.rel, content)
        transaction.write(Path(other_rel), content)
    transaction.commit()
    return sorted(taken)

