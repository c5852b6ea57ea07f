"""Tangled files: their format (a header line, then a `# %% FILE#NAME sha256:XXXXXXXXXX`
marker per region), `tangle` (chapters -> tangled files) and `stitch` (edits in a
tangled file -> back into its chapter).

The markers carry everything stitch needs (which region, and its fingerprint as last
tangled), so there is no side database. Who changed what is read from the marker: the
file changed if its text no longer matches the marker, the chapter changed if its region
no longer matches it. Both changed, differently: refused, never merged. Tangle refuses
to clobber unstitched edits.
"""

import ast
import re
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from tools.chapter import Chapter, load_chapters, parse_chapter
from tools.errors import UserError, UserErrors, read_text
from tools.fingerprint import SHORT_HEX, fingerprint, normalize, short
from tools.writer import Transaction

HEADER_PREFIX = "# Generated from "
MARKER_PREFIX = "# %%"
MARKER = re.compile(
    r"^# %% (?P<id>[A-Za-z0-9_.\-]+#[A-Za-z0-9_\-]+) sha256:(?P<hex>[0-9a-f]{"
    + str(SHORT_HEX)
    + "})$"
)
_HEADER = re.compile(r"^# Generated from (?P<chapter>\S+) by `python -m tools tangle`")


def header(chapter_rel: str, file_rel: str) -> str:
    return (
        f"{HEADER_PREFIX}{chapter_rel} by `python -m tools tangle`; edit the chapter, "
        f"or edit here and run `python -m tools stitch {file_rel}`."
    )


def render_tangled(chapter_rel: str, file_rel: str, regions) -> str:
    """The full text of a tangled file; `regions` are chapter Regions in file order."""
    blocks = [f"# %% {r.id} sha256:{r.digest[:SHORT_HEX]}\n{r.text}" for r in regions]
    return header(chapter_rel, file_rel) + "\n" + "\n\n".join(blocks)


@dataclass
class TangledRegion:
    id: str
    marker_hex: str  # fingerprint of the region when it was tangled
    text: str  # normalized body as it is in the file now
    line: int  # 1-based line of the marker

    @property
    def edited(self) -> bool:
        """True when the body no longer matches the fingerprint in its marker."""
        return fingerprint(self.text)[:SHORT_HEX] != self.marker_hex


@dataclass
class TangledFile:
    chapter_rel: str
    regions: list[TangledRegion]


def parse_tangled(text: str, file_rel: str) -> TangledFile:
    """Read a tangled file back. Raises UserError on a damaged header or marker."""
    lines = text.replace("\r\n", "\n").split("\n")
    match = _HEADER.match(lines[0]) if lines else None
    if not match:
        raise UserError(
            file_rel,
            1,
            "not a tangled file: the `# Generated from ...` header line is missing or"
            " damaged",
        )
    regions: list[TangledRegion] = []
    body: list[str] = []
    for number, line in enumerate(lines[1:], start=2):
        if line.startswith(MARKER_PREFIX):
            marker = MARKER.match(line.rstrip())
            if not marker:
                raise UserError(
                    file_rel,
                    number,
                    f"damaged region marker {line.strip()!r}: expected "
                    f"`# %% FILE#NAME sha256:{'x' * SHORT_HEX}`",
                )
            if any(r.id == marker["id"] for r in regions):
                raise UserError(
                    file_rel,
                    number,
                    f"damaged markers: region {marker['id']} appears twice",
                )
            if regions:
                regions[-1].text = normalize("\n".join(body))
            elif any(b.strip() for b in body):
                raise UserError(
                    file_rel,
                    number - len(body),
                    "code above the first region marker belongs to no "
                    "region; move it below a marker",
                )
            regions.append(TangledRegion(marker["id"], marker["hex"], "", number))
            body = []
        else:
            body.append(line)
    if not regions:
        raise UserError(
            file_rel,
            2,
            "damaged markers: no `# %% FILE#NAME sha256:...` region marker found",
        )
    regions[-1].text = normalize("\n".join(body))
    return TangledFile(match["chapter"], regions)


