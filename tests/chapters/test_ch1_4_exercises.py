"""Chapter 1.4's exercise checks fail on the exercises as shipped and pass once solved.

The solved files are derived here, not committed: exercise 1's solution is
dagger.py's own `data` region (its `add`), and exercise 2's is its PREDICTION filled
in. Exercise 1's check loads no demos and trains nothing; exercise 2's needs a run of
ex2_predict_iterations.py (--smoke here), so the tests that make one are marked slow.
Exercise 2's answer on the page is its own verdict applied to the committed runs.
"""

import importlib.util
import json
import re
import shutil
import subprocess
import sys

import pytest
from helpers import (
    REPO_ROOT,
    predicted,
    run_checks,
    smoke_run_into,
    with_region_of,
)

CHAPTER = REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.4_dagger"
EXERCISES = CHAPTER / "exercises" / "suggested"
PAGE = REPO_ROOT / "chapters" / "phase1_imitation" / "ch1.4_dagger.md"
RESULTS = REPO_ROOT / "results" / "ch1.4-dagger"
EX1, EX2 = "ex1_completion_aggregation.py", "ex2_predict_iterations.py"


def checks(*keywords, env=None):
    return run_checks(EXERCISES, *keywords, env=env)


def solved_ex1(folder):
    """Exercise 1 in FOLDER, solved with dagger.py's own `data` region."""
    reference = (CHAPTER / "dagger.py").read_text()
    (folder / EX1).write_text(
        with_region_of((EXERCISES / EX1).read_text(), reference, "data")
    )


def with_body(lines: str) -> str:
    """Exercise 1 with the YOUR CODE block of add() replaced by LINES (indented)."""
    text = (EXERCISES / EX1).read_text()
    text, count = re.subn(
        r"    # ---- YOUR CODE.*\n    # frames\[.*\n    raise NotImplementedError.*\n",
        lines,
        text,
    )
    assert count == 1
    return text


def test_the_exercise_files_are_what_the_chapter_tangles():
    from tools.chapter import parse_chapter
    from tools.tangle import check_tangled, planned_files

    chapter = parse_chapter(PAGE, REPO_ROOT)
    assert check_tangled(REPO_ROOT, chapter) == []
    written = {path.rsplit("/", 1)[-1] for path in planned_files(chapter)}
    assert {EX1, EX2, "checks.py", "dagger.py"} == written
    # exercise 1 differs from dagger.py in its `data` region alone
    dagger = (CHAPTER / "dagger.py").read_text()
    ex1 = (EXERCISES / EX1).read_text()

    def code(text):  # the lines below the header, region markers left out
        return [line for line in text.splitlines()[1:] if not line.startswith("# %% ")]

    assert code(with_region_of(ex1, dagger, "data")) == code(dagger)
    assert body() in dagger  # the lines the tests below vary are dagger.py's add()


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """A folder of solved exercises and the outputs of a solved ex2 smoke run."""
    folder = tmp_path_factory.mktemp("solved")
    for path in EXERCISES.glob("*.py"):
        shutil.copy(path, folder / path.name)
    solved_ex1(folder)
    outputs = predicted(
        EXERCISES / EX2, folder, {"disagreement": "falls", "best_iteration": 1}
    )
    smoke_run_into(folder / EX2, outputs / "ch1.4-dagger-ex2")
    return folder, outputs


