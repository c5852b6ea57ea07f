"""Chapter 1.2's exercise checks fail on the exercises as shipped and pass once solved.

The solved files are derived here, not committed: exercise 1's solution is chunking.py's
own `ensemble` region, and exercise 2's is its PREDICTION filled in.
"""

import shutil
import subprocess
import sys

import pytest
from helpers import REPO_ROOT, region_span, run_checks, with_region_of

pytestmark = pytest.mark.slow  # exercise 2 runs chunking.py three times (smoke)

CHAPTER = REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.2_chunking"
EXERCISES = CHAPTER / "exercises" / "suggested"
EX1, EX2 = "ex1_completion_ensemble.py", "ex2_predict_chunk_sweep.py"


def region(text: str, name: str) -> tuple[int, int]:
    return region_span(text, name)


def solved_ex1(text: str) -> str:
    return with_region_of(text, (CHAPTER / "chunking.py").read_text(), "ensemble")


def checks(*keywords, env=None):
    return run_checks(EXERCISES, *keywords, env=env)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """A folder of solved exercises and the outputs of a solved ex2 smoke run."""
    folder = tmp_path_factory.mktemp("solved")
    for path in EXERCISES.glob("*.py"):
        shutil.copy(path, folder / path.name)
    (folder / EX1).write_text(solved_ex1((EXERCISES / EX1).read_text()))
    ex2 = (EXERCISES / EX2).read_text()
    ex2 = ex2.replace('"most_solved": None', '"most_solved": 4').replace(
        '"stalls": None', '"stalls": "fall"'
    )
    (folder / EX2).write_text(ex2)
    outputs = folder / "outputs"
    proc = subprocess.run(
        [
            sys.executable,
            str(folder / EX2),
            "--smoke",
            "--out",
            str(outputs / "ch1.2-chunking-ex2"),
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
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


def test_ex1_as_shipped_fails_in_one_line(solved):
    proc = checks("ex1")
    assert proc.returncode == 1
    assert "ex1: ensembled(1 chunks, m=0.01) raised NotImplementedError" in proc.stdout


@pytest.mark.parametrize(
    "mutation, hint",
    [
        # the newest chunk's first action: what an unensembled policy would run
        ("return recent[-1][:, 0]", "that is the newest chunk's first action"),
        # weights the wrong way round: the newest plan weighs most for m > 0
        (
            (
                "predictions = np.stack([chunk[:, len(recent) - 1 - j] for j, chunk in"
                " enumerate(recent)])\n    weights = np.exp(m *"
                " np.arange(len(recent)))[:, None, None]\n    return (weights *"
                " predictions).sum(axis=0) / weights.sum()"
            ),
            "differs from ACT's rule",
        ),
        # every chunk's first entry instead of its entry for this step
        (
            (
                "predictions = np.stack([chunk[:, 0] for chunk in recent])\n    weights"
                " = np.exp(-m * np.arange(len(recent)))[:, None, None]\n    return"
                " (weights * predictions).sum(axis=0) / weights.sum()"
            ),
            "differs from ACT's rule",
        ),
    ],
)
def test_ex1_check_catches_wrong_ensembles(tmp_path, solved, mutation, hint):
    folder, _ = solved
    text = (folder / EX1).read_text()
    a, b = region(text, "ensemble")
    body = text[a:b]
    doc_end = body.index('"""', body.index('"""') + 3) + 3
    (tmp_path / EX1).write_text(
        text[:a] + body[:doc_end] + "\n    " + mutation + "\n\n\n" + text[b:]
    )
    proc = checks("ex1", env={"EXERCISE_DIR": str(tmp_path)})
    assert proc.returncode == 1 and hint in proc.stdout, proc.stdout[-2000:]


def test_ex2_as_shipped_asks_for_the_prediction_first():
    proc = checks("ex2")
    assert proc.returncode == 1
    assert (
        "ex2: PREDICTION is not filled in: most_solved must be 1, 4 or 16"
        in proc.stdout
    )


def test_ex2_check_refuses_a_run_made_before_the_prediction_changed(tmp_path, solved):
    folder, outputs = solved
    ex2 = (folder / EX2).read_text().replace('"stalls": "fall"', '"stalls": "rise"')
    (tmp_path / EX2).write_text(ex2)
    proc = checks(
        "ex2", env={"EXERCISE_DIR": str(tmp_path), "EXERCISE_OUTPUTS": str(outputs)}
    )
    assert proc.returncode == 1 and "predict first, then rerun" in proc.stdout


def test_ex2_check_refuses_a_summary_that_disagrees_with_the_metrics(tmp_path, solved):
    folder, outputs = solved
    copy = tmp_path / "outputs"
    shutil.copytree(outputs, copy)
    summary = copy / "ch1.2-chunking-ex2" / "summary.txt"
    summary.write_text(summary.read_text().replace("measured:", "measured (edited):"))
    proc = checks(
        "ex2", env={"EXERCISE_DIR": str(folder), "EXERCISE_OUTPUTS": str(copy)}
    )
    assert (
        proc.returncode == 1 and "does not agree with its metrics.json" in proc.stdout
    )
