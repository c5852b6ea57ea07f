"""A real jupyter-book build of the fixture chapter, read back from its HTML.

One build per session (a few seconds), made exactly as `make book` builds the real site:
the repo's own book/_config.yml, book/_ext and book/_static, from the (copied) repo
root. And the fingerprint of the extension's own code, which makes an incremental build
re-read every page once that code changed.
"""

import gzip
import html
import re
import shutil
import sys
from pathlib import Path
from unittest import mock

import pytest
from helpers import (
    MINIREPO,
    REPO_ROOT,
    build,
    linked_copy,
    make_site,
    new_failures,
    page_failures,
    publish,
    replace,
)

from tools import built_page, site_files
from tools.chapter import parse_chapter
from tools.check import check, page_path, read_page
from tools.fingerprint import fingerprint, short


@pytest.fixture(scope="session")
def site(tmp_path_factory) -> Path:
    root = make_site(tmp_path_factory.mktemp("book"))
    done = build(root)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return root


@pytest.fixture(scope="session")
def chapter(site):
    return parse_chapter(site / "chapters" / "demo.md", site)


@pytest.fixture(scope="session")
def page_html(site, chapter) -> str:
    return page_path(site / "_build" / "html", chapter).read_text()


def test_the_site_builds_with_warnings_as_errors(site):
    assert (site / "_build" / "html" / "index.html").is_file()


def test_every_region_is_shown_with_its_fingerprint_read_back_from_the_html(
    page_html, chapter
):
    panels = {p.region: p for p in read_page(page_html)[0]}
    assert list(panels) == list(chapter.regions)
    for region_id, region in chapter.regions.items():
        assert fingerprint(panels[region_id].code) == region.digest
        assert panels[region_id].shown == short(region.digest)


def test_panel_header_shows_the_region_id_and_the_short_fingerprint(page_html, chapter):
    digest = chapter.regions["hello.py#model"].digest
    assert re.search(
        r'<span class="z2r-region-name">hello.py#model</span>'
        rf'<span class="z2r-fingerprint">sha256:{digest[:10]}…</span>',
        page_html,
    )


def test_the_lead_sentence_sits_in_its_panel(page_html):
    assert (
        '<p class="z2r-lead">One thing to look for: the seed flag flows everywhere.</p>'
        in page_html
    )


def test_region_code_is_highlighted_and_escaped(page_html):
    panel = page_html[page_html.index('id="region-hello-py-model"') :]
    assert '<div class="highlight-python notranslate">' in panel[:600]
    assert "&lt; 2 &amp;&amp; 3 &gt; 2" in panel


def test_the_colophon_lists_every_region_with_its_fingerprint(page_html, chapter):
    colophon = read_page(page_html)[1]
    assert colophon == [(r.id, short(r.digest)) for r in chapter.regions.values()]


def test_results_render_from_metrics_json(page_html):
    assert 'success rate of <span class="z2r-result">60%</span>' in page_html
    # the table, formatted .4f
    assert '<span class="z2r-result">0.0123</span>' in page_html


def test_wallclock_shows_measured_and_pending_tiers(page_html):
    text = html.unescape(re.sub(r"<[^>]+>", "", page_html))
    assert "cpu-laptop: ~3 s (measured on fixture runner (2-core x86_64))" in text
    assert "t4: not yet measured — pending" in text


def test_exercise_card_shows_kind_objective_commands_and_time(page_html):
    card = page_html[page_html.index('class="z2r-exercise') :]
    card = html.unescape(
        re.sub(r"<[^>]+>", "", card[: card.index("</div>\n</div>\n</div>") + 1])
    )
    for expected in (
        "bug-hunt",
        "Objective: notice that the model was changed",
        "python curriculum/demo/exercises/ex1_replace_model.py --seed 0",
        "pytest curriculum/demo/exercises/checks.py -k ex1",
        "Learner time: 5 min",
    ):
        assert expected in card


