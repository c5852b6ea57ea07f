"""The region parser and the fingerprint: what a chapter declares, and every bad
input."""

import hashlib
import textwrap
from pathlib import Path

import helpers
import pytest

from tools.chapter import parse_chapter
from tools.cli import main
from tools.errors import UserError
from tools.fingerprint import fingerprint, normalize, semantic_fingerprint, short

FRONT = (
    helpers.CHAPTER_HEAD
    + """\
zero2robot:
  slug: t
  files:
    a.py: out/a.py
    ex.py:
      path: out/ex.py
      from: a.py
---
"""
)


# the lines CHAPTER_HEAD's notebook keys add before `zero2robot:`
HEAD = len(helpers.CHAPTER_HEAD.splitlines()) - 1


def write_chapter(root: Path, body: str, front: str = FRONT) -> Path:
    return helpers.write_chapter(root, front + textwrap.dedent(body))


def cell(region: str, code: str = "x = 1", extra: str = "") -> str:
    return f"```{{code-cell}} python\n:region: {region}\n{extra}{code}\n```\n\n"


# --- fingerprint ----------------------------------------------------------------------


def test_fingerprint_is_sha256_of_the_normalized_text():
    assert fingerprint("x = 1\n") == hashlib.sha256(b"x = 1\n").hexdigest()


def test_normalization_ignores_line_ends_trailing_space_and_outer_blank_lines():
    assert normalize("\n\r\nx = 1   \r\n\n  y = 2\t\n\n\n") == "x = 1\n\n  y = 2\n"
    assert fingerprint("\n\nx = 1  \r\n\n") == fingerprint("x = 1")


def test_normalization_keeps_inner_blank_lines_and_indentation():
    assert fingerprint("a\n\nb\n") != fingerprint("a\nb\n")
    assert fingerprint(" a\n") != fingerprint("a\n")


def test_short_form_is_ten_hex_digits_and_an_ellipsis():
    assert short("16c89e5949abcdef") == "sha256:16c89e5949…"


def test_semantic_fingerprint_ignores_comments_and_docstrings_but_not_logic():
    base = semantic_fingerprint(
        '"""doc"""\ndef f(x):\n    """doc"""\n    return x + 1\n'
    )
    assert semantic_fingerprint("def f(x):  # why\n    return x + 1\n") == base
    assert semantic_fingerprint("def f(x):\n    return x + 2\n") != base


# --- parsing good input ---------------------------------------------------------------


def test_fixture_chapter_declares_files_and_regions_in_chapter_order(minirepo):
    chapter = parse_chapter(minirepo / "chapters" / "demo.md", minirepo)
    assert chapter.slug == "ch0-demo"
    assert chapter.files["hello.py"].path == "curriculum/demo/hello.py"
    assert list(chapter.regions) == [
        "hello.py#setup",
        "hello.py#model",
        "hello.py#main",
        "ex1.py#model",
        "ex2.py#report",
    ]
    assert (
        chapter.regions["hello.py#setup"].lead
        == "One thing to look for: the seed flag flows everywhere."
    )


def test_region_text_excludes_options_and_the_blank_line_after_them(minirepo):
    chapter = parse_chapter(minirepo / "chapters" / "demo.md", minirepo)
    assert chapter.regions["hello.py#setup"].text.startswith(
        "import argparse\n\nparser = "
    )


def test_derived_file_replaces_the_base_region_of_the_same_name(minirepo):
    chapter = parse_chapter(minirepo / "chapters" / "demo.md", minirepo)
    assert [r.id for r in chapter.file_plan("ex1.py")] == [
        "hello.py#setup",
        "ex1.py#model",
        "hello.py#main",
    ]


def test_derived_file_with_a_regions_list_adds_a_region_where_listed(minirepo):
    chapter = parse_chapter(minirepo / "chapters" / "demo.md", minirepo)
    assert [r.id for r in chapter.file_plan("ex2.py")] == [
        "hello.py#setup",
        "hello.py#model",
        "ex2.py#report",
        "hello.py#main",
    ]


