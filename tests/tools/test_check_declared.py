"""False greens of `check` that once passed: results that do not match what the chapter
declares now (flags, `keep:`, the script's import closure), results that are links,
wall-clock rows and plot bins that mean nothing, claims that cannot fail.

Every test changes a temp copy (of the fixture repo, or of the real chapter and its
results) and compares the checker's verdict with the untouched copy's, so none depends
on committed numbers.
"""

import json
import os
import shutil
from pathlib import Path

import pytest
from helpers import REPO_ROOT

from tools import claims
from tools.chapter import parse_chapter
from tools.check import check, check_results
from tools.fingerprint import artifact_fingerprint
from tools.provenance import declaration_problems

CHAPTER = "chapters/demo.md"
RUN = "results/ch0-demo/default"
REAL = "chapters/phase1_imitation/ch1.1_bc.md"


def verdict(root: Path) -> list[str]:
    """The checker's failures less its notebook lines (a chapter edit also stales the
    notebook)."""
    failures, _ = check(root)
    return [f for f in failures if not f.startswith("notebooks/")]


def provenance(root: Path, run: str = RUN) -> dict:
    return json.loads((root / run / "provenance.json").read_text())


def write_provenance(root: Path, data: dict, run: str = RUN) -> None:
    (root / run / "provenance.json").write_text(json.dumps(data, indent=2))


# --- 1. the run as declared -----------------------------------------------------------


@pytest.mark.parametrize(
    "flags",
    ["--seed 5 --epochs 2", "--seed 1", "", "--seed 0 --seed 0", "--seed  0 --smoke"],
)
def test_a_run_whose_declared_flags_changed_is_not_green(repo, flags):
    chapter = repo / CHAPTER
    chapter.write_text(
        chapter.read_text().replace('flags: "--seed 0"}', f'flags: "{flags}"}}', 1)
    )
    failures = verdict(repo)
    assert len(failures) == 1, failures
    assert failures[0].startswith(f"{RUN}/provenance.json: records the command ")
    assert "make results" in failures[0]


def test_flags_or_command_edited_in_provenance_are_not_green(repo):
    data = provenance(repo)
    write_provenance(repo, {**data, "flags": ["--seed", "1"]})
    assert len(verdict(repo)) == 1
    write_provenance(
        repo, {**data, "command": data["command"].replace("0 --out", "1 --out")}
    )
    assert len(verdict(repo)) == 1
    write_provenance(repo, data)
    assert verdict(repo) == []


# --- 4. results are plain files inside the repo ---------------------------------------


def test_a_run_folder_that_links_out_of_the_repo_is_not_green(repo, tmp_path):
    outside = tmp_path / "outside"
    shutil.copytree(repo / RUN, outside)
    shutil.rmtree(repo / RUN)
    os.symlink(outside, repo / RUN)
    failures = verdict(repo)
    assert failures == [
        f"{RUN}: a link; results are plain folders and files inside the repo"
    ]


def test_a_slug_folder_that_links_out_of_the_repo_is_not_green(repo, tmp_path):
    shutil.copytree(repo / "results/ch0-demo", tmp_path / "outside")
    shutil.rmtree(repo / "results/ch0-demo")
    os.symlink(tmp_path / "outside", repo / "results/ch0-demo")
    failures = verdict(repo)
    assert failures and all(f.startswith("results/ch0-demo: a link") for f in failures)


@pytest.mark.parametrize("target", ["folder", "file"])
def test_a_link_inside_a_run_folder_is_not_green_and_hides_nothing(
    repo, tmp_path, target
):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "unlisted.json").write_text("{}")
    link = repo / RUN / "extra"
    os.symlink(outside if target == "folder" else outside / "unlisted.json", link)
    failures = verdict(repo)
    assert (
        len(failures) == 1 and "extra is a link: results are plain files" in failures[0]
    )


def test_a_results_folder_that_is_a_link_is_not_green(repo, tmp_path):
    shutil.move(repo / "results", tmp_path / "results")
    os.symlink(tmp_path / "results", repo / "results")
    failures = verdict(repo)
    assert failures and failures[0].startswith("results: a link")


# --- 6. provenance lists the script's whole import closure ----------------------------


@pytest.fixture(scope="module")
def real(tmp_path_factory) -> Path:
    """A copy of the real chapters, code and results (no notebooks, no site)."""
    root = tmp_path_factory.mktemp("real")
    for part in ["chapters", "curriculum", "results", "book"]:
        shutil.copytree(
            REPO_ROOT / part, root / part, ignore=shutil.ignore_patterns("__pycache__")
        )
    return root


def real_runs(root: Path) -> list[str]:
    chapter = parse_chapter(root / REAL, root)
    found = [r for r in chapter.runs if (root / "results" / chapter.slug / r).is_dir()]
    assert found, "the real chapter has no committed runs to test against"
    return found