def planned_files(chapter: Chapter) -> dict[str, str]:
    """repo-relative path -> the tangled file's full text (every .py file compiles, or
    UserError).

    A view (a declared file without a path) is not written; `render_view` gives its
    text.
    """
    planned = {}
    for name, decl in chapter.files.items():
        if decl.path is None:
            continue
        planned[decl.path] = render_view(chapter, name, decl.path)
        if decl.path.endswith(".py"):
            regions = chapter.file_plan(name)
            _refuse_syntax_errors(chapter, decl.path, regions, planned[decl.path])
    return planned


def _refuse_syntax_errors(chapter: Chapter, file_rel: str, regions, text: str) -> None:
    """A tangled .py file must parse as Python before anything is written; a syntax
    error is reported at its chapter line (prose swept into a region by a lost fence
    lands here too).
    """
    try:
        with warnings.catch_warnings():
            # SyntaxWarnings are Python's to show when the file runs
            warnings.simplefilter("ignore")
            ast.parse(text, filename=file_rel)
        return
    except SyntaxError as error:
        problem, lineno = error.msg, error.lineno or 1
    except ValueError as error:  # a NUL byte in the source
        problem, lineno = str(error), 1
    # Map the tangled line back: line 1 is the header; each region is a marker, its
    # lines, two blanks.
    start = 2
    for region in regions:
        count = region.text.count("\n")
        if start < lineno <= start + count:
            body = chapter.lines[region.body_start : region.body_end]
            blank = next((i for i, line in enumerate(body) if line.strip()), 0)
            line = region.body_start + blank + (lineno - start - 1) + 1
            raise UserError(
                chapter.rel,
                line,
                f"{region.id} does not parse as Python ({problem}; line "
                f"{lineno} of {file_rel}); nothing was written",
            )
        start += count + 3
    raise UserError(
        chapter.rel,
        regions[-1].fence_line if regions else None,
        f"{file_rel} would not parse as Python ({problem}, its line {lineno}); nothing"
        " was written",
    )


TANGLE = "python -m tools tangle"


def render_view(chapter: Chapter, name: str, as_path: str) -> str:
    """The text declared file NAME has when tangled to AS_PATH: what tangle writes for a
    file with a path, and how a test runs a view (a solution shown on the page, never
    written).
    """
    return render_tangled(chapter.rel, as_path, chapter.file_plan(name))


def check_tangled(root: Path, chapter: Chapter) -> list[str]:
    """What differs between a chapter and its tangled files, one line each (the
    checker's first check, and the runner's guard that a run uses the chapter's
    code)."""
    failures = []
    for name, decl in chapter.files.items():
        if decl.path is None:  # a view: nothing on disk to compare
            continue
        fix = (
            f"fix: `{TANGLE}` (the chapter wins) or `python -m tools stitch"
            f" {decl.path}` (the file wins)"
        )
        target = root / decl.path
        if not target.is_file():
            failures.append(
                f"{decl.path}: missing (declared as {name} in"
                f" {chapter.rel}:{decl.line}); fix: `{TANGLE}`"
            )
            continue
        try:
            current = read_text(target, decl.path)
            parsed = parse_tangled(current, decl.path)
        except UserError as error:
            failures.append(f"{error}; fix: repair it, or `{TANGLE} --force`")
            continue
        before = len(failures)
        in_file = {r.id: r for r in parsed.regions}
        plan = chapter.file_plan(name)
        for region in plan:
            there = in_file.get(region.id)
            if there is None:
                failures.append(
                    f"{decl.path}: {region.id} missing (chapter {short(region.digest)}"
                    f" at {chapter.rel}:{region.fence_line}); fix: `{TANGLE}`"
                )
            elif fingerprint(there.text) != region.digest:
                failures.append(
                    f"{decl.path}:{there.line}: {region.id}: tangled"
                    f" {short(fingerprint(there.text))} != chapter"
                    f" {short(region.digest)} ({chapter.rel}:{region.fence_line});"
                    f" {fix}"
                )
        for extra in set(in_file) - {r.id for r in plan}:
            failures.append(
                f"{decl.path}:{in_file[extra].line}: {extra} is not a region of this"
                f" file in {chapter.rel}; fix: `{TANGLE}`"
            )
        if len(failures) == before and current != render_tangled(
            chapter.rel, decl.path, plan
        ):
            failures.append(
                f"{decl.path}: header or markers differ from what tangle writes; fix:"
                f" `{TANGLE}`"
            )
        if decl.path.endswith(".py"):
            try:
                _refuse_syntax_errors(
                    chapter,
                    decl.path,
                    plan,
                    render_tangled(chapter.rel, decl.path, plan),
                )
            except UserError as error:
                failures.append(f"{error}; fix: the chapter's code")
    return failures


