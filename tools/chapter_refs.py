"""Chapter numbers named on the pages, against the chapters the book holds.

A page that says "chapter 1.3" promises the reader a chapter. Every number named on a
chapter or a book page (book/*.md) must be a chapter the book holds (a file
chapters/**/chN.M_*.md, which the table of contents lists), or be named in a paragraph
that links the plan of the book (book/plan.md), which says what is written and what is
planned. The plan page itself lists every chapter, and must link each written one.
"""

import re
from pathlib import Path

from tools.chapter import Chapter

MENTION = re.compile(
    r"\b[Cc]hapters?\s+(?P<numbers>\d+\.\d+(?:(?:\s*,\s*|\s+(?:and|or|to)\s+)\d+\.\d+)*)"
)
NUMBER = re.compile(r"\d+\.\d+")
HELD = re.compile(r"^ch(?P<number>\d+\.\d+)_")
PLAN = Path("book/plan.md")


def held_numbers(chapters: list[Chapter]) -> dict[str, Chapter]:
    """{"1.1": chapter, ...}: the numbers in the chapters' file names."""
    found = {}
    for chapter in chapters:
        match = HELD.match(chapter.path.name)
        if match:
            found[match["number"]] = chapter
    return found


def problems(root: Path, chapters: list[Chapter]) -> list[str]:
    """One line per chapter number named where the book does not hold it, and per
    written chapter the plan does not link."""
    held = held_numbers(chapters)
    pages = [(c.rel, "".join(c.lines)) for c in chapters]  # lines keep their ends
    for page in sorted((root / "book").glob("*.md")):
        if page.name != PLAN.name:
            rel = page.relative_to(root).as_posix()
            pages.append((rel, page.read_text(encoding="utf-8")))
    found = []
    for rel, text in pages:
        for line, paragraph in _paragraphs(text):
            if PLAN.name in paragraph:
                continue  # it says where the plan is
            for mention in MENTION.finditer(paragraph):
                for number in NUMBER.findall(mention["numbers"]):
                    if number not in held:
                        at = line + paragraph[: mention.start()].count("\n")
                        found.append(
                            f"{rel}:{at}: names chapter {number}, which the book does"
                            " not hold; fix: link the plan (book/plan.md) in that"
                            " paragraph, saying it is planned, or name another chapter"
                        )
    plan = root / PLAN
    if plan.is_file() and held:
        text = plan.read_text(encoding="utf-8")
        for number, chapter in sorted(held.items()):
            target = f"../{chapter.rel}"
            if target not in text:
                found.append(
                    f"{PLAN}: chapter {number} is written but the plan does not link it"
                    f" ({target}); fix: mark it written and link it"
                )
    return found


def _paragraphs(text: str):
    """(first line number, text) of each run of non-blank lines."""
    start, block = None, []
    for number, line in enumerate(text.split("\n"), start=1):
        if line.strip():
            start = number if start is None else start
            block.append(line)
        elif block:
            yield start, "\n".join(block)
            start, block = None, []
    if block:
        yield start, "\n".join(block)
