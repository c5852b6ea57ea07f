"""Bad input that used to pass or lose data (issue classes: a lost closing fence, nan
wall-clock rows, CRLF chapters, --root after the subcommand, leftovers of a killed
results run): each is one line, a non-zero exit and nothing written."""

import os
import re
import shutil
from pathlib import Path

import pytest
from helpers import MINIREPO, REPO_ROOT, snapshot

from curriculum.common import outputs
from tools import writer
from tools.chapter import parse_chapter
from tools.cli import main
from tools.tangle import render_view, stitch

REAL = "chapters/phase1_imitation/ch1.1_bc.md"
DEMO = "chapters/demo.md"
HELLO = "curriculum/demo/hello.py"


@pytest.fixture
def both(repo) -> Path:
    """The fixture repo with the real chapter 1.1 at its real path next to the fixture's
    chapter."""
    (repo / REAL).parent.mkdir(parents=True)
    shutil.copy(REPO_ROOT / REAL, repo / REAL)
    return repo


def closing_fences(root: Path, rel: str) -> list[tuple[str, int]]:
    """(region id, 0-based line of its closing fence) for every region of a chapter."""
    chapter = parse_chapter(root / rel, root)
    return [(r.id, r.body_end) for r in chapter.regions.values()]


CASES = [
    (rel, region, close)
    for root, rel in ((REPO_ROOT, REAL), (MINIREPO, DEMO))
    for region, close in closing_fences(root, rel)
]


# --- a missing closing fence never puts prose into code -------------------------------


@pytest.mark.parametrize("damage", ["deleted", "tab-indented", "space-indented"])
@pytest.mark.parametrize(
    "rel, region, close", CASES, ids=[f"{c[0].split('/')[-1]}:{c[1]}" for c in CASES]
)
def test_a_region_whose_closing_fence_is_lost_is_refused_at_tangle_time(
    both, capsys, rel, region, close, damage
):
    path = both / rel
    lines = path.read_text(encoding="utf-8").split("\n")
    fence = lines[close]
    if damage == "deleted":
        del lines[close]
    else:
        lines[close] = ("\t" if damage == "tab-indented" else "    ") + fence
    path.write_text("\n".join(lines), encoding="utf-8")
    before = snapshot(both)
    assert main(["--root", str(both), "tangle"]) == 1
    err = capsys.readouterr().err
    assert (
        re.match(rf"^error: {re.escape(rel)}:\d+: ", err)
        and len(err.strip().splitlines()) == 1
    ), err
    assert "Traceback" not in err
    assert snapshot(both) == before


