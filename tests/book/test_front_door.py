"""The site as a front door: the landing page and "Run it yourself", in real builds.

The repository's address comes from one setting, `zero2robot_published_repo` in
book/_config.yml: "Run it yourself" shows its clone command, the Colab button links to the
notebook in it, and the notebook's first cell clones it. Unset, the page says the repository is
not published yet and the build stays green. Two builds of the fixture book with the page in
its toc, shared with test_extension: conftest's `fixture_site` and `published_site`.
"""

import html
import re
from pathlib import Path

import yaml
from helpers import REPO_ROOT


def article(root: Path) -> str:
    page = (root / "_build" / "html" / "book" / "run-it-yourself.html").read_text()
    return page[page.index("<article") : page.index("</article>")]


def text_of(markup: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", markup))


def test_published_the_page_gives_the_clone_command_of_the_setting(published_site):
    text = article(published_site)
    clone = (
        "git clone --branch v1 https://github.com/octo-org/zero2robot.git zero2robot"
    )
    assert clone in text_of(text)
    assert 'href="https://github.com/octo-org/zero2robot"' in text
    assert "not published yet" not in text
    # the Colab button of the same build: test_extension's published test reads it


def test_unpublished_the_page_says_so_and_the_build_stays_green(fixture_site):
    text = article(fixture_site)
    assert "The repository is not published yet" in text
    assert "git clone" not in text and "github.com" not in text
    # the rest of the page still stands
    assert "source .venv/bin/activate" in text_of(text)
    assert "wall-clock · rendered from results/wallclock.csv" in text_of(text)


def test_the_landing_page_lists_every_chapter_of_the_toc_and_the_loop():
    intro = (REPO_ROOT / "book" / "intro.md").read_text()
    toc = yaml.safe_load((REPO_ROOT / "book" / "_toc.yml").read_text())
    files = [c["file"] for part in toc["parts"] for c in part["chapters"]]
    for file in files:
        if file.startswith("chapters/"):
            assert f"../{file}.md" in intro, f"book/intro.md does not list {file}"
    assert "demos → train → evaluate → export → browser" in intro
    assert "(run-it-yourself.md)" in intro
    assert "book/run-it-yourself" in files