def test_predict_reveal_is_a_details_after_the_options_with_the_answer_from_results(
    page_html,
):
    box = page_html[page_html.index('class="z2r-predict') :]
    options, reveal = box.index("z2r-predict-options"), box.index("<details")
    assert options < reveal
    assert '<details class="z2r-predict-reveal" data-answer="B">' in box
    assert "Measured answer: </strong>B" in box


def test_the_clean_site_passes_the_drift_checker(site):
    failures, _ = check(site, site / "_build" / "html")
    assert failures == []


def flip_in_panel(page: str, region_id: str) -> str:
    """Flip one letter of the region's code as the HTML holds it (outside tags and
    entities)."""
    anchor = "region-" + re.sub(r"[^a-z0-9]+", "-", region_id.lower()).strip("-")
    start = page.index("<pre>", page.index(f'id="{anchor}"'))
    end = page.index("</pre>", start)
    in_tag = in_entity = False
    for i in range(start + len("<pre>"), end):
        ch = page[i]
        in_tag = (in_tag or ch == "<") and ch != ">"
        in_entity = (in_entity or ch == "&") and ch != ";"
        if not in_tag and not in_entity and ch.isalpha() and ch not in "<>;":
            return page[:i] + ("b" if ch == "a" else "a") + page[i + 1 :]
    raise AssertionError("nothing to flip")


@pytest.mark.parametrize(
    "region_id",
    [
        r.id
        for r in parse_chapter(
            MINIREPO / "chapters" / "demo.md", MINIREPO
        ).regions.values()
    ],
)
def test_one_character_flipped_in_the_built_html_is_caught(
    site, chapter, tmp_path, region_id
):
    html_dir = linked_copy(site / "_build" / "html", tmp_path / "html")
    page = page_path(html_dir, chapter)
    page.unlink()  # a link into the session's build: never write through it
    page.write_text(
        flip_in_panel(
            page_path(site / "_build" / "html", chapter).read_text(), region_id
        )
    )
    failures, _ = check(site, html_dir)
    assert failures and all(region_id in f for f in failures)
    assert any("panel code hashes to" in f for f in failures)


def test_a_flipped_fingerprint_in_the_html_is_caught(
    site, chapter, tmp_path, page_html
):
    html_dir = linked_copy(site / "_build" / "html", tmp_path / "html")
    page = page_path(html_dir, chapter)
    page.unlink()  # a link into the session's build: never write through it
    digest = chapter.regions["hello.py#main"].digest[:10]
    page.write_text(
        page_html.replace(
            f'fingerprint">sha256:{digest}', 'fingerprint">sha256:0000000000', 1
        )
    )
    failures, _ = check(site, html_dir)
    assert (
        len(failures) == 1
        and "hello.py#main" in failures[0]
        and "sha256:0000000000" in failures[0]
    )


def test_a_page_missing_a_region_or_its_colophon_is_caught(
    site, chapter, tmp_path, page_html
):
    html_dir = linked_copy(site / "_build" / "html", tmp_path / "html")
    page = page_path(html_dir, chapter)
    page.unlink()  # a link into the session's build: never write through it
    start = page_html.index('<div class="z2r-colophon')
    page.write_text(page_html[:start])
    failures, _ = check(site, html_dir)
    assert len(failures) == len(chapter.regions) and all(
        "colophon does not list" in f for f in failures
    )


def test_a_missing_result_key_fails_the_build_naming_its_line(tmp_path):
    root = make_site(tmp_path)
    chapter = root / "chapters" / "demo.md"
    text = (
        chapter.read_text()
        .replace(
            "{result}`default/eval_episodes` episodes.",
            "{result}`default/no_such_key` episodes.",
        )
        .replace("final loss = final_loss:.4f", "final loss = no_such_row:.4f")
    )
    chapter.write_text(text)
    done = build(root)
    assert done.returncode != 0
    lines = text.splitlines()
    role_line = next(
        i for i, text_line in enumerate(lines, 1) if "default/no_such_key" in text_line
    )
    row_line = lines.index("final loss = no_such_row:.4f") + 1
    log = done.stdout + done.stderr
    assert f"demo.md:{role_line}: ERROR: missing result 'default/no_such_key'" in log
    assert f"demo.md:{row_line}: ERROR: missing result 'default/no_such_row:.4f'" in log


