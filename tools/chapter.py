"""The one region parser: a MyST chapter -> its declared files and its named code
regions.

Syntax: tools/README.md. Fences are found with markdown-it-py (the parser myst-parser
and jupytext use), so nesting and fence lengths follow CommonMark exactly; the option
block of a `{code-cell}` is YAML, parsed the way jupytext parses it.
"""

import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from tools.errors import UserError, UserErrors, read_text
from tools.fences import MARKDOWN, check_fences
from tools.fingerprint import fingerprint, normalize
from tools.front_matter import (
    FileDecl,
    parse_files,
    parse_runs,
    parse_slug,
    read_front_matter,
    run_file,
    slug_line,
    zero2robot_meta,
)

REGION_ID = re.compile(r"^(?P<file>[A-Za-z0-9_.\-]+)#(?P<name>[A-Za-z0-9_\-]+)$")
# Line ends exactly as markdown-it counts them (\r\n, \r or \n). str.splitlines() would
# also split at form feeds and U+2028, and every line number after one would be off.
_LINE = re.compile(r"[^\r\n]*(?:\r\n|\r|\n)|[^\r\n]+\Z")


@dataclass
class Region:
    file: str  # short file name, e.g. "bc.py"
    name: str  # e.g. "setup"
    text: str  # normalized body
    lead: str | None
    fence_line: int  # 1-based line of the opening fence
    body_start: int  # 0-based index of the first body line (after options)
    body_end: int  # 0-based index of the closing fence line (exclusive end of body)

    @property
    def id(self) -> str:
        return f"{self.file}#{self.name}"

    @property
    def digest(self) -> str:
        return fingerprint(self.text)


@dataclass
class Chapter:
    path: Path  # absolute
    rel: str  # repo-relative POSIX path
    slug: str | None
    files: dict[str, FileDecl]
    regions: dict[str, Region]  # by id, in chapter order
    runs: dict
    lines: list[str]  # the source, split with line ends kept
    slug_line: int = 1  # the front-matter line of `zero2robot.slug`

    @property
    def root(self) -> Path:
        """The repo the chapter is in (its path minus its repo-relative path)."""
        return self.path.parents[len(Path(self.rel).parts) - 1]

    def regions_of(self, file: str) -> list[Region]:
        return [r for r in self.regions.values() if r.file == file]

    def file_plan(self, file: str) -> list[Region]:
        """The regions a tangled file is made of, in file order (noweb-style reuse
        resolved)."""
        return _resolve_plan(self, self.files[file])


BOM = "\ufeff"


def _is_chapter(rel: str) -> bool:
    """A chapter (under chapters/), as opposed to a book page (book/*.md)."""
    return rel.startswith("chapters/")


def find_chapters(root: Path) -> list[Path]:
    # a folder named x.md is no chapter
    return sorted(p for p in (root / "chapters").rglob("*.md") if p.is_file())


def find_book_pages(root: Path) -> list[Path]:
    """The book's own pages (book/*.md: the intro, "Run it yourself", ...): read with
    the chapter parser, they hold results references and directives but no regions."""
    return sorted(p for p in (root / "book").glob("*.md") if p.is_file())


def load_book_pages(root: Path) -> list[Chapter]:
    """Parse every book page; report the errors of all pages at once."""
    pages, errors = [], []
    for path in find_book_pages(root):
        try:
            pages.append(parse_chapter(path, root))
        except UserError as error:
            errors.append(error)
    if errors:
        raise UserErrors(errors)
    return pages


