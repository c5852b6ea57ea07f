"""Chapter 1.1's exercise checks prove something in both directions.

Every check in exercises/suggested/checks.py must pass on its solution and fail,
with its one-line verdict, on the exercise as shipped. ex3 and ex4 are checked against
real (--smoke) runs of their solutions; the committed reference runs are checked against
the rule the page states. The solved files are built from the page (`solutions` below):
exercise 1's is bc.py itself, exercise 2's is tangled to solutions/, and exercises 3 and
4's are views the chapter shows but never writes (a prediction away from the exercise).
"""

import ast
import difflib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT

pytestmark = pytest.mark.slow  # the exercise checks train bc.py

EXERCISES = (
    REPO_ROOT
    / "curriculum"
    / "phase1_imitation"
    / "ch1.1_bc"
    / "exercises"
    / "suggested"
)
CHAPTER = REPO_ROOT / "chapters" / "phase1_imitation" / "ch1.1_bc.md"
BC_PY = REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.1_bc" / "bc.py"
RESULTS = REPO_ROOT / "results" / "ch1.1-bc"


@pytest.fixture(scope="module")
def solutions(tmp_path_factory) -> Path:
    """A folder of solved exercises, named as the shipped ones, made from the
    chapter."""
    from tools.chapter import parse_chapter
    from tools.tangle import render_view

    folder = tmp_path_factory.mktemp("solutions")
    chapter = parse_chapter(CHAPTER, REPO_ROOT)
    for name in ("ex3", "ex4"):
        shipped = chapter.files[f"{name}.py"].path
        text = render_view(chapter, f"{name}-solution.py", shipped)
        (folder / Path(shipped).name).write_text(text)
    shutil.copy(BC_PY, folder / "ex1_bughunt_normalize_twice.py")  # the fix is bc.py
    shutil.copy(EXERCISES / "solutions" / "ex2_completion_rollout.py", folder)
    return folder


def check(
    name: str, exercise_dir: Path, outputs: Path | None = None
) -> subprocess.CompletedProcess:
    """`pytest checks.py -k NAME` as a learner runs it, on EXERCISE_DIR's files."""
    env = {
        **os.environ,
        "EXERCISE_DIR": str(exercise_dir),
        "PYTHONPATH": os.pathsep.join(
            [str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]
        ),
    }
    if outputs is not None:
        env["EXERCISE_OUTPUTS"] = str(outputs)
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            str(EXERCISES / "checks.py"),
            "-k",
            name,
            "-q",
            "-p",
            "no:cacheprovider",
            "-p",
            "no:randomly",
        ],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def passes(result: subprocess.CompletedProcess) -> bool:
    return result.returncode == 0 and " passed" in result.stdout


def failed_with(result: subprocess.CompletedProcess, words: str) -> bool:
    return (
        result.returncode == 1
        and words in result.stdout
        and "Traceback" not in result.stdout
    )


def smoke_run(script: Path, out: Path) -> None:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(
            [str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]
        ),
    }
    run = subprocess.run(
        [sys.executable, str(script), "--smoke", "--seed", "0", "--out", str(out)],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]


# ---- ex1: the bug hunt ---------------------------------------------------------------


def test_ex1_check_passes_on_the_solution(solutions):
    result = check("ex1", solutions)
    assert passes(result), result.stdout[-3000:]


def test_ex1_check_fails_on_the_shipped_bug_because_only_rollouts_differ():
    result = check("ex1", EXERCISES)
    assert failed_with(result, "ex1: losses match bc.py's, rollouts do not"), (
        result.stdout[-3000:]
    )


def region(path: Path, region_id: str) -> list[str]:
    text = path.read_text()
    start = text.index(f"# %% {region_id} ")
    end = text.find("\n# %% ", start + 1)
    return text[start : end if end > 0 else None].splitlines()[1:]


def test_ex1_is_bc_py_but_for_what_its_rollout_hands_the_policy():
    ex1 = EXERCISES / "ex1_bughunt_normalize_twice.py"
    diff = list(
        difflib.ndiff(region(BC_PY, "bc.py#rollout"), region(ex1, "ex1.py#rollout"))
    )
    removed = [line[2:].strip() for line in diff if line.startswith("- ")]
    added = [line[2:].strip() for line in diff if line.startswith("+ ")]
    assert removed == ["action = act(obs)  # obs -> action, for every episode at once"]
    assert len(added) == 2 and added[0].startswith("#")
    assert added[1] == "action = act(2.0 * (obs - obs_min) / obs_range - 1.0)"
    markers = [
        line.split()[2]
        for line in ex1.read_text().splitlines()
        if line.startswith("# %% ")
    ]
    assert [m for m in markers if not m.startswith("bc.py#")] == ["ex1.py#rollout"]