def test_a_region_that_is_not_python_is_refused_naming_its_chapter_line(repo, capsys):
    path = repo / DEMO
    text = path.read_text(encoding="utf-8")
    chapter = parse_chapter(path, repo)
    region = chapter.regions["hello.py#model"]
    lines = text.split("\n")
    lines.insert(region.body_end, "This sentence is prose, not code.")
    path.write_text("\n".join(lines), encoding="utf-8")
    before = snapshot(repo)
    assert main(["--root", str(repo), "tangle"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(
        f"error: {DEMO}:{region.body_end + 1}: hello.py#model does not parse as Python"
    ), err
    assert snapshot(repo) == before


def test_good_chapters_still_tangle_and_every_tangled_file_compiles(minirepo):
    for root, rel in ((REPO_ROOT, REAL), (minirepo, DEMO)):
        chapter = parse_chapter(root / rel, root)
        for name, decl in chapter.files.items():
            if decl.path is None:  # a view: what the tests would run must compile too
                compile(render_view(chapter, name, name), name, "exec")
                continue
            compile((root / decl.path).read_text(encoding="utf-8"), decl.path, "exec")
    assert main(["--root", str(minirepo), "tangle", "--check"]) == 0


# --- wall-clock rows are numbers that can be a wall-clock time ------------------------


@pytest.mark.parametrize("minutes", ["nan", "NaN", "inf", "-inf", "-1", "0", "", "abc"])
def test_a_measured_wallclock_row_needs_a_finite_positive_number_of_minutes(
    repo, capsys, minutes
):
    path = repo / "results" / "wallclock.csv"
    path.write_text(
        path.read_text().replace(",measured,0.05,", f",measured,{minutes},")
    )
    assert main(["--root", str(repo), "check"]) == 1
    err = capsys.readouterr().err
    assert (
        "DRIFT: results/wallclock.csv:2: a measured row needs minutes > 0" in err
        and "Traceback" not in err
    )


@pytest.mark.parametrize(
    "damage",
    [b"\xff\xfe,,\n", b"ch0-demo,default,x86\n", b"a,b,c,d,e,f,g,h\n"],
    ids=["not-utf8", "short-row", "long-row"],
)
def test_a_damaged_wallclock_file_is_one_line(repo, capsys, damage):
    path = repo / "results" / "wallclock.csv"
    path.write_bytes(path.read_bytes() + damage)
    assert main(["--root", str(repo), "check"]) == 1
    err = capsys.readouterr().err
    assert (
        re.search(r"^DRIFT: results/wallclock\.csv:4: ", err, re.M)
        and "Traceback" not in err
    ), err


def test_a_good_wallclock_file_passes(repo):
    assert main(["--root", str(repo), "check"]) == 0


# --- stitch keeps the chapter's own line ends -----------------------------------------


@pytest.mark.parametrize("newline", ["\r\n", "\n"])
def test_stitching_into_a_chapter_keeps_its_line_ends(repo, newline):
    chapter = repo / DEMO
    chapter.write_bytes(chapter.read_bytes().replace(b"\n", newline.encode()))
    # the markers are the same: nothing to do
    assert main(["--root", str(repo), "tangle"]) == 0
    hello = repo / HELLO
    text = hello.read_text()
    hello.write_text(
        text.replace("\nimport ", "\n# a comment stitched back\nimport ", 1)
    )
    assert stitch(repo, hello) != []
    data = chapter.read_bytes()
    assert b"# a comment stitched back" in data
    if newline == "\r\n":
        assert data.count(b"\n") == data.count(b"\r\n")  # no bare LF anywhere
    else:
        assert b"\r" not in data
    assert main(["--root", str(repo), "tangle", "--check"]) == 0


# --- every command takes --root before or after its name ------------------------------


@pytest.mark.parametrize(
    "command", [["check"], ["tangle", "--check"], ["notebooks", "--check"]]
)
def test_root_works_before_and_after_the_subcommand(
    minirepo, tmp_path, capsys, command
):
    assert main(["--root", str(minirepo), *command]) == 0
    assert main([*command, "--root", str(minirepo)]) == 0
    # the last one wins
    assert (
        main(["--root", str(minirepo), *command, "--root", str(tmp_path / "nowhere")])
        == 1
    )
    assert "Traceback" not in capsys.readouterr().err


# --- a killed `tools results` leaves nothing that the next one does not clean or name

DEAD_PID = 2**22 + 12345  # above Linux's pid_max default: no process has it


def plant_leftover(slug: Path, name: str, inside: str = "new") -> Path:
    """A staging folder as a killed commit leaves it: the marker, and the new results
    folder (or, killed mid-swap, the previous one as `old`)."""
    folder = slug / name
    folder.mkdir()
    outputs.write_marker(folder, writer.KIND)
    shutil.copytree(slug / "default", folder / inside)
    return folder


def plant_leftovers(repo: Path) -> tuple[Path, Path, Path]:
    slug = repo / "results" / "ch0-demo"
    staging = plant_leftover(slug, f".default.partial-{DEAD_PID}-abc_1234")
    old = plant_leftover(slug, f".default.partial-{DEAD_PID}-def_5678", "old")
    # its target is missing: the last copy
    lost = plant_leftover(slug, f".gone.partial-{DEAD_PID}-ghi_9012", "old")
    return staging, old, lost


def test_the_checker_names_a_leftover_of_an_interrupted_results_run(repo, capsys):
    staging, _, _ = plant_leftovers(repo)
    assert main(["--root", str(repo), "check"]) == 1
    err = capsys.readouterr().err
    assert (
        f"DRIFT: results/ch0-demo/{staging.name}: left by an interrupted `python -m"
        " tools results`" in err
    )


def test_the_next_results_run_removes_staged_leftovers_and_keeps_a_last_copy(
    repo, capsys
):
    from tools.landing import report_leftovers

    staging, old, lost = plant_leftovers(repo)
    # ours, mid-commit
    live = plant_leftover(
        repo / "results" / "ch0-demo", f".default.partial-{os.getpid() + 0}-live_123"
    )
    # not made by the project (no marker)
    foreign = repo / "results" / "ch0-demo" / ".default.partial-mine"
    foreign.mkdir()

    class Run:
        folder = "results/ch0-demo/default"

    report_leftovers(repo, [Run()])
    out = capsys.readouterr()
    assert not staging.exists() and not old.exists()
    assert (
        lost.is_dir()
        and f"{lost.name}/ holds the previous results of 'gone'" in out.err
    )
    assert foreign.is_dir()
    assert not live.exists()  # this very process is not mid-commit while it cleans up
    assert f"removed: results/ch0-demo/{staging.name}/" in out.out


# --- found by a sweep of bad inputs ---------------------------------------------------


def test_a_folder_named_like_a_chapter_is_no_chapter(repo):
    (repo / "chapters" / "drafts.md").mkdir()
    assert main(["--root", str(repo), "tangle", "--check"]) == 0
    assert main(["--root", str(repo), "check"]) == 0


@pytest.mark.parametrize(
    "command, blocker",
    [(["tangle"], "curriculum/demo/exercises"), (["notebooks"], "notebooks")],
)
def test_a_file_where_a_folder_must_go_is_one_line_per_target_and_nothing_is_written(
    repo, capsys, command, blocker
):
    shutil.rmtree(repo / blocker)
    (repo / blocker).write_text("a file in the way\n")
    # something to write
    (repo / DEMO).write_text(
        (repo / DEMO)
        .read_text()
        .replace("x: float", "value: float")
        .replace("2 * x if", "2 * value if")
        .replace("else x", "else value")
    )
    before = snapshot(repo)
    assert main(["--root", str(repo), *command]) == 1
    err = capsys.readouterr().err
    assert (
        err.startswith(f"error: {blocker}: is a file, so ") and "Traceback" not in err
    ), err
    assert snapshot(repo) == before


@pytest.mark.parametrize(
    "command", [["tangle", "--check"], ["notebooks", "--check"], ["results"], ["check"]]
)
def test_no_command_passes_over_a_repo_without_chapters(tmp_path, capsys, command):
    (tmp_path / "chapters").mkdir()
    assert main(["--root", str(tmp_path), *command]) == 1
    assert capsys.readouterr().err.startswith(
        f"error: {tmp_path / 'chapters'}: no chapters here"
    )


def test_a_chapter_that_links_out_of_the_repo_is_refused(repo, tmp_path, capsys):
    outside = tmp_path / "elsewhere.md"
    shutil.copy(repo / DEMO, outside)
    (repo / "chapters" / "linked.md").symlink_to(outside)
    before = snapshot(repo)
    assert main(["--root", str(repo), "tangle"]) == 1
    err = capsys.readouterr().err
    assert (
        err.startswith(
            "error: chapters/linked.md: is a link to a file outside the repo"
        )
        and str(tmp_path) not in err
    )
    assert snapshot(repo) == before


def test_two_wallclock_rows_for_one_tier_are_refused(repo, capsys):
    path = repo / "results" / "wallclock.csv"
    path.write_text(
        path.read_text()
        + "ch0-demo,default,cpu-laptop,measured,9.5,other machine,2026-12-14\n"
    )
    assert main(["--root", str(repo), "check"]) == 1
    assert (
        "DRIFT: results/wallclock.csv:4: a second row for ch0-demo/default/cpu-laptop"
        " (the first is line 2)" in capsys.readouterr().err
    )


def test_stitch_takes_a_repo_path_given_from_outside_the_repo(
    repo, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(["--root", str(repo), "stitch", HELLO]) == 0
    assert capsys.readouterr().out == f"stitch: {HELLO} has no edits to carry back\n"


def test_a_folder_named_like_a_notebook_is_left_alone(repo):
    (repo / "notebooks" / "drafts.ipynb").mkdir()
    assert main(["--root", str(repo), "notebooks", "--check"]) == 0
    assert main(["--root", str(repo), "check"]) == 0


def test_a_book_config_that_is_not_yaml_is_one_line(repo, capsys):
    (repo / "book").mkdir(exist_ok=True)
    (repo / "book" / "_config.yml").write_text("sphinx: [\n")
    assert main(["--root", str(repo), "notebooks"]) == 1
    err = capsys.readouterr().err
    assert (
        err.startswith("error: book/_config.yml:2: not valid YAML (")
        and len(err.splitlines()) == 1
    ), err


def test_a_run_whose_script_does_not_exist_fails_the_check_and_is_refused_before_running(
    repo, capsys
):
    chapter = repo / DEMO
    chapter.write_text(
        chapter.read_text().replace(
            "  runs:\n", "  runs:\n    other: {script: curriculum/nope.py}\n"
        )
    )
    assert main(["--root", str(repo), "check"]) == 1
    assert (
        "DRIFT: chapters/demo.md: run 'other' names curriculum/nope.py, which does not"
        " exist" in capsys.readouterr().err
    )
    before = snapshot(repo)
    assert main(["--root", str(repo), "results", "--run", "other"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(
        "error: curriculum/nope.py: the script of run ch0-demo/other does not exist"
    ), err
    assert snapshot(repo) == before