def guard_existing(root: Path, file_rel: str, chapter_rel: str, content: str) -> None:
    """Refuse to overwrite what tangle did not write, or edits that were never
    stitched."""
    target = root / file_rel
    if not target.is_file():
        return
    current = read_text(target, file_rel)
    if current == content:
        return
    # raises on a foreign file or damaged markers
    parsed = parse_tangled(current, file_rel)
    if parsed.chapter_rel != chapter_rel:
        raise UserError(
            file_rel,
            1,
            f"was generated from {parsed.chapter_rel}, not {chapter_rel}; "
            "use `python -m tools tangle --force` to take it over",
        )
    for region in parsed.regions:
        if region.edited:
            raise UserError(
                file_rel,
                region.line,
                f"{region.id} was edited here and never stitched (now"
                f" {short(fingerprint(region.text))}, tangled as"
                f" sha256:{region.marker_hex}…); run `python -m tools stitch"
                f" {file_rel}`, or `python -m tools tangle --force` to discard the"
                " edit",
            )


def plan(
    root: Path, force: bool = False, chapters: list[Chapter] | None = None
) -> Transaction:
    """A transaction holding every tangled file; raises UserErrors listing every
    refusal."""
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


def _line_end(lines: list[str]) -> str:
    """The line end most of LINES use: "\r\n", "\r" or "\n"."""
    ends = Counter(
        "\r\n" if line.endswith("\r\n") else line[-1:]
        for line in lines
        if line.endswith(("\r", "\n"))
    )
    return ends.most_common(1)[0][0] if ends else "\n"


def _edits(root: Path, file_path: Path):
    """(chapter, file's repo path, parsed file, {region id: edited text}) of one tangled
    file."""
    target = (
        file_path if file_path.is_absolute() else Path.cwd() / file_path
    ).resolve()
    if (
        not target.exists()
        and not file_path.is_absolute()
        and (root / file_path).is_file()
    ):
        # a repo path, given from outside the repo with --root
        target = (root / file_path).resolve()
    if not target.is_relative_to(root):
        raise UserError(file_path, None, "is outside the repo")
    file_rel = target.relative_to(root).as_posix()
    if not target.is_file():
        raise UserError(file_rel, None, "no such file")
    parsed = parse_tangled(read_text(target, file_rel), file_rel)
    chapter_path = root / parsed.chapter_rel
    if not chapter_path.is_file():
        raise UserError(
            file_rel,
            1,
            f"its header names chapter {parsed.chapter_rel}, which does not exist",
        )
    chapter = parse_chapter(chapter_path, root)
    decl = next((d for d in chapter.files.values() if d.path == file_rel), None)
    if decl is None:
        raise UserError(
            file_rel, 1, f"{parsed.chapter_rel} declares no file with this path"
        )

    expected = [r.id for r in chapter.file_plan(decl.name)]
    found = [r.id for r in parsed.regions]
    if found != expected:
        line = next(
            (
                r.line
                for r, e in zip(parsed.regions, expected, strict=False)
                if r.id != e
            ),
            parsed.regions[-1].line,
        )
        raise UserError(
            file_rel,
            line,
            f"damaged markers: the file has regions {', '.join(found)} but"
            f" {chapter.rel} makes it from {', '.join(expected)}; repair the markers,"
            " or `python -m tools tangle --force` to discard the file's edits",
        )

    taken: dict[str, str] = {}  # region id -> new text
    for region in parsed.regions:
        if not region.edited:
            continue
        source = chapter.regions[region.id]
        file_digest = fingerprint(region.text)
        chapter_changed = source.digest[:SHORT_HEX] != region.marker_hex
        if chapter_changed and source.digest != file_digest:
            raise UserError(
                file_rel,
                region.line,
                f"conflict in {region.id}: edited both here (now {short(file_digest)})"
                f" and in {chapter.rel}:{source.fence_line} (now"
                f" {short(source.digest)}) since it was tangled as"
                f" sha256:{region.marker_hex}…; keep one side by hand, then re-run",
            )
        if region.id in taken and taken[region.id] != region.text:
            raise UserError(
                file_rel,
                region.line,
                f"conflict in {region.id}: two different edits in one file",
            )
        if source.text != region.text:
            taken[region.id] = region.text

    return chapter, file_rel, parsed, taken