def parse_chapter(path: Path, root: Path, text: str | None = None) -> Chapter:
    """Parse one chapter (from disk, or `text` for it). Raises UserError (`file:LINE:
    message`)."""
    # a link out of the repo: its files name no repo path
    if not path.resolve().is_relative_to(root.resolve()):
        raise UserError(
            _unresolved_rel(path, root),
            None,
            "is a link to a file outside the repo; a chapter must live in the repo"
            " (copy it in)",
        )
    path = path.resolve()
    rel = _rel(path, root)
    if text is None:
        text = read_text(path, rel)
    if text.startswith(BOM):
        # markdown-it, jupytext and the tangler would all miss the front matter behind
        # it (and report its regions as belonging to undeclared files)
        raise UserError(
            rel,
            1,
            "starts with a UTF-8 byte-order mark (BOM), which hides the front matter;"
            " save the file as UTF-8 without a BOM",
        )
    lines = split_lines(text)
    tokens = MARKDOWN.parse(text)

    front, front_nodes = read_front_matter(tokens, rel)
    meta = zero2robot_meta(front, front_nodes, rel, chapter=_is_chapter(rel))
    files = parse_files(meta.get("files") or {}, front_nodes, rel, root)

    regions: dict[str, Region] = {}
    for token in tokens:
        if token.type in ("fence", "colon_fence"):
            _check_terminated(token, lines, rel)
    check_fences(text, rel, tokens=tokens)
    for token in tokens:
        if token.type not in ("fence", "colon_fence"):
            continue
        is_code_cell = token.info.strip().split(" ")[0] == "{code-cell}"
        if token.type == "colon_fence" or token.level > 0:
            if re.search(
                r"^\s*(`{3,}|~{3,})\{code-cell\}[^\n]*\n(\s*:[^\n]*\n)*\s*:region:",
                token.content,
                re.M,
            ) or (is_code_cell and ":region:" in token.content):
                raise UserError(
                    rel,
                    token.map[0] + 1,
                    "a region cell must sit at the top level of the page "
                    "(not inside a list, quote or directive)",
                )
            continue
        if not is_code_cell:
            continue
        region = _parse_region_cell(token, lines, rel, files)
        if region is None:
            continue
        if region.id in regions:
            first = regions[region.id].fence_line
            raise UserError(
                rel,
                region.fence_line,
                f"duplicate region {region.id} (first defined at line {first})",
            )
        regions[region.id] = region

    runs = parse_runs(meta.get("runs") or {}, front_nodes, rel, files, root)
    slug = parse_slug(meta, front_nodes, rel)
    chapter = Chapter(
        path, rel, slug, files, regions, runs, lines, slug_line(front_nodes)
    )
    for decl in files.values():
        # validates every reference now, before anything is written
        _resolve_plan(chapter, decl)
    return chapter


def split_lines(text: str) -> list[str]:
    """The text's lines with their line ends kept, numbered the way the markdown parser
    numbers them."""
    return _LINE.findall(text)


def _unresolved_rel(path: Path, root: Path) -> str:
    try:
        return path.absolute().relative_to(root.absolute()).as_posix()
    except ValueError:
        return str(path)


def _rel(path: Path, root: Path) -> str:
    try:
        return path.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return str(path)


def _check_terminated(token, lines: list[str], rel: str) -> None:
    close = token.map[1] - 1
    marker = token.markup
    closing = (
        lines[close].strip() if close > token.map[0] and close < len(lines) else ""
    )
    if not (closing and set(closing) == {marker[0]} and len(closing) >= len(marker)):
        raise UserError(
            rel,
            token.map[0] + 1,
            f"unterminated fence: `{marker}` opened here is never closed",
        )


def _parse_region_cell(
    token, lines: list[str], rel: str, files: dict[str, FileDecl]
) -> Region | None:
    start = token.map[0] + 1  # first line inside the fence
    end = token.map[1] - 1  # the closing fence line
    options, body_start = _cell_options(lines, start, end, rel)
    if "region" not in options:
        return None
    region_id = options["region"]
    match = REGION_ID.match(str(region_id))
    if not match:
        raise UserError(
            rel,
            token.map[0] + 1,
            f"bad region id {region_id!r}: expected FILE#NAME, e.g. bc.py#setup",
        )
    if match["file"] not in files:
        declared = ", ".join(files) or "none"
        raise UserError(
            rel,
            token.map[0] + 1,
            f"region {region_id} belongs to undeclared file {match['file']!r} "
            f"(declared in front matter zero2robot.files: {declared})",
        )
    lead = options.get("lead")
    if lead is not None and not isinstance(lead, str):
        raise UserError(
            rel,
            token.map[0] + 1,
            f"region {region_id}: `:lead:` must be a sentence (quote it if it contains"
            " ': ')",
        )
    _refuse_fence_lines(lines, body_start, end, rel, region_id, token.markup)
    text = normalize("".join(lines[body_start:end]))
    if not text:
        raise UserError(rel, token.map[0] + 1, f"region {region_id} is empty")
    return Region(
        match["file"], match["name"], text, lead, token.map[0] + 1, body_start, end
    )


def _refuse_fence_lines(
    lines: list[str], start: int, end: int, rel: str, region_id: str, marker: str
) -> None:
    """A region never holds a line that could be its own fence (MARKER's character, at
    least as many): one there means its closing fence went missing (deleted, or indented
    with a tab so it no longer closes), and the prose and fences after it became code. A
    longer fence may hold a shorter one.
    """
    fence_line = re.compile(rf"^[ \t]*{re.escape(marker[0])}{{{len(marker)},}}")
    for index in range(start, end):
        if fence_line.match(lines[index]):
            raise UserError(
                rel,
                index + 1,
                f"region {region_id} contains a fence line ({lines[index].strip()!r}):"
                " is the fence that should close it above missing, or indented? (code"
                " that needs such a line cannot be a region)",
            )