def test_cell_without_region_option_is_not_a_region(tmp_path):
    path = write_chapter(
        tmp_path, "```{code-cell} python\nprint(1)\n```\n\n" + cell("a.py#one")
    )
    assert list(parse_chapter(path, tmp_path).regions) == ["a.py#one"]


def test_longer_fence_may_contain_a_shorter_one(tmp_path):
    body = "````{code-cell} python\n:region: a.py#one\ns = '''\n```\n'''\n````\n"
    chapter = parse_chapter(write_chapter(tmp_path, body), tmp_path)
    assert chapter.regions["a.py#one"].text == "s = '''\n```\n'''\n"


def test_yaml_block_options_are_accepted(tmp_path):
    body = (
        "```{code-cell} python\n---\nregion: a.py#one\nlead: 'Look: here.'\n---\nx ="
        " 1\n```\n"
    )
    chapter = parse_chapter(write_chapter(tmp_path, body), tmp_path)
    assert chapter.regions["a.py#one"].lead == "Look: here."


# --- every bad input: file:LINE: message ----------------------------------------------


def error_of(tmp_path, body: str, front: str = FRONT) -> UserError:
    return helpers.error_of(tmp_path, front + textwrap.dedent(body))


def test_unterminated_fence_names_the_opening_line(tmp_path):
    error = error_of(
        tmp_path, cell("a.py#one") + "```{code-cell} python\n:region: a.py#two\nx = 2\n"
    )
    assert (error.path, error.line) == ("chapters/t.md", 15 + HEAD)
    assert "unterminated fence" in error.message


def test_unterminated_colon_fence_is_an_error(tmp_path):
    error = error_of(tmp_path, cell("a.py#one") + ":::{note}\ntext\n")
    assert "unterminated fence" in error.message and error.line == 15 + HEAD


def test_duplicate_region_names_both_lines(tmp_path):
    error = error_of(tmp_path, cell("a.py#one") + cell("a.py#one"))
    assert (
        error.line == 15 + HEAD
        and "duplicate region a.py#one" in error.message
        and f"line {10 + HEAD}" in error.message
    )


def test_region_of_an_undeclared_file(tmp_path):
    error = error_of(tmp_path, cell("a.py#one") + cell("zz.py#one"))
    assert error.line == 15 + HEAD and "undeclared file 'zz.py'" in error.message


def test_reference_to_a_missing_region(tmp_path):
    front = FRONT.replace(
        "      from: a.py\n", "      from: a.py\n      regions: [one, nope]\n"
    )
    error = error_of(tmp_path, cell("a.py#one"), front)
    assert error.line == 9 + HEAD and "missing region nope" in error.message


def test_explicit_reference_to_a_missing_region(tmp_path):
    front = FRONT.replace(
        "      from: a.py\n", "      from: a.py\n      regions: [one, a.py#gone]\n"
    )
    error = error_of(tmp_path, cell("a.py#one"), front)
    assert "missing region a.py#gone" in error.message


def test_added_region_without_a_regions_list_is_refused(tmp_path):
    error = error_of(tmp_path, cell("a.py#one") + cell("ex.py#extra"))
    assert error.line == 15 + HEAD and "replaces no region of a.py" in error.message


@pytest.mark.parametrize("target", ["../outside.py", "/etc/passwd", "chapters/x.py"])
def test_target_path_outside_the_repo(tmp_path, target):
    error = error_of(
        tmp_path, cell("a.py#one"), FRONT.replace("a.py: out/a.py", f"a.py: {target}")
    )
    assert error.line == 5 + HEAD and (
        "outside the repo" in error.message or "inside chapters/" in error.message
    )


def test_bad_region_id(tmp_path):
    error = error_of(tmp_path, cell("a.py-one"))
    assert error.line == 10 + HEAD and "expected FILE#NAME" in error.message


def test_unquoted_lead_with_a_colon_is_explained(tmp_path):
    error = error_of(tmp_path, cell("a.py#one", extra=":lead: Look: here.\n"))
    assert error.line == 12 + HEAD and "quote a value" in error.message


