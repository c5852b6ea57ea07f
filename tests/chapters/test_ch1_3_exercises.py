"""Chapter 1.3's exercise checks fail on the exercises as shipped and pass once solved.

The solved files are derived here, not committed: exercise 1's solution is
diffusion.py's own `sample` region, and exercise 2's is its PREDICTION filled in.
Exercise 1's check trains nothing; exercise 2's needs a run of ex2_predict_steps.py
(--smoke here), so the tests that make one are marked slow.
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

CHAPTER = REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.3_diffusion"
EXERCISES = CHAPTER / "exercises" / "suggested"
EX1, EX2 = "ex1_completion_sampler.py", "ex2_predict_steps.py"


def checks(*keywords, env=None):
    return run_checks(EXERCISES, *keywords, env=env)


def solved_ex1(folder):
    """Exercise 1 in FOLDER, solved with diffusion.py's own `sample` region."""
    reference = (CHAPTER / "diffusion.py").read_text()
    (folder / EX1).write_text(
        with_region_of((EXERCISES / EX1).read_text(), reference, "sample")
    )


def with_loop(lines: str) -> str:
    """Exercise 1 with the YOUR CODE block replaced by LINES (already indented)."""
    text = (EXERCISES / EX1).read_text()
    text, count = re.subn(
        r"        # ---- YOUR CODE.*\n        # denoiser\(obs.*\n"
        r"        raise NotImplementedError.*\n",
        lines,
        text,
    )
    assert count == 1
    return text


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """A folder of solved exercises and the outputs of a solved ex2 smoke run."""
    folder = tmp_path_factory.mktemp("solved")
    for path in EXERCISES.glob("*.py"):
        shutil.copy(path, folder / path.name)
    solved_ex1(folder)
    outputs = predicted(
        EXERCISES / EX2, folder, {"fewest_steps": 5, "one_step_stalls": "more"}
    )
    smoke_run_into(folder / EX2, outputs / "ch1.3-diffusion-ex2")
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


def test_ex1_passes_on_the_chapters_own_sample_region(tmp_path):
    solved_ex1(tmp_path)
    proc = checks("ex1", env={"EXERCISE_DIR": str(tmp_path)})
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "1 passed" in proc.stdout


def test_ex1_as_shipped_fails_in_one_line():
    proc = checks("ex1")
    assert proc.returncode == 1
    assert "ex1: sample(obs, steps=1) raised NotImplementedError" in proc.stdout


LOOP = (
    "        for i in range(steps):\n"
    "            t = torch.full((len(obs),), {time}, device=device)\n"
    "            x = x + denoiser(obs, x, t){move}\n"
)


@pytest.mark.parametrize(
    ("lines", "said"),
    [
        (  # the velocity read at the end of each step
            LOOP.format(time="(i + 1) / steps", move=" / steps"),
            "at the end of its interval",
        ),
        (  # each step the whole velocity
            LOOP.format(time="i / steps", move=""),
            "moves x by the whole velocity",
        ),
        ("        pass\n", "x never moves"),  # no steps at all
        (  # ten steps whatever `steps` says
            LOOP.format(time="i / 10", move=" / 10").replace(
                "range(steps)", "range(10)"
            ),
            "your plan takes 10 step(s) whatever `steps` says",
        ),
        (  # a fresh draw of noise at every step, from torch's global generator
            LOOP.format(time="i / steps", move=" / steps + 0.1 * torch.randn_like(x)"),
            "two calls with the same generator gave different plans",
        ),
        (  # t as one number, not one per plan
            LOOP.format(time="i / steps", move=" / steps").replace(
                "torch.full((len(obs),), i / steps, device=device)",
                "torch.tensor(i / steps)",
            ),
            "ex1: sample(obs, steps=1) raised IndexError",
        ),
    ],
)
def test_ex1_check_names_what_is_wrong(tmp_path, lines, said):
    (tmp_path / EX1).write_text(with_loop(lines))
    proc = checks("ex1", env={"EXERCISE_DIR": str(tmp_path)})
    assert proc.returncode == 1, proc.stdout[-2000:]
    assert said in proc.stdout, proc.stdout[-2000:]