# ---- ex2: the rollout loop -----------------------------------------------------------


def test_ex2_check_passes_on_the_solution(solutions):
    result = check("ex2", solutions)
    assert passes(result), result.stdout[-3000:]


def test_ex2_check_fails_on_the_blank_rollout():
    result = check("ex2", EXERCISES)
    assert failed_with(result, "ex2: rollout() still raises NotImplementedError"), (
        result.stdout[-3000:]
    )


def test_ex2_check_fails_on_a_loop_that_drops_the_last_reward(tmp_path, solutions):
    # A classic off-by-one: stop adding rewards once done, the step that ends an episode
    # included. The returns then differ.
    solution = (solutions / "ex2_completion_rollout.py").read_text()
    broken = solution.replace(
        "        returns += reward\n",
        "        returns += np.where(done, 0.0, reward)\n",
    )
    assert broken != solution
    (tmp_path / "ex2_completion_rollout.py").write_text(broken)
    result = check("ex2", tmp_path)
    assert failed_with(result, "the return is"), result.stdout[-3000:]


# ---- ex3 and ex4: predict, run, check ------------------------------------------------

INVESTIGATIONS = {
    "ex3": ("ex3_data_vs_epochs.py", "ch1.1-bc-ex3"),
    "ex4": ("ex4_shove_sweep.py", "ch1.1-bc-ex4"),
}


@pytest.fixture(scope="module")
def solution_runs(tmp_path_factory, solutions):
    """--smoke runs of both solutions, as their checks expect to find them under
    outputs/."""
    outputs = tmp_path_factory.mktemp("outputs")
    for script, folder in INVESTIGATIONS.values():
        smoke_run(solutions / script, outputs / folder)
    return outputs


@pytest.mark.parametrize("name", INVESTIGATIONS)
def test_investigation_check_passes_on_its_solution_after_a_run(
    name, solution_runs, solutions
):
    result = check(name, solutions, solution_runs)
    assert passes(result), result.stdout[-3000:]


@pytest.mark.parametrize("name", INVESTIGATIONS)
def test_investigation_check_fails_while_the_prediction_is_blank(name, solution_runs):
    result = check(name, EXERCISES, solution_runs)
    assert failed_with(result, f"{name}: PREDICTION is not filled in"), result.stdout[
        -3000:
    ]


@pytest.mark.parametrize("name", INVESTIGATIONS)
def test_investigation_check_fails_without_a_run(name, tmp_path, solutions):
    result = check(name, solutions, tmp_path)
    assert failed_with(
        result, f"{name}: no {tmp_path / INVESTIGATIONS[name][1] / 'metrics.json'}"
    ), result.stdout[-3000:]


@pytest.mark.parametrize("name", INVESTIGATIONS)
def test_investigation_check_fails_when_outputs_disagree_with_what_the_run_printed(
    name, solution_runs, tmp_path, solutions
):
    folder = INVESTIGATIONS[name][1]
    shutil.copytree(solution_runs / folder, tmp_path / folder)
    summary = tmp_path / folder / "summary.txt"
    summary.write_text(
        summary.read_text().replace("0%", "90%", 1).replace("/2 ", "/3 ", 1)
    )
    result = check(name, solutions, tmp_path)
    assert failed_with(result, "does not agree with its metrics.json"), result.stdout[
        -3000:
    ]


@pytest.mark.parametrize("name", INVESTIGATIONS)
def test_investigation_check_fails_when_the_run_was_made_before_the_prediction(
    name, solution_runs, tmp_path, solutions
):
    folder = INVESTIGATIONS[name][1]
    shutil.copytree(solution_runs / folder, tmp_path / folder)
    metrics_file = tmp_path / folder / "metrics.json"
    metrics = json.loads(metrics_file.read_text())
    metrics["prediction"] = (
        None if name == "ex4" else {"winner": None, "loser_val_loss": None}
    )
    metrics_file.write_text(json.dumps(metrics))
    result = check(name, solutions, tmp_path)
    assert failed_with(result, "predict first, then rerun"), result.stdout[-3000:]