def test_region_cell_nested_in_a_directive_is_refused(tmp_path):
    error = error_of(tmp_path, ":::{note}\n" + cell("a.py#one") + ":::\n")
    assert error.line == 10 + HEAD and "top level" in error.message


def test_declared_file_without_regions(tmp_path):
    error = error_of(tmp_path, "No code.\n")
    assert error.line == 5 + HEAD and "has no regions" in error.message


def test_cli_reports_bad_input_as_one_line_and_exits_nonzero_writing_nothing(
    repo, capsys, minirepo
):
    root = repo
    chapter = root / "chapters" / "demo.md"
    chapter.write_text(
        chapter.read_text().replace(":region: hello.py#main", ":region: hello.py#model")
    )
    target = root / "curriculum" / "demo" / "hello.py"
    target.unlink()
    assert main(["--root", str(root), "tangle"]) == 1
    err = capsys.readouterr().err
    line = (
        parse_chapter(minirepo / "chapters" / "demo.md", minirepo)
        .regions["hello.py#main"]
        .fence_line
    )
    assert err.startswith(
        f"error: chapters/demo.md:{line}: duplicate region hello.py#model"
    )
    assert "Traceback" not in err and not target.exists()


# --- what a chapter's file must be: UTF-8 without a BOM, a notebook, its own slug -----


def test_a_chapter_saved_with_a_bom_is_one_line_naming_the_bom(repo, capsys):
    chapter = repo / "chapters" / "demo.md"
    before = helpers.snapshot(repo)
    chapter.write_bytes(b"\xef\xbb\xbf" + chapter.read_bytes())
    assert main(["--root", str(repo), "check"]) == 1
    out = capsys.readouterr().err.strip().splitlines()
    assert out[0] == (
        "DRIFT: chapters/demo.md:1: starts with a UTF-8 byte-order mark (BOM), which hides"
        " the front matter; save the file as UTF-8 without a BOM"
    )
    assert not any("undeclared file" in line for line in out)
    assert {p: b for p, b in helpers.snapshot(repo).items() if p.name != "demo.md"} == {
        p: b for p, b in before.items() if p.name != "demo.md"
    }


def test_the_same_chapter_without_its_bom_parses(repo):
    chapter = parse_chapter(repo / "chapters" / "demo.md", repo)
    assert chapter.slug == "ch0-demo" and chapter.regions


def test_a_slug_two_chapters_declare_is_named_as_a_duplicate(repo, capsys):
    demo = repo / "chapters" / "demo.md"
    twin = repo / "chapters" / "twin.md"
    twin.write_text(
        demo.read_text().replace("curriculum/demo/", "curriculum/twin/"),
        encoding="utf-8",
    )
    line = parse_chapter(demo, repo).slug_line
    assert main(["--root", str(repo), "check"]) == 1
    out = capsys.readouterr().err
    assert (
        f"DRIFT: chapters/twin.md:{line}: duplicate slug 'ch0-demo': chapters/demo.md:{line}"
        " declares it too" in out
    )
    twin.write_text(
        twin.read_text().replace("slug: ch0-demo", "slug: ch0-twin"), encoding="utf-8"
    )
    assert "duplicate slug" not in "".join(str(e) for e in _load_errors(repo))


def _load_errors(root: Path) -> list:
    from tools.chapter import load_chapters
    from tools.errors import UserErrors

    try:
        load_chapters(root)
    except UserErrors as errors:
        return errors.errors
    return []


def test_a_chapter_without_a_kernelspec_is_refused_in_one_line(tmp_path):
    front = FRONT.replace(
        "kernelspec:\n  name: python3\n  display_name: Python 3\n  language: python\n",
        "",
    )
    error = error_of(tmp_path, cell("a.py#one"), front)
    assert error.line == 1 and "has no `kernelspec`" in error.message
    assert parse_chapter(write_chapter(tmp_path, cell("a.py#one")), tmp_path).regions


def test_a_book_page_needs_no_kernelspec(tmp_path):
    page = tmp_path / "book" / "page.md"
    page.parent.mkdir()
    page.write_text("# A page\n\nProse only.\n", encoding="utf-8")
    assert parse_chapter(page, tmp_path).slug is None