def stitch(root: Path, *file_paths: Path) -> list[str]:
    """Carry the files' edits into their chapter and re-tangle; returns the ids of the
    regions taken.

    Several files of one chapter are stitched together (each file's unstitched edits
    would otherwise block the other's re-tangle); two files that edit one region
    differently conflict.
    """
    root = root.resolve()
    chapter, stitched, taken, where = None, set(), {}, {}
    for file_path in file_paths:
        file_chapter, file_rel, parsed, file_taken = _edits(root, file_path)
        if chapter is not None and file_chapter.rel != chapter.rel:
            raise UserError(
                file_rel,
                1,
                f"is made from {file_chapter.rel}, not {chapter.rel}: "
                "stitch one chapter's files at a time",
            )
        chapter = file_chapter
        stitched.add(file_rel)
        for region_id, text in file_taken.items():
            if region_id in taken and taken[region_id] != text:
                raise UserError(
                    file_rel,
                    next(r.line for r in parsed.regions if r.id == region_id),
                    f"conflict in {region_id}: edited differently in"
                    f" {where[region_id][0]}",
                )
            taken[region_id] = text
            where[region_id] = (file_rel, parsed)
    chapter_path = root / chapter.rel
    lines = list(chapter.lines)
    newline = _line_end(lines)  # the chapter keeps its own line ends (CRLF stays CRLF)
    # Replace bottom-up so earlier line numbers stay valid; keep a blank line after the
    # options.
    for region_id in sorted(
        taken, key=lambda i: chapter.regions[i].body_start, reverse=True
    ):
        source = chapter.regions[region_id]
        keep_blank = (
            source.body_start < source.body_end and not lines[source.body_start].strip()
        )
        new_body = [
            line.removesuffix("\n") + newline
            for line in (["\n"] if keep_blank else [])
            + taken[region_id].splitlines(keepends=True)
        ]
        lines[source.body_start : source.body_end] = new_body

    transaction = Transaction(root)
    new_chapter_text = "".join(lines)
    transaction.write(Path(chapter.rel), new_chapter_text)
    # Re-tangle this chapter from the new text (in memory first), so every marker is
    # fresh.
    try:
        restitched = parse_chapter(chapter_path, root, text=new_chapter_text)
    except UserError as error:
        restitched, broken_by = None, error
    for region_id, text in taken.items():
        # Code can change how the chapter parses (a line of ``` closes the fence early,
        # a first line starting with ':' reads as an option): refuse rather than write a
        # different chapter.
        if (
            restitched is None
            or list(restitched.regions) != list(chapter.regions)
            or restitched.regions[region_id].text != text
        ):
            file_rel, parsed = where[region_id]
            raise UserError(
                file_rel,
                next(r.line for r in parsed.regions if r.id == region_id),
                f"{region_id}: this code cannot be stored in {chapter.rel} as is (it"
                " would end the fence or read as cell options); use a longer fence"
                " there, or change the first line"
                + (f" ({broken_by})" if restitched is None else ""),
            )
    for other_rel, content in planned_files(restitched).items():
        if other_rel not in stitched:
            guard_existing(root, other_rel, chapter.rel, content)
        transaction.write(Path(other_rel), content)
    transaction.commit()
    return sorted(taken)