def test_every_entry_removed_from_code_or_data_files_of_a_real_run_is_caught(real):
    chapter = parse_chapter(real / REAL, real)
    closures = {}
    for run in real_runs(real):
        data = provenance(real, f"results/{chapter.slug}/{run}")
        assert declaration_problems(real, chapter, run, data, closures) == [], run
        for field in ("code", "data_files"):
            for entry in data[field]:
                removed = {
                    **data,
                    field: {k: v for k, v in data[field].items() if k != entry},
                }
                problems = declaration_problems(real, chapter, run, removed, closures)
                assert any(entry in p and "does not record" in p for p in problems), (
                    run,
                    entry,
                )
        # ... and an entry the closure does not hold is caught too
        added = {
            **data,
            "code": {**data["code"], "curriculum/not_imported.py": "ast-sha256:0"},
        }
        problems = declaration_problems(real, chapter, run, added, closures)
        assert any("curriculum/not_imported.py" in p for p in problems)


def test_a_removed_data_file_fails_the_whole_check(real, tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(real, root, symlinks=True)
    chapter = parse_chapter(root / REAL, root)
    run = next(
        r
        for r in real_runs(root)
        if provenance(root, f"results/{chapter.slug}/{r}")["data_files"]
    )
    rel = f"results/{chapter.slug}/{run}"
    before = check_results(root, chapter)[0]
    data = provenance(root, rel)
    write_provenance(root, {**data, "data_files": {}}, rel)
    after = check_results(root, chapter)[0]
    new = [f for f in after if f not in before]
    assert new and all(
        f.startswith(f"{rel}/provenance.json: data_files does not record") for f in new
    )


# --- 7. keep:, wallclock.csv ----------------------------------------------------------


def test_a_keep_entry_removed_while_results_hold_the_file_is_not_green(repo):
    (repo / RUN / "curve.csv").write_text("epoch,loss\n1,0.5\n")
    data = provenance(repo)
    data["artifacts"]["curve.csv"] = artifact_fingerprint(repo / RUN / "curve.csv")
    write_provenance(repo, data)
    chapter = repo / CHAPTER
    text = chapter.read_text()
    kept = text.replace(
        'flags: "--seed 0"}', 'flags: "--seed 0", keep: [curve.csv]}', 1
    )
    chapter.write_text(kept)
    assert verdict(repo) == []  # declared and held: green
    chapter.write_text(text)  # keep: removed, the file still held
    failures = verdict(repo)
    assert (
        len(failures) == 1
        and "holds curve.csv, which the run's keep: no longer lists" in failures[0]
    )
    chapter.write_text(kept.replace("[curve.csv]", "[curve.csv, other.csv]"))
    failures = verdict(repo)
    assert (
        len(failures) == 1
        and "does not hold other.csv, which keep: lists" in failures[0]
    )


WALLCLOCK_ROW = (
    "ch0-demo,default,cpu-laptop,measured,0.05,fixture runner (2-core"
    " x86_64),2026-12-14"
)


@pytest.mark.parametrize(
    "row, message",
    [
        (
            WALLCLOCK_ROW.replace("default", "nope"),
            "ch0-demo/nope is not a run any chapter declares",
        ),
        (
            WALLCLOCK_ROW.replace("ch0-demo", "ch9"),
            "ch9/default is not a run any chapter declares",
        ),
        (
            WALLCLOCK_ROW.replace("2026-12-14", "yesterday"),
            "date 'yesterday' is not a day",
        ),
        (
            WALLCLOCK_ROW.replace("2026-12-14", "2026-13-45"),
            "date '2026-13-45' is not a day",
        ),
        (WALLCLOCK_ROW.replace("2026-12-14", "9999-01-01"), "up to today"),
        (WALLCLOCK_ROW.replace("2026-12-14", "2026-12-14T01:00"), "YYYY-MM-DD"),
    ],
)
def test_a_wallclock_row_for_an_unknown_run_or_a_bad_date_is_not_green(
    repo, row, message
):
    path = repo / "results" / "wallclock.csv"
    path.write_text(path.read_text().replace(WALLCLOCK_ROW, row))
    failures = verdict(repo)
    assert len(failures) == 1 and failures[0].startswith("results/wallclock.csv:2")
    assert message in failures[0]


@pytest.mark.parametrize("kind", ["folder", "link"])
def test_a_folder_or_link_where_wallclock_csv_belongs_is_not_green(
    repo, tmp_path, kind
):
    path = repo / "results" / "wallclock.csv"
    if kind == "folder":
        path.unlink()
        path.mkdir()
    else:
        shutil.move(path, tmp_path / "wallclock.csv")
        os.symlink(tmp_path / "wallclock.csv", path)
    failures = verdict(repo)
    assert failures and all(
        f.startswith("results/wallclock.csv: must be a plain file") for f in failures
    )


# --- 7. plot bins ---------------------------------------------------------------------

PLOT = """
:::{{plot}} success-by-distance
:runs: default
:bins: {bins}
:alt: Success by distance.
The caption.
:::
"""


@pytest.mark.parametrize(
    "bins", ["0 0.3 0.1", "0 nan 0.3", "0 0.1 0.1", "0 inf", "0.1", "0 x"]
)
def test_unsorted_or_non_finite_plot_bins_are_not_green(repo, bins):
    chapter = repo / CHAPTER
    text = chapter.read_text()
    at = text.index("## Exercises")
    chapter.write_text(text[:at] + PLOT.format(bins=bins) + "\n" + text[at:])
    failures = verdict(repo)
    assert any(f.startswith(f"{CHAPTER}:") and "`:bins:`" in f for f in failures), (
        failures
    )


# --- 5. claims that cannot fail -------------------------------------------------------

CLAIM = ":::{{claim}}\n:holds: {holds}\nThe demo run solves most starts.\n:::\n"


@pytest.mark.parametrize(
    "holds",
    [
        "1 < 2",
        "{default/success_rate} == {default/success_rate}",
        "{default/success_rate} > 0.5 or 1",
        "{default/success_rate} - {default/success_rate} < 1",
        "{default/success_rate} < 1e15",
        (
            "abs({default/success_rate}) >= 0 or {default/eval_episodes} =="
            " {default/eval_episodes}"
        ),
        "{default/success_rate} * 0 == 0",
        "not ({default/final_loss} != {default/final_loss})",
        # true for every rate: a rate lies in [0, 1] (tools/results.py's `kind`)
        "{default/success_rate} >= 0",
        "{default/eval_episodes} >= 0",
    ],
)
def test_a_claim_that_cannot_fail_is_refused(repo, holds):
    chapter = repo / CHAPTER
    chapter.write_text(chapter.read_text() + "\n" + CLAIM.format(holds=holds))
    failures = verdict(repo)
    assert len(failures) == 1 and failures[0].startswith(f"{CHAPTER}:"), failures
    assert "cannot fail" in failures[0]


@pytest.mark.parametrize(
    "holds",
    [
        "{default/success_rate} > 0.5",
        "{default/success_rate} > 0.5 and 1 < 2",
        "{default/final_loss} < 1e6",
        "wilson_low({default/eval_episodes}, 10) > 0.2",
        "{default/final_loss} >= 0",
        "intervals_overlap(3, {default/eval_episodes}, 4, 5)",
    ],
)
def test_a_claim_that_depends_on_a_result_is_accepted(repo, holds):
    chapter = repo / CHAPTER
    chapter.write_text(chapter.read_text() + "\n" + CLAIM.format(holds=holds))
    assert verdict(repo) == []


def test_depends_on_names_exactly_the_results_that_can_change_the_outcome():
    values = {"a": 0.6, "b": 5, "c": 0.01}
    assert claims.depends_on("{a} > 0.5 and {b} == {b}", values) == ["a"]
    # in values order
    assert claims.depends_on("{a} > {c} and {b} < 10", values) == ["a", "b", "c"]
    # b alone cannot
    assert claims.depends_on("{a} > {c} or {b} < 3", values) == ["a", "c"]
    assert claims.depends_on("max({a}, 100) > 50", values) == []
    # a step of 1e-6 of it flips it
    assert claims.depends_on("{c} < 0.0100001", values) == ["c"]


# --- what check remembers within one run changes nothing ------------------------------


def test_the_shared_parse_is_left_as_parsed_and_gives_fresh_answers():
    import ast

    from tools import fingerprint, imports

    source = (
        '"""Reads data.csv."""\nimport os\n\n\ndef f():\n    """Doc."""\n    return'
        ' "m.xml"\n'
    )
    first = fingerprint.semantic_fingerprint(source)
    names, constants = imports.module_facts(source, "pkg/mod.py")
    assert names == ["os"] and {"Reads data.csv.", "Doc.", "m.xml"} <= set(constants)
    # docstrings back
    assert ast.dump(fingerprint.parsed(source)) == ast.dump(ast.parse(source))
    assert fingerprint.semantic_fingerprint(source) == first
    assert fingerprint.semantic_fingerprint(source.replace("Doc.", "Other.")) == first
    assert fingerprint.semantic_fingerprint(source.replace("m.xml", "n.xml")) != first
    with pytest.raises(SyntaxError) as error:
        imports.module_facts("def (:\n", "pkg/broken.py")
    assert error.value.filename == "pkg/broken.py"


def test_the_checker_loads_jupytext_without_a_jupyter_server():
    import subprocess
    import sys

    code = (
        "import sys; from tools import notebooks; "
        "assert notebooks.jupytext.reads('# x\\n', fmt='md').cells; "
        "assert 'tornado' not in sys.modules and 'jupyter_server' not in sys.modules; "
        "assert 'jupytext.sync_contentsmanager' not in sys.modules"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