@pytest.mark.slow
def test_every_check_passes_on_the_solved_exercises(solved):
    folder, outputs = solved
    proc = checks(
        "ex1",
        "ex2",
        env={"EXERCISE_DIR": str(folder), "EXERCISE_OUTPUTS": str(outputs)},
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "2 passed" in proc.stdout


def test_ex1_passes_on_the_chapters_own_data_region(tmp_path):
    solved_ex1(tmp_path)
    proc = checks("ex1", env={"EXERCISE_DIR": str(tmp_path)})
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "1 passed" in proc.stdout


def test_ex1_as_shipped_fails_in_one_line():
    proc = checks("ex1")
    assert proc.returncode == 1
    assert "ex1: add(frames, 1) raised NotImplementedError" in proc.stdout


SOLUTION = (  # dagger.py's add(), with {ids}, {split} and {added} to vary
    '    seeds = np.unique(frames["seed"])\n'
    "    new_ids = {ids}\n"
    "    to_val = {split}\n"
    '    rows = {{"obs": frames["obs"], "action": frames["action"], '
    '"episode": new_ids,\n'
    '            "added": {added}, "seed": frames["seed"],\n'
    '            "val": np.isin(frames["seed"], to_val)}}\n'
    "    for key, column in rows.items():\n"
    "        data[key] = np.concatenate([data[key], column])\n"
)
IDS = 'data["episode"].max() + 1 + np.searchsorted(seeds, frames["seed"])'
SPLIT = "rng.permutation(seeds)[: max(1, len(seeds) // 10)]"
ADDED = "np.full(len(new_ids), iteration)"


def body(ids=IDS, split=SPLIT, added=ADDED) -> str:
    return SOLUTION.format(ids=ids, split=split, added=added)


@pytest.mark.parametrize(
    ("lines", "said"),
    [
        (body(), None),  # the chapter's own lines, written in the exercise: it passes
        ("    pass\n", "data['obs'] holds 27 rows, not 27 + "),  # nothing joined
        (body(ids='frames["seed"]'), "not one a reset seed, counting on from"),
        (  # ids that start over at 0: they collide with the demos'
            body(ids='np.searchsorted(seeds, frames["seed"])'),
            "carry an episode id data already had",
        ),
        (body(added="np.zeros(len(new_ids), np.int64)"), "`added` must be 1"),
        (  # a tenth of the frames, not of the episodes
            body().replace(
                'np.isin(frames["seed"], to_val)',
                "rng.random(len(new_ids)) < 0.1",
            ),
            "an episode is split between training and validation",
        ),
        (body(split="seeds[:0]"), "0 of the 23 new episodes went to validation"),
        (
            body(split="rng.choice(seeds, max(1, len(seeds) // 10), replace=False)"),
            "but not the ones the chapter draws",
        ),
        (  # the chapter's draw, and one draw more
            body(split=f"({SPLIT}, rng.random())[0]"),
            "drew more from rng than the split needs",
        ),
        (  # one column left behind
            body().replace(
                "        data[key] = np.concatenate([data[key], column])\n",
                '        if key != "seed":\n'
                "            data[key] = np.concatenate([data[key], column])\n",
            ),
            "data['seed'] holds 27 rows",
        ),
    ],
)
def test_ex1_check_names_what_is_wrong(tmp_path, lines, said):
    (tmp_path / EX1).write_text(with_body(lines))
    proc = checks("ex1", env={"EXERCISE_DIR": str(tmp_path)})
    if said is None:
        assert proc.returncode == 0, proc.stdout[-2000:]
        return
    assert proc.returncode == 1, proc.stdout[-2000:]
    assert said in proc.stdout, proc.stdout[-2000:]


def test_ex2_as_shipped_asks_for_the_prediction_first():
    proc = checks("ex2")
    assert proc.returncode == 1
    assert (
        "ex2: PREDICTION is not filled in: disagreement must be 'falls' or "
        "'does not fall', not None" in proc.stdout
    )


@pytest.mark.slow
def test_ex2_check_refuses_a_run_made_before_the_prediction_changed(tmp_path, solved):
    folder, outputs = solved
    ex2 = (
        (folder / EX2).read_text().replace('"best_iteration": 1', '"best_iteration": 0')
    )
    (tmp_path / EX2).write_text(ex2)
    proc = checks(
        "ex2", env={"EXERCISE_DIR": str(tmp_path), "EXERCISE_OUTPUTS": str(outputs)}
    )
    assert proc.returncode == 1 and "predict first, then rerun" in proc.stdout


@pytest.mark.slow
def test_ex2_check_refuses_a_summary_that_disagrees_with_the_metrics(tmp_path, solved):
    folder, outputs = solved
    copy = tmp_path / "outputs"
    shutil.copytree(outputs, copy)
    summary = copy / "ch1.4-dagger-ex2" / "summary.txt"
    summary.write_text(summary.read_text().replace("measured:", "measured (edited):"))
    proc = checks(
        "ex2", env={"EXERCISE_DIR": str(folder), "EXERCISE_OUTPUTS": str(copy)}
    )
    assert (
        proc.returncode == 1 and "does not agree with its metrics.json" in proc.stdout
    )


@pytest.mark.slow
def test_ex2_run_records_every_iteration_and_its_verdict(solved):
    folder, outputs = solved
    metrics = json.loads((outputs / "ch1.4-dagger-ex2" / "metrics.json").read_text())
    assert len(metrics["iterations"]) == 2  # --smoke: iterations 0 and 1
    assert [it["labels"] for it in metrics["iterations"]] == [304, 604]
    assert metrics["eval_episodes"] == 5 and metrics["smoke"] is True
    assert metrics["prediction"] == {"disagreement": "falls", "best_iteration": 1}
    assert metrics["answer"] in "ABCDEFGH"


def ex2_module():
    spec = importlib.util.spec_from_file_location("ex2", EXERCISES / EX2)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def iterations(solved, disagreement):
    return [
        {"successes": s, "disagreement": d}
        for s, d in zip(solved, disagreement, strict=True)
    ]


@pytest.mark.parametrize(
    ("solved", "disagreement", "moved", "best"),
    [
        ((215, 267, 215, 247), (0.65, 0.57, 0.55, 0.53), "falls", 1),
        ((273, 251, 242, 211), (0.61, 0.57, 0.56, 0.57), "falls", 0),  # not monotone
        ((200, 210, 250, 250), (0.6, 0.7, 0.6, 0.6), "does not fall", 2),  # a tie
        ((200, 210, 220, 230), (0.5, 0.5, 0.5, 0.6), "does not fall", 3),
    ],
)
def test_ex2_verdict_applies_the_cards_rule(solved, disagreement, moved, best):
    verdict = ex2_module().verdict(iterations(solved, disagreement))
    assert (verdict["disagreement"], verdict["best_iteration"]) == (moved, best)


def predict_box() -> tuple[str, list[str]]:
    """The page's exercise 2 predict box: its :answer: and its options, in order."""
    page = PAGE.read_text()
    box = page[page.index("::::{predict}") :]
    answer = re.search(r"^:answer: (\w)$", box, re.M).group(1)
    options = [
        line[2:]
        for line in box[: box.index("+++")].splitlines()
        if line.startswith("- ")
    ]
    return answer, options


def test_ex2_answer_letters_name_the_pages_predict_options():
    """ANSWERS in ex2 and the predict box's options, in page order, say the same."""
    _, options = predict_box()
    assert len(options) == 8
    for (moved, best), letter in ex2_module().ANSWERS.items():
        option = options["ABCDEFGH".index(letter)]
        assert option.startswith(f"It {moved}; iteration {best}"), (letter, option)


def test_ex2_pages_answer_is_the_verdict_on_the_committed_run_it_repeats():
    """The page's answer is what ex2's own rule says of `default` (the command ex2
    runs, at --seed 0), and the other seeds give the answer the claim says."""
    module = ex2_module()
    answer, _ = predict_box()

    def verdict(run):
        stored = json.loads((RESULTS / run / "metrics.json").read_text())
        return module.verdict(stored["iterations_run"])["answer"]

    assert verdict("default") == answer == "B"
    assert verdict("seed-1") == verdict("seed-2") == "A"
    provenance = json.loads((RESULTS / "default" / "provenance.json").read_text())
    assert provenance["flags"] == ["--seed", "0"]  # dagger.py's defaults otherwise


def test_ex2_refuses_a_folder_that_is_not_its_own(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "summary.txt").write_text("MINE")
    proc = subprocess.run(
        [sys.executable, str(EXERCISES / EX2), "--smoke", "--out", str(mine)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )
    assert proc.returncode != 0
    assert "refusing to replace it" in proc.stderr.strip().splitlines()[-1]
    assert [p.name for p in mine.iterdir()] == ["summary.txt"]
    assert (mine / "summary.txt").read_text() == "MINE"