# --- "Open in Colab" -----------------------------------------------------------------

COLAB_PREFIX = "https://colab.research.google.com/"


def colab_box(page: str) -> str:
    start = page.index('<div class="z2r-colab')
    return page[start : page.index("</div>", start)]


def test_unpublished_the_colab_button_says_soon_and_links_nowhere(page_html):
    box = colab_box(page_html)
    assert '<span class="z2r-colab-button z2r-colab-off">Open in Colab</span>' in box
    assert '<span class="z2r-soon">soon</span>' in box
    assert ">Open in Colab</a>" not in box and COLAB_PREFIX not in page_html
    # the notebook itself is a download from the site, published or not
    assert re.search(
        r'<a class="reference download internal" download="" '
        r'href="[^"]*/ch0-demo\.ipynb">',
        box,
    )


def test_published_the_colab_button_links_to_the_chapters_notebook(tmp_path):
    root = make_site(tmp_path)
    publish(root, "octo-org/zero2robot", "v1")
    done = build(root)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    box = colab_box((root / "_build" / "html" / "chapters" / "demo.html").read_text())
    url = COLAB_PREFIX + "github/octo-org/zero2robot/blob/v1/notebooks/ch0-demo.ipynb"
    assert f'href="{url}"' in box and ">Open in Colab</a>" in box and "soon" not in box


def test_a_published_repo_that_is_not_owner_slash_name_fails_the_build(tmp_path):
    root = make_site(tmp_path)
    publish(root, "'https://github.com/octo-org/zero2robot'")
    done = build(root)
    assert done.returncode != 0
    assert "zero2robot_published_repo must be OWNER/NAME" in done.stdout + done.stderr


def test_published_a_chapter_whose_notebook_is_missing_fails_the_build(tmp_path):
    root = make_site(tmp_path)
    publish(root, "octo-org/zero2robot")
    (root / "notebooks" / "ch0-demo.ipynb").unlink()
    done = build(root)
    assert done.returncode != 0
    assert (
        "notebooks/ch0-demo.ipynb does not exist; fix: python -m tools notebooks"
        in done.stdout + done.stderr
    )


# --- the values the page shows from results/ are compared too -------------------------

VALUE_SPAN = re.compile(r'<span class="z2r-result">([^<]*)</span>')


def checked_with(site, chapter, tmp_path, page_text: str) -> list[str]:
    html_dir = linked_copy(site / "_build" / "html", tmp_path / "html")
    page = page_path(html_dir, chapter)
    page.unlink()  # a link into the session's build: never write through it
    page.write_text(page_text)
    return check(site, html_dir)[0]


def test_the_page_shows_every_result_value_the_chapter_references(page_html):
    # 4 {result} roles and the table's two cells
    assert len(VALUE_SPAN.findall(page_html)) == 6


@pytest.mark.parametrize("index", range(6))
def test_any_result_value_edited_in_the_built_page_is_caught(
    site, chapter, tmp_path, page_html, index
):
    match = list(VALUE_SPAN.finditer(page_html))[index]
    edited = page_html[: match.start(1)] + "99%" + page_html[match.end(1) :]
    failures = checked_with(site, chapter, tmp_path, edited)
    assert len(failures) == 1 and "shows '99%' but renders to" in failures[0], failures


def test_a_result_value_removed_from_the_built_page_is_caught(
    site, chapter, tmp_path, page_html
):
    failures = checked_with(
        site, chapter, tmp_path, VALUE_SPAN.sub("", page_html, count=1)
    )
    assert any(
        "shows 5 value(s) from results/ but chapters/demo.md references 6" in f
        for f in failures
    ), failures


