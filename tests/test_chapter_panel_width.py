"""Every line of every code panel fits the panel: at a 1280 px window a region panel shows
88 columns (book/_static/zero2robot.css sizes it so), so no region line may be longer.

The browser check of the rendered page lives with the playground's Chromium tests; this one
reads the chapters, so it names the chapter line to shorten.
"""

from pathlib import Path

import pytest

from tools.chapter import load_chapters

REPO = Path(__file__).resolve().parents[1]
PANEL_COLUMNS = 88
CHAPTERS = load_chapters(REPO)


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
        f"{chapter.rel}:{region.body_start + 1}: {region.id} line is {PANEL_COLUMNS + 4} columns"
    ]
