"""The site as a front door: the landing page and "Run it yourself", in real builds.

The repository's address comes from one setting, `zero2robot_published_repo` in
book/_config.yml: "Run it yourself" shows its clone command, the Colab button links to
the notebook in it, and the notebook's first cell clones it. Unset, the page says the
repository is not published yet and the build stays green. Built with the fixture book
(a few seconds each).
"""

import html
import re
import shutil
from pathlib import Path

import yaml
from helpers import REPO_ROOT, build, make_site, publish


def with_front_door(tmp_path: Path, repo: str | None) -> Path:
    """The fixture book with the real "Run it yourself" page in its toc, published as
    REPO."""
    root = make_site(tmp_path)
    shutil.copy(
        REPO_ROOT / "book" / "run-it-yourself.md", root / "book" / "run-it-yourself.md"
    )
    toc = root / "book" / "_toc.yml"
    toc.write_text(toc.read_text() + "chapters:\n  - file: book/run-it-yourself\n")
    # the page quotes the demo set chapter 1.1's `demos` run made
    demos = Path("results") / "ch1.1-bc" / "demos"
    shutil.copytree(REPO_ROOT / demos, root / demos)
    if repo:
        publish(root, repo, "v1")
    done = build(root)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return root


def article(root: Path) -> str:
    page = (root / "_build" / "html" / "book" / "run-it-yourself.html").read_text()
    return page[page.index("<article") : page.index("</article>")]


def text_of(markup: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", markup))


def test_published_the_page_gives_the_clone_command_of_the_setting(tmp_path):
    root = with_front_door(tmp_path, "octo-org/zero2robot")
    text = article(root)
    clone = (
        "git clone --branch v1 https://github.com/octo-org/zero2robot.git zero2robot"
    )
    assert clone in text_of(text)
    assert 'href="https://github.com/octo-org/zero2robot"' in text
    assert "not published yet" not in text
    colab = (root / "_build" / "html" / "chapters" / "demo.html").read_text()
    assert "github/octo-org/zero2robot/blob/v1/notebooks/ch0-demo.ipynb" in colab


def test_unpublished_the_page_says_so_and_the_build_stays_green(tmp_path):
    text = article(with_front_door(tmp_path, None))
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
