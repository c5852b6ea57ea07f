"""Chapter 0.4's exercise checks fail on the exercises as shipped and pass once solved.

The solved files are derived here, not committed: exercise 1's solution is habits.py's
own `operator` region, and exercise 2's is its PREDICTION filled in.
"""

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

pytestmark = pytest.mark.slow  # exercise 2 runs habits.py four times (smoke)

CHAPTER = REPO_ROOT / "curriculum" / "phase0_foundations" / "ch0.4_teleop"
EXERCISES = CHAPTER / "exercises" / "suggested"
EX1, EX2 = "ex1_completion_lag.py", "ex2_predict_habits.py"


def checks(*keywords, env=None):
    return run_checks(EXERCISES, *keywords, env=env)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """A folder of solved exercises and the outputs of a solved ex2 smoke run."""
    folder = tmp_path_factory.mktemp("solved")
    for path in EXERCISES.glob("*.py"):
        shutil.copy(path, folder / path.name)
    reference = (CHAPTER / "habits.py").read_text()
    (folder / EX1).write_text(
        with_region_of((EXERCISES / EX1).read_text(), reference, "operator")
    )
    outputs = predicted(
        EXERCISES / EX2, folder, {"costs_most": "lag", "pause_stalls": "more"}
    )
    smoke_run_into(folder / EX2, outputs / "ch0.4-teleop-ex2")
    return folder, outputs


def test_every_check_passes_on_the_solved_exercises(solved):
    folder, outputs = solved
    proc = checks(
        "ex1",
        "ex2",
        env={"EXERCISE_DIR": str(folder), "EXERCISE_OUTPUTS": str(outputs)},
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "2 passed" in proc.stdout


def test_ex1_as_shipped_fails_in_one_line():
    proc = checks("ex1")
    assert proc.returncode == 1
    assert (
        "ex1: --habit lag --strength 0.5 from seed 0 raised NotImplementedError"
        in proc.stdout
    )


@pytest.mark.parametrize(
    "mutation",
    [
        "sent = self.strength * wanted + (1.0 - self.strength) * self.sent",  # swapped
        "sent = self.strength * self.sent + wanted",  # not a weighted mean
        "sent = wanted",  # no lag at all
    ],
)
def test_ex1_check_catches_a_wrong_lag(tmp_path, mutation):
    text = (EXERCISES / EX1).read_text()
    text = re.sub(
        r"            # ---- YOUR CODE.*\n            raise NotImplementedError.*\n",
        f"            {mutation}\n",
        text,
    )
    assert mutation in text
    (tmp_path / EX1).write_text(text)
    proc = checks("ex1", env={"EXERCISE_DIR": str(tmp_path)})
    assert proc.returncode == 1, proc.stdout[-2000:]
    assert "differs from the chapter's" in proc.stdout


def test_ex2_as_shipped_asks_for_the_prediction_first():
    proc = checks("ex2")
    assert proc.returncode == 1
    assert (
        "ex2: PREDICTION is not filled in: costs_most must be 'pause', 'noise' or 'lag'"
        in proc.stdout
    )


def test_ex2_check_refuses_a_run_made_before_the_prediction_changed(tmp_path, solved):
    folder, outputs = solved
    ex2 = (
        (folder / EX2)
        .read_text()
        .replace('"pause_stalls": "more"', '"pause_stalls": "fewer"')
    )
    (tmp_path / EX2).write_text(ex2)
    proc = checks(
        "ex2", env={"EXERCISE_DIR": str(tmp_path), "EXERCISE_OUTPUTS": str(outputs)}
    )
    assert proc.returncode == 1 and "predict first, then rerun" in proc.stdout


def test_ex2_check_refuses_a_summary_that_disagrees_with_the_metrics(tmp_path, solved):
    folder, outputs = solved
    copy = tmp_path / "outputs"
    shutil.copytree(outputs, copy)
    summary = copy / "ch0.4-teleop-ex2" / "summary.txt"
    summary.write_text(summary.read_text().replace("measured:", "measured (edited):"))
    proc = checks(
        "ex2", env={"EXERCISE_DIR": str(folder), "EXERCISE_OUTPUTS": str(copy)}
    )
    assert (
        proc.returncode == 1 and "does not agree with its metrics.json" in proc.stdout
    )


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