# ---- the reference runs, against what the page says ----------------------------------


def reference(run: str) -> dict:
    path = RESULTS / run / "metrics.json"
    if not path.is_file():
        pytest.fail(f"{path} is missing: run `make results`")
    return json.loads(path.read_text())


def shove_answer(metrics: dict) -> str:
    """The page's rule, written again from its prose (not imported from ex4)."""
    low, high = (
        metrics["policies"]["50"]["success_rate"],
        metrics["policies"]["200"]["success_rate"],
    )
    tau = 0.10
    gaps = [h - lo for lo, h in zip(low, high, strict=True)]
    if max(abs(g) for g in gaps[1:]) < tau:
        return "A"
    if gaps[-1] - gaps[0] >= tau:
        return "C"
    if gaps[0] - gaps[-1] >= tau:
        return "D"
    return "B"


def test_ex4_reference_answer_follows_the_rule_the_page_states():
    metrics = reference("ex4")
    assert (
        metrics["tau"] == 0.10
        and metrics["deltas"][0] == 0.0
        and len(metrics["deltas"]) >= 5
    )
    assert metrics["answer"] == shove_answer(metrics)


def test_ex3_reference_answer_names_the_winner_and_the_losers_val_loss():
    arms = reference("ex3")["arms"]
    winner = (
        "data"
        if (arms["data"]["success_rate"], arms["data"]["mean_episode_return"])
        >= (arms["epochs"]["success_rate"], arms["epochs"]["mean_episode_return"])
        else "epochs"
    )
    loser = "epochs" if winner == "data" else "data"
    higher = arms[loser]["final_val_loss"] > arms[winner]["final_val_loss"]
    letter = {
        ("data", True): "A",
        ("data", False): "B",
        ("epochs", True): "C",
        ("epochs", False): "D",
    }
    assert reference("ex3")["answer"] == letter[winner, higher]


def literal_prediction(path: Path):
    tree = ast.parse(path.read_text())
    return next(
        ast.literal_eval(node.value)
        for node in tree.body
        if isinstance(node, ast.Assign)
        and getattr(node.targets[0], "id", None) == "PREDICTION"
    )


def test_the_solutions_predict_what_the_reference_runs_measured(solutions):
    ex3, ex4 = reference("ex3"), reference("ex4")
    assert literal_prediction(solutions / "ex3_data_vs_epochs.py") == {
        "winner": ex3["winner"],
        "loser_val_loss": ex3["loser_val_loss"],
    }
    assert literal_prediction(solutions / "ex4_shove_sweep.py") == ex4["answer"]


def test_the_reference_runs_are_the_exercises_as_shipped():
    # make results runs the exercise files with their blank PREDICTION, at full size.
    for run in ("ex3", "ex4"):
        metrics = reference(run)
        assert metrics["prediction"] in (None, {"winner": None, "loser_val_loss": None})
        # the fixed starts
        assert not metrics["smoke"] and metrics["eval_episodes"] == 500


# ---- what the page's reveals say about the reference runs ----------------------------


def test_ex3_reveal_ten_times_the_epochs_overfits_and_ten_times_the_data_wins():
    # "the lowest training loss of the three runs and the highest validation loss";
    # "Ten times the demos ... brought the validation loss down with it, and solved the
    # most"
    metrics = reference("ex3")
    arms = metrics["arms"]
    assert min(arms, key=lambda a: arms[a]["final_train_loss"]) == "epochs"
    assert max(arms, key=lambda a: arms[a]["final_val_loss"]) == "epochs"
    assert arms["data"]["final_val_loss"] < arms["baseline"]["final_val_loss"]
    assert max(arms, key=lambda a: arms[a]["successes"]) == "data" == metrics["winner"]
    assert metrics["answer"] == "A"


def test_ex4_reveal_demo_count_dominates_and_the_shove_hardly_matters():
    # "The 200-demo policy leads at every shove size, and by about the same margin";
    # "the gap never moves by the rule's tau between no shove and the largest one".
    metrics = reference("ex4")
    low, high = (
        metrics["policies"]["50"]["success_rate"],
        metrics["policies"]["200"]["success_rate"],
    )
    gaps = [h - lo for lo, h in zip(low, high, strict=True)]
    assert all(gap > 0 for gap in gaps)
    assert abs(gaps[-1] - gaps[0]) < metrics["tau"]
    assert metrics["answer"] == "B"
