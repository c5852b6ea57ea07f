"""The drift checker without a build: clean trees pass, every mutation fails."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import MINIREPO, REPO_ROOT

from tools.chapter import parse_chapter
from tools.check import check
from tools.tangle import parse_tangled

CHAPTER = "chapters/demo.md"
TANGLED = [
    "curriculum/demo/hello.py",
    "curriculum/demo/exercises/ex1_replace_model.py",
    "curriculum/demo/exercises/ex2_add_report.py",
]
REGIONS = [r.id for r in parse_chapter(MINIREPO / CHAPTER, MINIREPO).regions.values()]


def check_but_notebooks(root: Path) -> tuple[list[str], list[str]]:
    """The checker's verdict less its notebook lines: a chapter or results edit also
    makes the notebook stale, which the notebook tests below check on their own."""
    failures, notes = check(root)
    return [f for f in failures if not f.startswith("notebooks/")], notes


def flip(text: str, start: int, end: int) -> str:
    """Change one letter or digit in text[start:end] (first one found) to a different
    one."""
    for i in range(start, end):
        if text[i].isalnum():
            return text[:i] + ("b" if text[i] == "a" else "a") + text[i + 1 :]
    raise AssertionError("nothing to flip")


def test_untouched_fixture_passes():
    failures, _ = check(MINIREPO)
    assert failures == []


def test_script_entry_point_gives_the_same_verdict():
    script = REPO_ROOT / "tools" / "check_prose_code_drift.py"
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("region_id", REGIONS)
def test_one_character_flipped_in_a_chapter_region_is_caught(repo, region_id):
    path = repo / CHAPTER
    region = parse_chapter(path, repo).regions[region_id]
    lines = path.read_text().splitlines(keepends=True)
    start = sum(map(len, lines[: region.body_start]))
    end = sum(map(len, lines[: region.body_end]))
    path.write_text(flip(path.read_text(), start, end))
    failures, _ = check_but_notebooks(repo)
    assert failures and all(region_id in f for f in failures)
    assert (
        "python -m tools tangle" in failures[0]
        and "python -m tools stitch" in failures[0]
    )
    assert failures[0].count("sha256:") == 2  # both hashes


@pytest.mark.parametrize(
    "file_rel, region_id",
    [
        (f, r.id)
        for f in TANGLED
        for r in parse_tangled((MINIREPO / f).read_text(), f).regions
    ],
)
def test_one_character_flipped_in_a_tangled_region_is_caught(repo, file_rel, region_id):
    path = repo / file_rel
    text = path.read_text()
    marker = text.index(f"# %% {region_id} ")
    body = text.index("\n", marker) + 1
    end = text.find("\n# %%", body)
    path.write_text(flip(text, body, end if end > 0 else len(text)))
    failures, _ = check_but_notebooks(repo)
    about_the_file = [f for f in failures if f.startswith(f"{file_rel}:")]
    assert len(about_the_file) == 1 and region_id in about_the_file[0]
    assert about_the_file[0].count("sha256:") == 2
    # hello.py is the script of the fixture's run: editing it also stales that result.
    assert len(failures) == (2 if file_rel == TANGLED[0] else 1)


def test_a_missing_tangled_file_is_caught(repo):
    (repo / TANGLED[1]).unlink()
    failures, _ = check_but_notebooks(repo)
    assert failures == [
        f"{TANGLED[1]}: missing (declared as ex1.py in {CHAPTER}:13); fix: `python -m"
        " tools tangle`"
    ]


def test_a_damaged_header_is_caught(repo):
    path = repo / TANGLED[0]
    path.write_text(path.read_text().replace("`python -m tools tangle`", "tangle", 1))
    failures, _ = check_but_notebooks(repo)
    assert failures and failures[0].startswith(f"{TANGLED[0]}:1: not a tangled file")


# --- results <-> code -----------------------------------------------------------------


def test_a_comment_edit_leaves_the_result_fresh(repo):
    path = repo / TANGLED[0]
    # Edit the chapter and the tangled file alike (as tangle would), adding only a
    # comment.
    for rel in (CHAPTER, TANGLED[0]):
        p = repo / rel
        p.write_text(
            p.read_text().replace(
                "    return 2 * x if 1 < 2 else x",
                "    # why: the demo\n    return 2 * x if 1 < 2 else x",
            )
        )
    from tools.cli import main

    assert main(["--root", str(repo), "tangle", "--force"]) == 0
    assert "# why: the demo" in path.read_text()
    failures, _ = check_but_notebooks(repo)
    assert failures == []


def test_a_logic_edit_makes_the_result_stale(repo):
    chapter = repo / CHAPTER
    chapter.write_text(
        chapter.read_text().replace(
            "return 2 * x if 1 < 2 else x", "return 2 * x if 1 > 2 else x"
        )
    )
    from tools.cli import main

    assert main(["--root", str(repo), "tangle"]) == 0
    failures, _ = check_but_notebooks(repo)
    assert len(failures) == 1
    assert failures[0].startswith(
        "results/ch0-demo/default/provenance.json: stale: curriculum/demo/hello.py"
    )
    assert failures[0].count("ast-sha256:") == 2 and "make results" in failures[0]


def test_a_result_that_records_no_code_fails(repo):
    path = repo / "results/ch0-demo/default/provenance.json"
    provenance = json.loads(path.read_text())
    del provenance["code"]
    path.write_text(json.dumps(provenance))
    failures, _ = check_but_notebooks(repo)
    assert failures == [
        "results/ch0-demo/default/provenance.json: records no code fingerprints; "
        "fix: `make results` (reruns default)"
    ]


def test_a_chapter_without_results_says_so(repo):
    shutil.rmtree(repo / "results")
    chapter = repo / CHAPTER
    text = chapter.read_text()
    text = text[: text.index("The run measured")] + text[text.index("## Exercises") :]
    text = text[: text.index("::::{predict}")] + text[text.index("```{colophon}") :]
    chapter.write_text(
        text.replace(
            '  runs:\n    default: {script: hello.py, flags: "--seed 0"}\n', ""
        )
    )
    failures, notes = check_but_notebooks(repo)
    assert failures == [] and f"{CHAPTER}: no results declared" in notes


# --- page <-> results -----------------------------------------------------------------


@pytest.mark.parametrize(
    "old, new, key",
    [
        (
            "{result}`default/success_rate:.0%` over",
            "{result}`default/succes_rate:.0%` over",
            "succes_rate",
        ),
        ("final loss = final_loss:.4f", "final loss = final_los:.4f", "final_los"),
        (":answer-from: default/best_option", ":answer-from: default/best", "best"),
    ],
)
def test_a_page_reference_to_a_missing_key_is_caught(repo, old, new, key):
    chapter = repo / CHAPTER
    chapter.write_text(chapter.read_text().replace(old, new))
    failures, _ = check_but_notebooks(repo)
    assert (
        len(failures) == 1
        and failures[0].startswith(f"{CHAPTER}:")
        and f"no key {key!r}" in failures[0]
    )


def test_a_measured_wallclock_row_without_its_machine_is_refused(repo):
    path = repo / "results" / "wallclock.csv"
    path.write_text(path.read_text().replace("fixture runner (2-core x86_64)", ""))
    failures, _ = check_but_notebooks(repo)
    assert failures == [
        "results/wallclock.csv:2: a measured row needs minutes > 0, the machine and the"
        " date"
    ]


# --- results bind files; nothing outlives its chapter; nothing to check is an error ---

RUN = "results/ch0-demo/default"


def test_a_hand_edited_metrics_value_fails_the_check(repo):
    path = repo / RUN / "metrics.json"
    path.write_text(
        path.read_text().replace('"success_rate": 0.6', '"success_rate": 1.0')
    )
    failures, _ = check_but_notebooks(repo)
    assert len(failures) == 1 and failures[0].startswith(
        f"{RUN}/provenance.json: metrics.json is sha256:"
    )
    assert "edited after the run?" in failures[0]


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda p: p.unlink(), "provenance.json: missing"),
        (lambda p: p.write_text("{not json"), "provenance.json:1: not valid JSON"),
        (lambda p: p.write_text("[]"), "provenance.json:1: must be a JSON object"),
    ],
)
def test_a_run_whose_provenance_is_missing_or_unreadable_fails(repo, damage, message):
    damage(repo / RUN / "provenance.json")
    failures, _ = check_but_notebooks(repo)
    assert len(failures) == 1 and failures[0].startswith(f"{RUN}/{message}")


def test_a_file_in_a_results_folder_that_no_run_wrote_fails(repo):
    (repo / RUN / "extra.json").write_text("{}")
    failures, _ = check_but_notebooks(repo)
    assert (
        len(failures) == 1 and "extra.json is not an artifact of the run" in failures[0]
    )


@pytest.mark.parametrize(
    "orphan", ["results/ch0-demo/undeclared", "results/no-such-chapter"]
)
def test_a_result_set_no_chapter_declares_is_drift(repo, orphan):
    (repo / orphan).mkdir()
    failures, _ = check_but_notebooks(repo)
    assert len(failures) == 1 and failures[0].startswith(f"{orphan}: ")


def test_a_tangled_file_no_chapter_declares_is_drift(repo):
    chapter = repo / CHAPTER
    text = chapter.read_text()
    start = text.index("    ex2.py:")
    chapter.write_text(text[:start] + text[text.index("  runs:") :])
    text = chapter.read_text()
    chapter.write_text(
        text[: text.index("```{code-cell} python\n:region: ex2.py#report")]
        + text[text.index("```{colophon}") :]
    )
    failures, _ = check_but_notebooks(repo)
    assert failures and failures[-1].startswith(
        f"{TANGLED[2]}: a tangled file no chapter declares"
    )


def test_a_hand_edit_to_a_notebook_code_cell_fails_the_check(repo):
    path = repo / "notebooks" / "ch0-demo.ipynb"
    notebook = json.loads(path.read_text())
    cell = next(
        c
        for c in notebook["cells"]
        if c["cell_type"] == "code" and "region" in c["metadata"]
    )
    cell["source"] = (
        cell["source"] + "\nprint('edited')"
        if isinstance(cell["source"], str)
        else cell["source"] + ["\n"]
    )
    path.write_text(json.dumps(notebook, indent=1) + "\n")
    failures, _ = check(repo)
    assert failures == [
        "notebooks/ch0-demo.ipynb: differs from what its chapter makes (edited by hand,"
        " or the chapter or results changed); fix: `python -m tools notebooks`"
    ]


def test_a_root_that_does_not_exist_is_an_error_not_agreement(tmp_path, capsys):
    from tools.cli import main

    assert main(["--root", str(tmp_path / "nonexistent"), "check"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "no such folder" in err and "agree" not in err


def test_a_repo_without_chapters_is_an_error_not_agreement(repo, capsys):
    from tools.cli import main

    shutil.rmtree(repo / "chapters")
    assert main(["--root", str(repo), "check"]) == 1
    assert "no chapters here" in capsys.readouterr().err


def test_every_committed_run_of_the_real_chapter_records_the_pusht_model():
    # Editing pusht.xml must mark chapter 1.1's results stale: the model is a recorded
    # data file of each run.
    root = REPO_ROOT
    for path in sorted((root / "results" / "ch1.1-bc").glob("*/provenance.json")):
        assert (
            "curriculum/common/envs/pusht/pusht.xml"
            in json.loads(path.read_text())["data_files"]
        ), path
