# Generated from chapters/phase0_foundations/ch0.4_teleop.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase0_foundations/ch0.4_teleop/exercises/suggested/checks.py`.
# %% checks.py#common sha256:b57e23820a
"""Checks for chapter 0.4's exercises, one per exercise:

    EX=curriculum/phase0_foundations/ch0.4_teleop/exercises/suggested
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
from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert
from curriculum.common.exercise_checks import check_predicted_run, wrong

HERE = Path(__file__).resolve().parent
EXERCISES = Path(os.environ.get("EXERCISE_DIR", HERE))
OUTPUTS = Path(os.environ.get("EXERCISE_OUTPUTS", "outputs"))
HABITS_PY = (Path(curriculum.__file__).parent / "phase0_foundations" / "ch0.4_teleop"
             / "habits.py")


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
    namespace = {"np": np, "ScriptedExpert": ScriptedExpert}
    problem = None
    try:
        exec(text[start:end if end > 0 else None], namespace)  # top-level code only
    except Exception as error:  # the learner's code: report it, don't crash the check
        problem = (f"{path.name}: region {name} does not run: "
                   f"{type(error).__name__}: {error}")
    if problem:
        wrong(problem)
    return namespace


# %% checks.py#ex1 sha256:ee517af53c
def commands(operator_class, habit, strength, seed):
    """Every command an operator sends in one episode from reset seed `seed`."""
    operator = operator_class(habit, strength, np.random.default_rng(0))
    env, sent, done = PushTEnv(), [], False
    obs = env.reset(seed=seed)
    operator.reset()
    while not done:
        sent.append(operator.act(obs))
        obs, _, done, _ = env.step(sent[-1])
    return np.array(sent)


def test_ex1_lag_sends_what_the_chapter_sends():
    yours = region(EXERCISES / "ex1_completion_lag.py", "operator")["Operator"]
    reference = region(HABITS_PY, "operator")["Operator"]
    for habit, strength in (("lag", 0.5), ("lag", 0.8), ("pause", 3), ("none", 0.0)):
        for seed in (0, 1):
            try:
                got = commands(yours, habit, strength, seed)
            except Exception as error:
                got, problem = None, f"{type(error).__name__}: {error}"
            if got is None:
                wrong(f"ex1: --habit {habit} --strength {strength} from seed {seed} "
                      f"raised {problem}")
            want = commands(reference, habit, strength, seed)
            steps = min(len(got), len(want))
            gaps = np.abs(got[:steps] - want[:steps]).max(axis=1)
            apart = np.flatnonzero(gaps > 1e-6)
            if len(got) != len(want) or len(apart):
                first = int(apart[0]) if len(apart) else steps
                wrong(f"ex1: --habit {habit} --strength {strength} from seed {seed}: "
                      f"your command at step {first} differs from the chapter's: the "
                      "lag is STRENGTH x the last command sent + (1 - STRENGTH) x the "
                      "new one")


# %% checks.py#ex2 sha256:fe743d69d7
def ex2_problem(prediction) -> str | None:
    if not isinstance(prediction, dict):
        return "it must be a dict with costs_most and pause_stalls"
    if prediction.get("costs_most") not in ("pause", "noise", "lag"):
        return ("costs_most must be 'pause', 'noise' or 'lag', not "
                f"{prediction.get('costs_most')!r}")
    if prediction.get("pause_stalls") not in ("more", "fewer"):
        return (f"pause_stalls must be 'more' or 'fewer', not "
                f"{prediction.get('pause_stalls')!r}")
    return None


def test_ex2_prediction_is_made_and_the_run_agrees_with_what_it_printed():
    check_predicted_run("ex2", EXERCISES / "ex2_predict_habits.py",
                        OUTPUTS / "ch0.4-teleop-ex2", ex2_problem)