def test_a_stale_mark_the_results_do_not_warrant_is_caught(
    site, chapter, tmp_path, page_html
):
    match = VALUE_SPAN.search(page_html)
    edited = (
        page_html[: match.end()]
        + '<span class="z2r-stale"> (stale)</span>'
        + page_html[match.end() :]
    )
    failures = checked_with(site, chapter, tmp_path, edited)
    assert (
        len(failures) == 1 and "(marked stale) but renders to '60%' now" in failures[0]
    ), failures


def test_a_predict_answer_edited_in_the_built_page_is_caught(
    site, chapter, tmp_path, page_html
):
    edited = re.sub(r'data-answer="[A-Z]"', 'data-answer="Q"', page_html, count=1)
    assert edited != page_html
    failures = checked_with(site, chapter, tmp_path, edited)
    assert len(failures) == 1 and "predict answers shown ['Q']" in failures[0], failures


def test_a_built_page_that_is_not_utf8_is_one_drift_line(
    site, chapter, tmp_path, page_html, capsys
):
    from tools.cli import main

    html_dir = linked_copy(site / "_build" / "html", tmp_path / "html")
    page = page_path(html_dir, chapter)
    page.unlink()  # a link into the session's build: never write through it
    page.write_bytes(page_html.encode() + b"\n\xff\xfe\n")
    assert main(["--root", str(site), "check", "--html", str(html_dir)]) == 1
    err = capsys.readouterr().err
    assert (
        "Traceback" not in err
        and f"{page}:{page_html.count(chr(10)) + 2}: not UTF-8 text" in err
    ), err


def test_a_wallclock_time_edited_in_the_built_page_is_caught(
    site, chapter, tmp_path, page_html
):
    edited = page_html.replace(
        "~3 s (measured on fixture runner (2-core x86_64))",
        "~9.9 min (measured on fixture runner (2-core x86_64))",
        1,
    )
    assert edited != page_html
    failures = checked_with(site, chapter, tmp_path, edited)
    assert (
        len(failures) == 1
        and "'cpu-laptop: ~9.9 min (measured on fixture runner (2-core x86_64))'"
        in failures[0]
    ), failures


# --- check --html: everything derived that the site serves is what the build makes now
# ------- Each test edits one thing in a hard-linked copy of the session's build and
# requires a failure, naming it, that the untouched build does not have: none depends on
# the committed numbers.


def edit_page(site, chapter, tmp_path, change) -> list[str]:
    clean = site / "_build" / "html"
    copy = linked_copy(clean, tmp_path / "html")
    page = built_page.page_path(copy, chapter)
    text = page.read_text()
    changed = change(text)
    assert changed != text, "the edit found nothing to change"
    replace(page, changed)
    return new_failures(site, chapter, clean, copy)


def test_the_fixture_site_as_built_has_no_page_failures(site, chapter):
    assert page_failures(site, chapter, site / "_build" / "html") == []


def test_a_paragraph_that_lost_its_first_words_is_caught(site, chapter, tmp_path):
    failures = edit_page(
        site,
        chapter,
        tmp_path,
        lambda t: t.replace("This fixture exercises every", "", 1),
    )
    assert len(failures) == 1 and "is not shown whole" in failures[0]
    assert f"{chapter.rel}:" in failures[0]


def test_a_word_changed_in_a_paragraph_is_caught(site, chapter, tmp_path):
    failures = edit_page(
        site,
        chapter,
        tmp_path,
        lambda t: t.replace("replaces one of them", "replaces two", 1),
    )
    assert len(failures) == 1 and "is not shown whole" in failures[0]


def change_header(text: str) -> str:
    table = text.index("z2r-results-table")
    head = re.search(r"<th\b[^>]*>(?:<p>)?([^<]+)", text[table:])
    at = table + head.start(1)
    return text[:at] + "renamed " + text[at:]


