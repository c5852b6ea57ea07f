"""Every line of every code block fits its panel: at a 1280 px window a code panel shows
88 columns (book/_static/zero2robot.css sizes it so), so no region line, and no line of
a command a page shows (```bash blocks, exercise cards as rendered), may be longer. A
long command uses continuation lines (`\\`).

The browser check of the rendered page lives with the playground's Chromium tests; this
one reads the chapters, so it names the chapter line to shorten.
"""

from pathlib import Path

import pytest
from helpers import REPO_ROOT

from tools import page_commands
from tools.chapter import load_chapters
from tools.directives import shell_lines

PANEL_COLUMNS = 88
CHAPTERS = load_chapters(REPO_ROOT)


def long_lines(chapter) -> list[str]:
    """`chapter.md:LINE: FILE#NAME line is N columns` for each region line too wide."""
    return [
        f"{chapter.rel}:{index + 1}: {region.id} line is {len(text)} columns"
        for region in chapter.regions.values()
        for index in range(region.body_start, region.body_end)
        if len(text := chapter.lines[index].rstrip()) > PANEL_COLUMNS
    ]


@pytest.mark.parametrize("chapter", CHAPTERS, ids=[c.rel for c in CHAPTERS])
def test_every_region_line_fits_a_code_panel(chapter):
    assert long_lines(chapter) == []


def test_a_long_line_is_found_and_named():
    chapter = CHAPTERS[0]
    region = next(iter(chapter.regions.values()))
    kept = chapter.lines[region.body_start]
    chapter.lines[region.body_start] = "x = " + "1" * PANEL_COLUMNS + "\n"
    try:
        problems = long_lines(chapter)
    finally:
        chapter.lines[region.body_start] = kept
    assert problems == [
        f"{chapter.rel}:{region.body_start + 1}: {region.id} line is"
        f" {PANEL_COLUMNS + 4} columns"
    ]


def long_command_lines(root: Path) -> list[str]:
    """`page.md:LINE: command line is N columns` for each line of a shown command too
    wide."""
    return [
        f"{command.where}: command line is {len(line)} columns: {line[:40]}..."
        for page in page_commands.pages(root)
        for command in page_commands.commands(page, root)
        for line in command.lines
        if len(line.rstrip()) > PANEL_COLUMNS
    ]


def test_every_command_line_on_every_page_fits_a_code_panel():
    assert long_command_lines(REPO_ROOT) == []


def test_a_long_command_line_is_found_and_named(tmp_path):
    (tmp_path / "chapters").mkdir()
    (tmp_path / "book").mkdir()
    (tmp_path / "book" / "page.md").write_text(
        "```bash\npython " + "a" * 90 + ".py\n```\n"
    )
    assert long_command_lines(tmp_path) == [
        "book/page.md:2: command line is 100 columns: python " + "a" * 33 + "..."
    ]


def test_an_exercise_command_renders_in_lines_that_fit_and_read_as_one_command():
    import shlex

    command = (
        "python curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/"
        "ex1_bughunt_normalize_twice.py --smoke --seed 0 --no-rerun --out outputs/x"
    )
    shown = shell_lines(command)
    assert max(map(len, shown.splitlines())) <= PANEL_COLUMNS and "\n" in shown
    assert shlex.split(shown.replace("\\\n", "")) == command.split()  # as bash reads it
    assert all("--seed 0" in line for line in shown.splitlines() if "--seed" in line)