def _cell_options(lines: list[str], start: int, end: int, rel: str) -> tuple[dict, int]:
    """The cell's option block (`:key: value` lines or a `---` YAML block) and where the
    body starts."""
    index = start
    if index < end and lines[index].strip() == "---":
        close = next(
            (i for i in range(index + 1, end) if lines[i].strip().startswith("---")),
            None,
        )
        if close is None:
            raise UserError(
                rel, index + 1, "cell options block opened with `---` is never closed"
            )
        block, index = "".join(lines[index + 1 : close]), close + 1
    else:
        option_lines = []
        while index < end and lines[index].lstrip().startswith(":"):
            option_lines.append(lines[index].lstrip()[1:])
            index += 1
        block = "".join(option_lines)
    try:
        options = yaml.safe_load(block) or {} if block.strip() else {}
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        line = start + 1 + (mark.line if mark else 0)
        problem = getattr(error, "problem", None) or "invalid YAML"
        raise UserError(
            rel,
            line,
            f"cell options are YAML and this is not ({problem}); quote a value that"
            " contains ': '",
        ) from None
    if not isinstance(options, dict):
        raise UserError(rel, start + 1, "cell options must be `:key: value` lines")
    return options, index


def run_script(chapter: Chapter, name: str) -> str:
    """Repo path of run NAME's script (validated when the chapter was parsed)."""
    return run_file(
        chapter.runs[name]["script"], chapter.files, chapter.root, chapter.rel, 0, ""
    )


def run_uses(chapter: Chapter, name: str) -> list[str]:
    """Repo paths of the scripts run NAME starts as subprocesses (its `uses:`)."""
    return [
        run_file(u, chapter.files, chapter.root, chapter.rel, 0, "")
        for u in chapter.runs[name].get("uses", [])
    ]


def _resolve_plan(chapter: Chapter, decl: FileDecl) -> list[Region]:
    own = {r.name: r for r in chapter.regions_of(decl.name)}
    rel = chapter.rel
    if decl.base is None:
        if not own:
            raise UserError(
                rel, decl.line, f"file {decl.name} is declared but has no regions"
            )
        return list(own.values())
    base = {r.name: r for r in chapter.regions_of(decl.base)}
    if decl.order is None:
        for region in own.values():
            if region.name not in base:
                raise UserError(
                    rel,
                    region.fence_line,
                    f"{region.id} replaces no region of {decl.base}; to add it, "
                    f"list {decl.name}'s order under `regions:` in the front matter",
                )
        return [own.get(name, region) for name, region in base.items()]
    plan, used = [], set()
    for i, entry in enumerate(decl.order):
        line = decl.order_lines[i] if i < len(decl.order_lines) else decl.line
        match = REGION_ID.match(entry)
        if match:
            if entry not in chapter.regions:
                raise UserError(
                    rel, line, f"file {decl.name}: reference to missing region {entry}"
                )
            region = chapter.regions[entry]
        elif entry in own:
            region = own[entry]
        elif entry in base:
            region = base[entry]
        else:
            raise UserError(
                rel,
                line,
                f"file {decl.name}: reference to missing region {entry} "
                f"(neither {decl.name}#{entry} nor {decl.base}#{entry} exists)",
            )
        if region.id in used:
            raise UserError(
                rel, line, f"file {decl.name}: region {region.id} listed twice"
            )
        used.add(region.id)
        plan.append(region)
    for region in own.values():
        if region.id not in used:
            raise UserError(
                rel,
                region.fence_line,
                f"{region.id} is not in {decl.name}'s `regions:` list",
            )
    return plan


def load_chapters(root: Path) -> list[Chapter]:
    """Parse every chapter; report the errors of all chapters at once."""
    chapters, errors = [], []
    for path in find_chapters(root):
        try:
            chapters.append(parse_chapter(path, root))
        except UserError as error:
            errors.append(error)
    first = {}  # slug -> the chapter that declares it first
    for chapter in chapters:
        if chapter.slug is None:
            continue
        if chapter.slug in first:
            other = first[chapter.slug]
            errors.append(
                UserError(
                    chapter.rel,
                    chapter.slug_line,
                    f"duplicate slug {chapter.slug!r}: {other.rel}:{other.slug_line}"
                    " declares it too, and a slug names one chapter's results/<slug>/"
                    " and notebooks/<slug>.ipynb; give each chapter its own",
                )
            )
        else:
            first[chapter.slug] = chapter
    if errors:
        raise UserErrors(errors)
    return chapters