def relabel_row(text: str) -> str:
    table = text.index("z2r-results-table")
    cell = re.search(r"<tbody>\s*<tr[^>]*>\s*<td[^>]*>(?:<p>)?", text[table:])
    at = table + cell.end()
    return text[:at] + "renamed " + text[at:]


@pytest.mark.parametrize("change", [change_header, relabel_row])
def test_a_results_table_header_or_row_label_changed_is_caught(
    site, chapter, tmp_path, change
):
    failures = edit_page(site, chapter, tmp_path, change)
    assert any("the results table at" in f for f in failures), failures


# ---- pre-compressed copies (book/_ext/precompress.py) --------------------------------


def large_files(html_dir: Path) -> list[Path]:
    """The built site's files over 100 kB of a type that compresses, largest first."""
    found = [
        p
        for p in html_dir.rglob("*")
        if p.is_file()
        and p.suffix in {".html", ".js", ".mjs", ".css", ".json", ".wasm", ".onnx"}
        and p.stat().st_size > 100_000
    ]
    return sorted(found, key=lambda p: p.stat().st_size, reverse=True)


def test_the_build_leaves_a_gz_beside_each_large_file_that_unpacks_to_it(site):
    html_dir = site / "_build" / "html"
    large = large_files(html_dir)
    assert large, "the theme alone ships scripts over 100 kB"
    for path in large:
        copy = path.with_name(path.name + ".gz")
        assert copy.is_file(), path.relative_to(html_dir)
        assert gzip.decompress(copy.read_bytes()) == path.read_bytes(), path
        assert copy.stat().st_size < path.stat().st_size
    small = [p for p in html_dir.rglob("*.css") if p.stat().st_size < 100_000]
    assert small and not any(p.with_name(p.name + ".gz").exists() for p in small)


def test_a_copy_that_is_not_its_file_packed_is_caught(site, tmp_path):
    html_dir = site / "_build" / "html"
    victim = large_files(html_dir)[0]
    edited = linked_copy(html_dir, tmp_path / "html")
    rel = victim.relative_to(html_dir).as_posix()
    replace(edited / f"{rel}.gz", gzip.compress(b"another build", 9, mtime=0))
    failures = site_files.check_copies(site, edited)
    assert len(failures) == 1 and f"{rel}.gz: does not unpack to" in failures[0]
    assert site_files.check_copies(site, html_dir) == []


# ---- the extension's own code (book/_ext/*.py) ---------------------------------------


@pytest.fixture(scope="module")
def extension():
    sys.path.insert(0, str(REPO_ROOT / "book" / "_ext"))
    import zero2robot_book

    return zero2robot_book


def test_any_edit_of_an_extension_module_changes_its_sources_version(
    extension, tmp_path
):
    folder = tmp_path / "_ext"
    ignore = shutil.ignore_patterns("__pycache__")
    shutil.copytree(REPO_ROOT / "book" / "_ext", folder, ignore=ignore)
    before = extension.sources_version(folder)
    assert before == extension.sources_version()  # the same code, wherever it lies
    module = folder / "playground_html.py"
    source = module.read_text(encoding="utf-8")
    module.write_text(source + "# a comment\n", encoding="utf-8")
    commented = extension.sources_version(folder)
    assert commented != before
    module.write_text(source, encoding="utf-8")
    assert extension.sources_version(folder) == before
    (folder / "another_module.py").write_text("", encoding="utf-8")
    assert extension.sources_version(folder) not in (before, commented)


def test_sphinx_compares_that_version_between_builds(extension):
    app = mock.MagicMock()
    extension.setup(app)
    # an "env" config value: a change of it makes Sphinx re-read every page
    version = mock.call(extension.SOURCES_VERSION, extension.sources_version(), "env")
    assert version in app.add_config_value.call_args_list


def test_no_extension_module_is_over_500_lines():
    long = {
        p.name: n
        for p in (REPO_ROOT / "book" / "_ext").glob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > 500
    }
    assert long == {}
