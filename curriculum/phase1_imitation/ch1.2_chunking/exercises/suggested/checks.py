# Generated from chapters/phase1_imitation/ch1.2_chunking.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.2_chunking/exercises/suggested/checks.py`.
# %% checks.py#common sha256:4eb59dac31
"""Checks for chapter 1.2's exercises, one per exercise:

    EX=curriculum/phase1_imitation/ch1.2_chunking/exercises/suggested
    pytest $EX/checks.py -k ex1

Each reads the exercise files next to it (EXERCISE_DIR names another folder: the
project's tests point it at a solved copy) and, for ex2, your run's outputs under
outputs/ (EXERCISE_OUTPUTS names another folder). A failing check says in one line what
is still wrong.
"""

import os
from pathlib import Path

import numpy as np

import curriculum
from curriculum.common.exercise_checks import check_predicted_run, wrong

HERE = Path(__file__).resolve().parent
EXERCISES = Path(os.environ.get("EXERCISE_DIR", HERE))
OUTPUTS = Path(os.environ.get("EXERCISE_OUTPUTS", "outputs"))
CHUNKING_PY = (Path(curriculum.__file__).parent / "phase1_imitation" / "ch1.2_chunking"
               / "chunking.py")


def region(path: Path, name: str) -> dict:
    """Run one region of a tangled file on its own and return what it defined."""
    if not path.is_file():
        wrong(f"{path.name}: no such file in {path.parent}")
    text = path.read_text()
    marker = next((line for line in text.splitlines() if line.startswith("# %% ")
                   and line.split()[2].endswith(f"#{name}")), None)
    if marker is None:
        wrong(f"{path.name}: its region {name} is missing (`python -m tools tangle`)")
    start = text.index(marker)
    end = text.find("\n# %% ", start + 1)
    namespace = {"np": np}
    problem = None
    try:
        exec(text[start:end if end > 0 else None], namespace)  # top-level code only
    except Exception as error:  # the learner's code: report it, don't crash the check
        problem = (f"{path.name}: region {name} does not run: "
                   f"{type(error).__name__}: {error}")
    if problem:
        wrong(problem)  # outside `except`, so pytest shows no chained traceback
    return namespace


# %% checks.py#ex1 sha256:9d1020dfcc
def test_ex1_ensembled_matches_act_rule():
    yours = region(EXERCISES / "ex1_completion_ensemble.py", "ensemble")["ensembled"]
    reference = region(CHUNKING_PY, "ensemble")["ensembled"]
    rng = np.random.default_rng(0)
    for count, m in ((1, 0.01), (3, 0.0), (8, 0.01), (8, 0.5), (8, -0.5)):
        recent = [rng.uniform(-1, 1, size=(5, 8, 2)).astype(np.float32)
                  for _ in range(count)]
        try:
            got = np.asarray(yours(list(recent), m))
        except Exception as error:
            got, problem = None, f"{type(error).__name__}: {error}"
        if got is None:
            wrong(f"ex1: ensembled({count} chunks, m={m}) raised {problem}")
        want = reference(list(recent), m)
        if got.shape != want.shape:
            wrong(f"ex1: ensembled gives shape {got.shape} for {count} chunks of "
                  f"[5, 8, 2]; one action per episode is {want.shape}")
        if not np.allclose(got, want, atol=1e-6):
            newest = np.allclose(got, recent[-1][:, 0], atol=1e-6)
            hint = ("that is the newest chunk's first action: each chunk's entry for "
                    "this step depends on its age" if newest else
                    "check which entry of each chunk is for this step, and which chunk "
                    "weighs exp(-m * 0)")
            wrong(f"ex1: with {count} chunks and m={m} your action differs from ACT's "
                  f"rule by {np.abs(got - want).max():.3g}: {hint}")


# %% checks.py#ex2 sha256:c04927009b
def ex2_problem(prediction) -> str | None:
    if not isinstance(prediction, dict):
        return "it must be a dict with most_solved and stalls"
    if prediction.get("most_solved") not in (1, 4, 16):
        return f"most_solved must be 1, 4 or 16, not {prediction.get('most_solved')!r}"
    if prediction.get("stalls") not in ("fall", "rise"):
        return f"stalls must be 'fall' or 'rise', not {prediction.get('stalls')!r}"
    return None


def test_ex2_prediction_is_made_and_the_run_agrees_with_what_it_printed():
    check_predicted_run("ex2", EXERCISES / "ex2_predict_chunk_sweep.py",
                        OUTPUTS / "ch1.2-chunking-ex2", ex2_problem)
