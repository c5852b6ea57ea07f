"""The gate over the real repo: tangled files and notebooks up to date, a fresh build of
the real book with warnings as errors, and the drift checker over that build.

One build per session, made with the Makefile's own `book:` command line, except that
`--path-output` points into a temp dir: the developer's _build is never touched, and the test
proves the build writes nothing into the checkout.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tools import book_build
from tools.chapter import load_chapters
from tools.check import page_path, read_page
from tools.fingerprint import fingerprint, short

REPO = Path(__file__).parents[1]
VENV_BIN = Path(sys.executable).parent


def tools(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tools", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )


def makefile_book_command(output: Path) -> list[str]:
    """The `make book` recipe's jupyter-book command, writing to OUTPUT instead of the checkout."""
    command = book_build.makefile_book_command(REPO, output)
    assert {"-W", "-n", "--keep-going"} <= set(command), "make book must treat warnings as errors"
    return command


def git_status() -> set[str] | None:
    """Every path git reports as changed, untracked or ignored (None outside a git checkout)."""
    done = subprocess.run(
        ["git", "status", "--porcelain", "--ignored"], cwd=REPO, capture_output=True, text=True
    )
    return set(done.stdout.splitlines()) if done.returncode == 0 else None


@pytest.fixture(scope="session")
def build(tmp_path_factory):
    output = tmp_path_factory.mktemp("real-book")
    before = git_status()
    # No bytecode from the build's imports of tools/ and book/_ext (a git-ignored cache anyway),
    # so that anything new in `git status --ignored` is something the build itself wrote.
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    done = subprocess.run(
        makefile_book_command(output),
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return {
        "done": done,
        "html": output / "_build" / "html",
        "before": before,
        "after": git_status(),
    }


@pytest.fixture(scope="session")
def html(build) -> Path:
    done = build["done"]
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return build["html"]


def test_tangled_files_are_up_to_date():
    done = tools("tangle", "--check")
    assert done.returncode == 0, done.stderr


def test_notebooks_are_up_to_date():
    done = tools("notebooks", "--check")
    assert done.returncode == 0, done.stderr


def test_the_real_book_builds_with_warnings_as_errors(html):
    assert (html / "index.html").is_file()


def test_the_drift_checker_passes_over_the_fresh_build(html):
    done = tools("check", "--html", str(html))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "pages" in done.stdout  # it really read the built pages


def test_every_chapter_page_shows_every_region_of_its_tangled_files_with_its_fingerprint(html):
    for chapter in load_chapters(REPO):
        page = page_path(html, chapter)
        assert page.is_file(), f"{chapter.rel} has no page in the build (is it in book/_toc.yml?)"
        panels, colophon = read_page(page.read_text(encoding="utf-8"))
        shown = {panel.region: panel for panel in panels}
        expected = {
            region.id: region for name in chapter.files for region in chapter.file_plan(name)
        }
        assert set(shown) == set(expected) == set(chapter.regions), chapter.rel
        for region_id, region in expected.items():
            assert fingerprint(shown[region_id].code) == region.digest, region_id
            assert shown[region_id].shown == short(region.digest), region_id
        assert dict(colophon) == {r.id: short(r.digest) for r in chapter.regions.values()}, (
            chapter.rel
        )


def test_the_build_writes_nothing_into_the_checkout(build):
    if build["before"] is None:
        pytest.skip("not a git checkout")
    new = build["after"] - build["before"]
    assert not new, f"the book build wrote into the checkout: {sorted(new)}"
