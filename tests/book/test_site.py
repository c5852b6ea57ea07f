"""The gate over the real repo: tangled files and notebooks up to date, a fresh build of
the real book with warnings as errors, and the drift checker over that build.

One build per session, made with `tools book`'s own command line (what `make book`
runs), except that `--path-output` points into a temp dir: the developer's _build is
never touched, and the test proves the build writes nothing into the checkout.
"""

import gzip
import json
import os
import re
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest
from helpers import REPO_ROOT, linked_copy, new_failures, replace

from tools import book_build, built_page, site_files
from tools.chapter import load_chapters, parse_chapter
from tools.check import page_path, read_page
from tools.fingerprint import fingerprint, short

pytestmark = pytest.mark.slow  # builds the real book

VENV_BIN = Path(sys.executable).parent


def tools(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tools", *args],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def book_command(output: Path) -> list[str]:
    """`tools book`'s (so `make book`'s) jupyter-book command, writing to OUTPUT instead
    of the checkout."""
    command = book_build.book_command(output)
    assert {"-W", "-n", "--keep-going"} <= set(command), (
        "make book must treat warnings as errors"
    )
    return command


def git_status() -> set[str] | None:
    """Every path git reports as changed, untracked or ignored (None outside a git
    checkout)."""
    done = subprocess.run(
        ["git", "status", "--porcelain", "--ignored"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
    )
    return set(done.stdout.splitlines()) if done.returncode == 0 else None


@pytest.fixture(scope="session")
def build(tmp_path_factory):
    output = tmp_path_factory.mktemp("real-book")
    before = git_status()
    # No bytecode from the build's imports of tools/ and book/_ext (a git-ignored cache
    # anyway), so that anything new in `git status --ignored` is something the build
    # itself wrote.
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    done = subprocess.run(
        book_command(output),
        cwd=REPO_ROOT,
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


def test_every_chapter_page_shows_every_region_of_its_tangled_files_with_its_fingerprint(
    html,
):
    for chapter in load_chapters(REPO_ROOT):
        page = page_path(html, chapter)
        assert page.is_file(), (
            f"{chapter.rel} has no page in the build (is it in book/_toc.yml?)"
        )
        panels, colophon = read_page(page.read_text(encoding="utf-8"))
        shown = {panel.region: panel for panel in panels}
        expected = {
            region.id: region
            for name in chapter.files
            for region in chapter.file_plan(name)
        }
        assert set(shown) == set(expected) == set(chapter.regions), chapter.rel
        for region_id, region in expected.items():
            assert fingerprint(shown[region_id].code) == region.digest, region_id
            assert shown[region_id].shown == short(region.digest), region_id
        assert dict(colophon) == {
            r.id: short(r.digest) for r in chapter.regions.values()
        }, chapter.rel


def test_the_sites_own_files_hold_no_absolute_path(html):
    # What the build derives from this repo (pages, the playground's policy, config and
    # model); vendored builds (onnxruntime-web, MuJoCo) are npm's files, served as
    # published.
    needles = (str(REPO_ROOT.resolve()).encode(), sys.prefix.encode(), b"site-packages")
    ours = [p for p in html.rglob("*") if p.is_file() and "vendor" not in p.parts]
    ours = [p for p in ours if p.suffix in {".html", ".onnx", ".json", ".xml", ".svg"}]
    assert any(p.suffix == ".onnx" for p in ours)
    found = [
        f"{p.relative_to(html)}: {n.decode()}"
        for p in ours
        for n in needles
        if n in p.read_bytes()
    ]
    assert found == []


def test_the_largest_assets_have_their_gz_beside_them(html):
    """book/_ext/precompress.py over the real site: the ten largest files of a type
    that compresses (the wasm builds, the chapter pages, the theme's scripts) each have
    a level-9 `.gz` beside them that unpacks to them; check_copies agrees."""
    files = [
        p
        for p in html.rglob("*")
        if p.is_file() and p.suffix in {".wasm", ".js", ".mjs", ".css", ".html"}
    ]
    largest = sorted(files, key=lambda p: p.stat().st_size, reverse=True)[:10]
    names = [p.name for p in largest]
    assert {"mujoco.wasm", "ort-wasm-simd-threaded.wasm"} <= set(names), names
    for path in largest:
        copy = path.with_name(path.name + ".gz")
        assert copy.is_file(), path.relative_to(html)
        assert gzip.decompress(copy.read_bytes()) == path.read_bytes(), path
        assert copy.stat().st_size <= 0.9 * path.stat().st_size, path
    wasm = html / "_static" / "playground" / "vendor" / "mujoco.wasm.gz"
    assert wasm.stat().st_size < wasm.with_suffix("").stat().st_size / 2
    assert site_files.check_copies(REPO_ROOT, html) == []


def test_the_playground_button_says_what_a_host_serving_the_copies_sends(
    html, real_chapter
):
    """Chapter 1.1's Start label is the sum of what Start fetches, each file as its
    smallest shipped copy (or whole where it has none); the raw sum is kept too."""
    page = built_page.page_path(html, real_chapter).read_text(encoding="utf-8")
    found = re.search(r'data-sent-bytes="(\d+)" data-raw-bytes="(\d+)"', page)
    sent, raw = int(found[1]), int(found[2])
    static = html / "_static" / "playground"
    vendor = site_files._extension(REPO_ROOT).playground_assets.VENDOR
    fetched = [static / "vendor" / name for name in vendor] + [
        static / "pusht.xml",
        static / real_chapter.slug / "config.json",
        static / real_chapter.slug / "policy.onnx",
    ]

    def shipped(path: Path) -> int:
        copies = [path.with_name(path.name + s) for s in (".gz", ".br")]
        return min(p.stat().st_size for p in [path, *copies] if p.is_file())

    assert raw == sum(p.stat().st_size for p in fetched)
    assert sent == sum(shipped(p) for p in fetched) and sent < raw / 3
    assert f"Start the live playground ({sent / 1e6:.1f} MB)</button>" in page


def test_the_build_writes_nothing_into_the_checkout(build):
    if build["before"] is None:
        pytest.skip("not a git checkout")
    new = build["after"] - build["before"]
    assert not new, f"the book build wrote into the checkout: {sorted(new)}"


def test_the_site_serves_its_commit_as_an_archive_and_each_chapter_s_notebook(html):
    if git_status() is None:
        pytest.skip("not a git checkout: the build makes no archive")
    archive = html / "_downloads" / "zero2robot-code.tar.gz"
    with tarfile.open(archive) as tar:
        served = {m.name for m in tar.getmembers() if m.isfile()}
    tracked = subprocess.run(
        ["git", "-C", str(REPO_ROOT), "ls-tree", "-r", "--name-only", "HEAD"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert served == {f"zero2robot/{name}" for name in tracked}
    assert "zero2robot/results/ch1.1-bc/default/metrics.json" in served
    assert not any("/.venv/" in name or "/outputs/" in name for name in served)
    getting = (html / "book" / "run-it-yourself.html").read_text()
    assert 'href="../_downloads/zero2robot-code.tar.gz"' in getting
    for chapter in load_chapters(REPO_ROOT):
        page = page_path(html, chapter)
        text = page.read_text()
        links = re.findall(r'href="([^"]+)"', text)
        notebook = [link for link in links if link.endswith(f"/{chapter.slug}.ipynb")]
        assert len(notebook) == 1, f"{page}: no download of its notebook"
        target = (page.parent / notebook[0]).resolve()
        assert (
            target.read_bytes()
            == (REPO_ROOT / "notebooks" / f"{chapter.slug}.ipynb").read_bytes()
        )
        code = [link for link in links if link.endswith("zero2robot-code.tar.gz")]
        assert code and (page.parent / code[0]).resolve() == archive.resolve()


def test_the_unpacked_archive_passes_the_drift_checker(html, tmp_path):
    if git_status() is None:
        pytest.skip("not a git checkout: the build makes no archive")
    with tarfile.open(html / "_downloads" / "zero2robot-code.tar.gz") as tar:
        tar.extractall(tmp_path, filter="data")
    proc = tools("--root", str(tmp_path / "zero2robot"), "check")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "agree" in proc.stdout


# --- check --html: everything derived that the site serves is what the build makes now
# ------- Each test edits one thing in a hard-linked copy of the session's build and
# requires a failure, naming it, that the untouched build does not have: none depends on
# the committed numbers.


def swap_headers(text: str) -> str:
    table = next(
        m.start()
        for m in re.finditer("z2r-results-table", text)
        if len(re.findall("<th", text[m.start() : text.index("</thead>", m.start())]))
        >= 3
    )
    heads = list(re.finditer(r"<th\b[^>]*>(.*?)</th>", text[table:], re.S))[1:3]
    first, second = (table + m.start(1) for m in heads)
    a, b = (m.group(1) for m in heads)
    return (
        text[:first] + b + text[first + len(a) : second] + a + text[second + len(b) :]
    )


@pytest.fixture(scope="module")
def real_chapter():
    return parse_chapter(REPO_ROOT / "chapters/phase1_imitation/ch1.1_bc.md", REPO_ROOT)


@pytest.fixture
def real_copy(html, tmp_path):
    return linked_copy(html, tmp_path / "html")


def real_new(html, real_chapter, real_copy) -> list[str]:
    return new_failures(REPO_ROOT, real_chapter, html, real_copy)


def edit_real_page(real_chapter, real_copy, change):
    page = built_page.page_path(real_copy, real_chapter)
    text = page.read_text()
    changed = change(text)
    assert changed != text, "the edit found nothing to change"
    replace(page, changed)


def test_a_claim_sentence_reversed_on_the_page_is_caught(html, real_chapter, real_copy):
    from tools import directives

    _, _, sentence = next(
        directives.claims("".join(real_chapter.lines), real_chapter.rel)
    )
    words = sentence.split()
    word = next(w for w in words[1:] if w.isalpha() and len(w) > 3)

    def reverse(text):  # the word, in the first claim's box, becomes "not"
        at = text.index(word, text.index('class="z2r-claim'))
        return text[:at] + "not" + text[at + len(word) :]

    edit_real_page(real_chapter, real_copy, reverse)
    failures = real_new(html, real_chapter, real_copy)
    assert any("is not shown whole" in f for f in failures), failures


def test_results_table_headers_swapped_on_the_real_page_are_caught(
    html, real_chapter, real_copy
):
    edit_real_page(real_chapter, real_copy, swap_headers)
    failures = real_new(html, real_chapter, real_copy)
    assert any("the results table at" in f for f in failures), failures


def test_text_inside_a_plot_svg_edited_is_caught(html, real_chapter, real_copy):
    def change(text):
        plot = text.index('class="z2r-plot')
        label = re.search(r"(<text[^>]*>)([^<]+)(</text>)", text[plot:])
        at = plot + label.start(2)
        return text[:at] + "9" + text[at:]

    edit_real_page(real_chapter, real_copy, change)
    failures = real_new(html, real_chapter, real_copy)
    assert any("differs from what its results draw now" in f for f in failures), (
        failures
    )


@pytest.mark.parametrize("where", ["z2r-pg-status", "z2r-pg-poster"])
def test_the_success_rate_or_caption_of_the_playground_changed_is_caught(
    html,
    real_chapter,
    real_copy,
    where,
):
    def change(text):
        at = text.index(f'class="{where}"')
        number = re.search(r"\d+", text[at + len(where) + 8 :])
        start = at + len(where) + 8 + number.start()
        return (
            text[:start]
            + str(int(number.group()) + 1)
            + text[start + len(number.group()) :]
        )

    edit_real_page(real_chapter, real_copy, change)
    failures = real_new(html, real_chapter, real_copy)
    assert any("the playground at" in f for f in failures), failures


def test_a_served_file_changed_is_caught(html, real_chapter, real_copy):
    static = real_copy / "_static" / "playground"
    slug = real_chapter.slug
    config = json.loads((static / slug / "config.json").read_text())
    config["env"]["max_steps"] = 5
    replace(static / slug / "config.json", json.dumps(config, indent=1))
    policy = (static / slug / "policy.onnx").read_bytes()
    replace(static / slug / "policy.onnx", policy[:-1] + bytes([policy[-1] ^ 1]))
    replace(
        static / "pusht.xml",
        (static / "pusht.xml").read_text().replace("<mujoco", "<mujoco ", 1),
    )
    replace(static / "playground.js", (static / "playground.js").read_text() + "\n")
    css = next((real_copy / "_static").glob("zero2robot.css"))
    replace(css, css.read_text() + "\n/* edited */\n")
    failures = real_new(html, real_chapter, real_copy)
    for name in [
        "config.json",
        "policy.onnx",
        "pusht.xml",
        "playground.js",
        "zero2robot.css",
    ]:
        assert any(name in f for f in failures), (name, failures)
