"""Chapter numbers named on the pages must be chapters the book holds, or say they are
planned by linking the plan; the plan links every written chapter."""

from pathlib import Path

import pytest
from helpers import REPO_ROOT

from tools.chapter import find_chapters, parse_chapter
from tools.chapter_refs import problems

FRONT = (
    "---\nkernelspec: {name: python3, display_name: Python 3, language: python}\n"
    "zero2robot:\n  slug: one\n---\n"
)
PLAN = """\
# The plan

- 1.1 [One](../chapters/p/ch1.1_one.md) (**written**).
- 1.2 Two (**planned**).
"""


def book(root: Path, prose: str, plan: str = PLAN, page: str = "") -> list:
    """A book at ROOT with chapter 1.1 (PROSE as its body), the plan and, if given,
    one more book page; returns its chapters."""
    path = root / "chapters" / "p" / "ch1.1_one.md"
    path.parent.mkdir(parents=True)
    path.write_text(f"{FRONT}# One\n\n{prose}\n", "utf-8")
    (root / "book").mkdir()
    (root / "book" / "plan.md").write_text(plan, "utf-8")
    if page:
        (root / "book" / "intro.md").write_text(page, "utf-8")
    return [parse_chapter(path, root)]


@pytest.mark.parametrize(
    "prose",
    [
        "As chapter 1.1 showed, and chapters 1.1 and 1.1 again.",
        "Chapter 1.2 will sample plans; it is planned ([plan](../../book/plan.md)).",
        "Chapter 1.2\nis planned, see\nthe [plan](../../book/plan.md).",
        "Nothing names a chapter; version 1.2 is a number, not a chapter.",
    ],
)
def test_held_chapters_and_planned_ones_that_link_the_plan_pass(tmp_path, prose):
    assert problems(tmp_path, book(tmp_path, prose)) == []


@pytest.mark.parametrize(
    ("prose", "line", "number"),
    [
        ("Chapter 1.3 samples plans.", 8, "1.3"),
        ("As chapters 1.1 and 1.2 show.", 8, "1.2"),
        ("One line.\nA second, naming chapter 2.1 at last.", 9, "2.1"),
        (
            "See the plan.\n\nChapter 1.2 comes next.",
            10,
            "1.2",
        ),  # a plan-less paragraph
    ],
)
def test_a_chapter_the_book_does_not_hold_is_named_by_file_and_line(
    tmp_path, prose, line, number
):
    (found,) = problems(tmp_path, book(tmp_path, prose))
    assert found.startswith(f"chapters/p/ch1.1_one.md:{line}: names chapter {number},")
    assert "book/plan.md" in found and "\n" not in found


def test_book_pages_are_read_too_but_not_the_plan_itself(tmp_path):
    chapters = book(tmp_path, "Plain.", page="# Intro\n\nStart with chapter 1.4.\n")
    (found,) = problems(tmp_path, chapters)
    assert found.startswith("book/intro.md:3: names chapter 1.4,")


def test_the_plan_must_link_every_written_chapter(tmp_path):
    chapters = book(tmp_path, "Plain.", plan="# The plan\n\n- 1.1 One (**planned**).\n")
    (found,) = problems(tmp_path, chapters)
    assert found.startswith(
        "book/plan.md: chapter 1.1 is written but the plan does not"
    )
    assert "../chapters/p/ch1.1_one.md" in found


def test_the_book_itself_names_only_chapters_it_holds():
    chapters = [parse_chapter(p, REPO_ROOT) for p in find_chapters(REPO_ROOT)]
    assert problems(REPO_ROOT, chapters) == []