def test_ex2_as_shipped_asks_for_the_prediction_first():
    proc = checks("ex2")
    assert proc.returncode == 1
    assert (
        "ex2: PREDICTION is not filled in: fewest_steps must be 1, 2, 5 or 10, not None"
        in proc.stdout
    )


@pytest.mark.slow
def test_ex2_check_refuses_a_run_made_before_the_prediction_changed(tmp_path, solved):
    folder, outputs = solved
    ex2 = (
        (folder / EX2)
        .read_text()
        .replace('"one_step_stalls": "more"', '"one_step_stalls": "fewer"')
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
    summary = copy / "ch1.3-diffusion-ex2" / "summary.txt"
    summary.write_text(summary.read_text().replace("measured:", "measured (edited):"))
    proc = checks(
        "ex2", env={"EXERCISE_DIR": str(folder), "EXERCISE_OUTPUTS": str(copy)}
    )
    assert (
        proc.returncode == 1 and "does not agree with its metrics.json" in proc.stdout
    )


@pytest.mark.slow
def test_ex2_run_records_every_step_count_and_its_verdict(solved):
    folder, outputs = solved
    metrics = json.loads((outputs / "ch1.3-diffusion-ex2" / "metrics.json").read_text())
    assert sorted(metrics["arms"], key=int) == ["1", "2", "5", "10", "20"]
    for steps, arm in metrics["arms"].items():
        assert arm["denoising_steps"] == int(steps)
        assert len(arm["episodes"]) == arm["eval_episodes"] == 5
    assert metrics["prediction"] == {"fewest_steps": 5, "one_step_stalls": "more"}
    assert metrics["answer"] in "ABCDEFGH" and metrics["smoke"] is True


def ex2_module():
    spec = importlib.util.spec_from_file_location("ex2", EXERCISES / EX2)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def arms(solved: dict, stall_1: float, stall_10: float = 0.1) -> dict:
    """Arms for verdict(): SOLVED maps step counts to successes of 500."""
    return {
        str(steps): {
            "successes": solved.get(steps, 400),
            "eval_episodes": 500,
            "mean_stall_share": {1: stall_1}.get(steps, stall_10),
        }
        for steps in (1, 2, 5, 10, 20)
    }


@pytest.mark.parametrize(
    ("solved", "stall_1", "fewest", "stalls"),
    [
        ({1: 390, 2: 395, 5: 399}, 0.2, 1, "more"),  # 1 step is 10 short: enough
        ({1: 389, 2: 390, 5: 399}, 0.2, 2, "more"),
        ({1: 300, 2: 380, 5: 392}, 0.05, 5, "fewer"),
        ({1: 300, 2: 380, 5: 389, 20: 450}, 0.05, 10, "fewer"),  # 20 is not asked
    ],
)
def test_ex2_verdict_applies_the_cards_rule(solved, stall_1, fewest, stalls):
    verdict = ex2_module().verdict(arms(solved, stall_1))
    assert (verdict["fewest_steps"], verdict["one_step_stalls"]) == (fewest, stalls)


def test_ex2_answer_letters_name_the_pages_predict_options():
    """ANSWERS in ex2 and the predict box's options, in page order, say the same."""
    page = (
        REPO_ROOT / "chapters" / "phase1_imitation" / "ch1.3_diffusion.md"
    ).read_text()
    box = page[page.index("::::{predict}") :]
    options = [
        line[2:]
        for line in box[: box.index("+++")].splitlines()
        if line.startswith("- ")
    ]
    words = {
        1: "One step is enough",
        2: "Two steps are enough",
        5: "Five steps are enough",
        10: "Fewer than ten are not enough",
    }
    for (fewest, stalls), letter in ex2_module().ANSWERS.items():
        option = options["ABCDEFGH".index(letter)]
        assert option.startswith(words[fewest]), (letter, option)
        assert option.endswith(f"stalls in {stalls} of its steps."), (letter, option)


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
