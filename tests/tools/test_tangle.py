"""tangle and stitch: atomic, only changed files, --check, round trips, conflicts
refused."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tools.chapter import parse_chapter
from tools.cli import main
from tools.errors import UserError
from tools.tangle import parse_tangled, planned_files, stitch

HELLO = "curriculum/demo/hello.py"
EX1 = "curriculum/demo/exercises/ex1_replace_model.py"
EX2 = "curriculum/demo/exercises/ex2_add_report.py"


def run(repo: Path, *args: str) -> int:
    return main(["--root", str(repo), *args])


def chapter_of(repo: Path):
    return parse_chapter(repo / "chapters" / "demo.md", repo)


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


# --- tangle ---------------------------------------------------------------------------


def test_committed_fixture_is_up_to_date(repo, capsys):
    assert run(repo, "tangle", "--check") == 0


def test_tangled_file_has_a_header_and_one_marker_per_region(repo):
    lines = (repo / EX1).read_text().splitlines()
    assert lines[0].startswith(
        "# Generated from chapters/demo.md by `python -m tools tangle`"
    )
    assert f"python -m tools stitch {EX1}" in lines[0]
    markers = [line.split()[2] for line in lines if line.startswith("# %%")]
    assert markers == ["hello.py#setup", "ex1.py#model", "hello.py#main"]


def test_every_line_of_a_tangled_file_belongs_to_a_region(repo):
    chapter = chapter_of(repo)
    body = "".join(r.text for r in chapter.file_plan("hello.py"))
    lines = (repo / HELLO).read_text().splitlines()[1:]
    code = [line for line in lines if line.strip() and not line.startswith("# %%")]
    assert code == [line for line in body.splitlines() if line.strip()]


def test_tangle_writes_only_files_whose_content_changes(repo, capsys):
    edit(repo / "chapters" / "demo.md", "return 3 * x", "return 4 * x")
    before = {p: (repo / p).stat().st_mtime_ns for p in (HELLO, EX1, EX2)}
    assert run(repo, "tangle") == 0
    assert capsys.readouterr().out.split() == ["tangled:", EX1]
    assert (repo / HELLO).stat().st_mtime_ns == before[HELLO]
    assert "return 4 * x" in (repo / EX1).read_text()


def test_check_changes_nothing_and_names_each_file_that_would_change(repo, capsys):
    edit(
        repo / "chapters" / "demo.md",
        "import argparse",
        "import argparse  # shared by all three",
    )
    snapshot = {p: (repo / p).read_text() for p in (HELLO, EX1, EX2)}
    assert run(repo, "tangle", "--check") == 1
    err = capsys.readouterr().err
    for path in (HELLO, EX1, EX2):
        assert f"would change: {path}" in err
        assert (repo / path).read_text() == snapshot[path]


def test_tangle_recreates_a_deleted_file(repo):
    (repo / EX2).unlink()
    assert run(repo, "tangle") == 0
    assert (repo / EX2).read_text() == planned_files(chapter_of(repo))[EX2]


def test_tangle_refuses_to_overwrite_an_unstitched_edit(repo, capsys):
    edit(repo / HELLO, "return 2 * x", "return 5 * x")
    edit(repo / "chapters" / "demo.md", "default=0", "default=1")
    assert run(repo, "tangle") == 1
    err = capsys.readouterr().err
    assert (
        f"{HELLO}:" in err
        and "hello.py#model was edited here and never stitched" in err
    )
    assert "return 5 * x" in (repo / HELLO).read_text()  # nothing lost
    assert "default=0" in (repo / EX1).read_text()  # nothing written at all


def test_tangle_force_discards_the_edit(repo):
    edit(repo / HELLO, "return 2 * x", "return 5 * x")
    assert run(repo, "tangle", "--force") == 0
    assert "return 2 * x" in (repo / HELLO).read_text()


def test_tangle_refuses_to_overwrite_a_file_it_did_not_generate(repo, capsys):
    (repo / HELLO).write_text("print('hand written')\n")
    assert run(repo, "tangle") == 1
    assert f"{HELLO}:1: not a tangled file" in capsys.readouterr().err
    assert (repo / HELLO).read_text() == "print('hand written')\n"


def test_tangle_leaves_no_temp_files(repo):
    edit(repo / "chapters" / "demo.md", "return 3 * x", "return 4 * x")
    assert run(repo, "tangle") == 0
    assert not list(repo.rglob("*.tmp"))


def test_user_error_from_the_command_line_has_no_traceback(repo):
    edit(
        repo / "chapters" / "demo.md",
        "hello.py: curriculum/demo/hello.py",
        "hello.py: ../escape.py",
    )
    done = subprocess.run(
        [sys.executable, "-m", "tools", "--root", str(repo), "tangle"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 1
    assert (
        done.stderr.strip()
        == "error: chapters/demo.md:12: file hello.py: target path ../escape.py is"
        " outside the repo"
    )
    assert not (repo.parent / "escape.py").exists()


# --- damaged markers ------------------------------------------------------------------


@pytest.mark.parametrize(
    "old, new, message",
    [
        (
            "# %% hello.py#model sha256:",
            "# %% hello.py#model sha:",
            "damaged region marker",
        ),
        ("# Generated from", "# Made from", "not a tangled file"),
        ("# %% hello.py#main", "# %% hello.py#model", "appears twice"),
    ],
)
def test_stitch_refuses_damaged_markers(repo, capsys, old, new, message):
    edit(repo / HELLO, old, new)
    chapter_before = (repo / "chapters" / "demo.md").read_text()
    assert run(repo, "stitch", str(repo / HELLO)) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {HELLO}:") and message in err
    assert (repo / "chapters" / "demo.md").read_text() == chapter_before


def test_stitch_refuses_markers_that_do_not_match_the_chapter(repo, capsys):
    edit(repo / HELLO, "# %% hello.py#main", "# %% hello.py#mian")
    assert run(repo, "stitch", str(repo / HELLO)) == 1
    assert "damaged markers" in capsys.readouterr().err


def test_code_above_the_first_marker_is_refused(repo, capsys):
    edit(repo / HELLO, "# %% hello.py#setup", "import os\n# %% hello.py#setup")
    assert run(repo, "stitch", str(repo / HELLO)) == 1
    assert f"{HELLO}:2: code above the first region marker" in capsys.readouterr().err


# --- stitch ---------------------------------------------------------------------------


def test_stitch_carries_an_edit_back_and_leaves_the_prose_untouched(repo):
    chapter_path = repo / "chapters" / "demo.md"
    before = chapter_path.read_text()
    edit(repo / HELLO, "return 2 * x if 1 < 2 else x", "return 2 * x + 1")
    assert run(repo, "stitch", str(repo / HELLO)) == 0
    after = chapter_path.read_text()
    assert after == before.replace("return 2 * x if 1 < 2 else x", "return 2 * x + 1")
    assert run(repo, "tangle", "--check") == 0  # tangle(stitch(x)) == x


def test_stitch_from_a_derived_file_updates_the_shared_region_everywhere(repo):
    edit(repo / EX1, "default=0", "default=7")
    assert run(repo, "stitch", str(repo / EX1)) == 0
    assert (
        'parser.add_argument("--seed", type=int, default=7)'
        in (repo / "chapters" / "demo.md").read_text()
    )
    for path in (HELLO, EX1, EX2):
        assert "default=7" in (repo / path).read_text()
    assert run(repo, "tangle", "--check") == 0


def test_stitch_of_an_unedited_file_changes_nothing(repo, capsys):
    before = (repo / "chapters" / "demo.md").read_text()
    assert run(repo, "stitch", str(repo / HELLO)) == 0
    assert "has no edits" in capsys.readouterr().out
    assert (repo / "chapters" / "demo.md").read_text() == before


def test_stitch_refuses_conflicting_edits_on_both_sides(repo, capsys):
    edit(repo / HELLO, "return 2 * x if 1 < 2 else x", "return 2 * x + 1")
    edit(
        repo / "chapters" / "demo.md",
        "return 2 * x if 1 < 2 else x",
        "return 2 * x - 1",
    )
    snapshot = {p: (repo / p).read_text() for p in (HELLO, "chapters/demo.md")}
    assert run(repo, "stitch", str(repo / HELLO)) == 1
    err = capsys.readouterr().err
    line = (
        parse_chapter(repo / "chapters" / "demo.md", repo)
        .regions["hello.py#model"]
        .fence_line
    )
    assert "conflict in hello.py#model" in err and f"chapters/demo.md:{line}" in err
    assert {p: (repo / p).read_text() for p in snapshot} == snapshot


def test_stitch_accepts_the_same_edit_made_on_both_sides(repo):
    for path in (repo / HELLO, repo / "chapters" / "demo.md"):
        edit(path, "return 2 * x if 1 < 2 else x", "return 2 * x + 1")
    assert run(repo, "stitch", str(repo / HELLO)) == 0
    assert run(repo, "tangle", "--check") == 0


def test_stitch_refuses_a_file_outside_the_repo(repo, tmp_path, capsys):
    outside = tmp_path / "elsewhere.py"
    outside.write_text("x = 1\n")
    assert run(repo, "stitch", str(outside)) == 1
    assert "outside the repo" in capsys.readouterr().err


# --- round trips, property-based ------------------------------------------------------

code_line = st.one_of(
    st.text(
        st.characters(codec="utf-8", categories=["L", "N", "P", "S", "Zs"]), max_size=30
    ),
    st.sampled_from(
        [
            "```",
            ":region: hello.py#x",
            "---",
            "    indented",
            "# %% not a marker?",
            "\t",
        ]
    ),
)
region_text = st.lists(code_line, min_size=1, max_size=6).map(lambda ls: "\n".join(ls))


@settings(
    max_examples=60,
    deadline=None,
    database=None,  # nothing written into the checkout
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(new_model=region_text, new_main=region_text)
def test_tangle_of_stitch_reproduces_the_edited_file(
    repo, new_model, new_main, minirepo
):
    """Edit two regions of a tangled file arbitrarily; stitch; tangling again gives the
    same code."""
    from tools.fingerprint import normalize

    if not normalize(new_model) or not normalize(new_main):
        return  # an emptied region is not a region
    shutil.rmtree(repo)
    shutil.copytree(minirepo, repo)
    parsed = parse_tangled((repo / HELLO).read_text(), HELLO)
    texts = {r.id: r.text for r in parsed.regions}
    texts["hello.py#model"], texts["hello.py#main"] = new_model, new_main
    lines = [(repo / HELLO).read_text().splitlines()[0]]
    for region in parsed.regions:
        lines += [f"# %% {region.id} sha256:{region.marker_hex}", texts[region.id], ""]
    (repo / HELLO).write_text("\n".join(lines))
    try:
        stitch(repo, repo / HELLO)
    # text that would break the chapter's fence, or is not Python, is refused
    except UserError as error:
        assert any(
            words in error.message
            for words in ("cannot be stored", "marker", "does not parse as Python")
        )
        assert (repo / "chapters" / "demo.md").read_text() == (
            minirepo / "chapters" / "demo.md"
        ).read_text()
        return
    after = parse_tangled((repo / HELLO).read_text(), HELLO)
    assert {r.id: r.text for r in after.regions} == {
        k: normalize(v) for k, v in texts.items()
    }
    assert not any(r.edited for r in after.regions)
    assert planned_files(chapter_of(repo))[HELLO] == (repo / HELLO).read_text()


def test_stitch_takes_several_files_of_one_chapter_at_once(repo, capsys):
    # Each file's unstitched edit blocks the other's stitch alone (its re-tangle would
    # overwrite the edit); given together, both edits reach the chapter.
    edit(repo / EX1, "return 3 * x", "return 5 * x")
    edit(repo / EX2, 'f"value={value:.3f}"', 'f"value={value:.4f}"')
    assert run(repo, "stitch", str(repo / EX1)) == 1
    assert "ex2.py#report was edited here and never stitched" in capsys.readouterr().err
    assert run(repo, "stitch", str(repo / EX1), str(repo / EX2)) == 0
    chapter = (repo / "chapters" / "demo.md").read_text()
    assert "return 5 * x" in chapter and 'f"value={value:.4f}"' in chapter
    assert run(repo, "tangle", "--check") == 0


def test_stitch_refuses_two_files_that_edit_one_region_differently(repo, capsys):
    edit(repo / EX1, "default=0", "default=7")
    edit(repo / EX2, "default=0", "default=8")
    snapshot = {p: (repo / p).read_text() for p in (EX1, EX2, "chapters/demo.md")}
    assert run(repo, "stitch", str(repo / EX1), str(repo / EX2)) == 1
    err = capsys.readouterr().err
    assert "conflict in hello.py#setup: edited differently in" in err and EX1 in err
    assert {p: (repo / p).read_text() for p in snapshot} == snapshot


# --- views: declared files shown on the page, never written ---------------------------

VIEW = """    ex1-solution.py:  # a view
      from: hello.py
      regions: [hello.py#setup, ex1-solution.py#model, hello.py#main]
"""
SOLVED_MODEL = """
```{code-cell} python
:region: ex1-solution.py#model

def model(x: float) -> float:
    return 5 * x
```
"""


def add_view(repo: Path) -> None:
    chapter = repo / "chapters" / "demo.md"
    text = chapter.read_text().replace("  runs:\n", VIEW + "  runs:\n", 1)
    chapter.write_text(text + SOLVED_MODEL)


def test_a_view_is_parsed_and_fingerprinted_but_never_written(repo, capsys):
    from tools.tangle import render_view

    add_view(repo)
    before = sorted(p.relative_to(repo) for p in repo.rglob("*.py"))
    assert run(repo, "tangle") == 0
    assert sorted(p.relative_to(repo) for p in repo.rglob("*.py")) == before
    assert run(repo, "tangle", "--check") == 0
    chapter = chapter_of(repo)
    assert chapter.files["ex1-solution.py"].path is None
    assert "ex1-solution.py#model" in chapter.regions
    assert all(path is not None for path in planned_files(chapter))
    text = render_view(chapter, "ex1-solution.py", EX1)
    assert "return 5 * x" in text and f"python -m tools stitch {EX1}" in text
    markers = [line.split()[2] for line in text.splitlines() if line.startswith("# %%")]
    assert markers == ["hello.py#setup", "ex1-solution.py#model", "hello.py#main"]


def test_a_run_cannot_name_a_view_and_a_pathless_file_needs_from(repo, capsys):
    add_view(repo)
    chapter = repo / "chapters" / "demo.md"
    text = chapter.read_text()
    chapter.write_text(text.replace("script: hello.py", "script: ex1-solution.py", 1))
    assert run(repo, "tangle", "--check") == 1
    assert "is a view shown on the page, not a file to run" in capsys.readouterr().err
    chapter.write_text(
        text.replace(
            "      from: hello.py\n      regions: [hello.py#setup",
            "      regions: [hello.py#setup",
            1,
        )
    )
    assert run(repo, "tangle", "--check") == 1
    assert "give a repo path, or a mapping with `path:`" in capsys.readouterr().err
