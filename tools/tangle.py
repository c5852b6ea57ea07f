"""tangle: chapters -> tangled files. Plans everything, refuses to clobber unstitched edits, then writes."""

from pathlib import Path

from tools import tangled
from tools.chapter import Chapter, find_chapters, parse_chapter
from tools.errors import UserError, UserErrors, read_text
from tools.fingerprint import SHORT_HEX, fingerprint
from tools.writer import Transaction


def load_chapters(root: Path) -> list[Chapter]:
    """Parse every chapter; report the errors of all chapters at once."""
    chapters, errors = [], []
    for path in find_chapters(root):
        try:
            chapters.append(parse_chapter(path, root))
        except UserError as error:
            errors.append(error)
    if errors:
        raise UserErrors(errors)
    return chapters


def planned_files(chapter: Chapter) -> dict[str, str]:
    """repo-relative path -> the tangled file's full text."""
    return {decl.path: tangled.render(chapter.rel, decl.path, chapter.file_plan(name))
            for name, decl in chapter.files.items()}


def guard_existing(root: Path, file_rel: str, chapter_rel: str, content: str) -> None:
    """Refuse to overwrite what tangle did not write, or edits that were never stitched."""
    target = root / file_rel
    if not target.is_file():
        return
    current = read_text(target, file_rel)
    if current == content:
        return
    parsed = tangled.parse(current, file_rel)  # raises on a foreign file or damaged markers
    if parsed.chapter_rel != chapter_rel:
        raise UserError(file_rel, 1, f"was generated from {parsed.chapter_rel}, not {chapter_rel}; "
                        "use `python -m tools tangle --force` to take it over")
    for region in parsed.regions:
        if region.edited:
            raise UserError(file_rel, region.line, f"{region.id} was edited here and never stitched "
                            f"(now sha256:{fingerprint(region.text)[:SHORT_HEX]}…, tangled as sha256:{region.marker_hex}…); "
                            f"run `python -m tools stitch {file_rel}`, or `python -m tools tangle --force` to discard the edit")


def plan(root: Path, force: bool = False, chapters: list[Chapter] | None = None) -> Transaction:
    """A transaction holding every tangled file; raises UserErrors listing every refusal."""
    root = root.resolve()
    transaction, errors = Transaction(root), []
    for chapter in chapters if chapters is not None else load_chapters(root):
        for file_rel, content in planned_files(chapter).items():
            try:
                if not force:
                    guard_existing(root, file_rel, chapter.rel, content)
                transaction.write(Path(file_rel), content)
            except UserError as error:
                errors.append(error)
    if errors:
        raise UserErrors(errors)
    return transaction
