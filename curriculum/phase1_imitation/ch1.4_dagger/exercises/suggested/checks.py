# Generated from chapters/phase1_imitation/ch1.4_dagger.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.4_dagger/exercises/suggested/checks.py`.
# %% checks.py#common sha256:79433f702c
"""Checks for chapter 1.4's exercises, one per exercise:

    EX=curriculum/phase1_imitation/ch1.4_dagger/exercises/suggested
    pytest $EX/checks.py -k ex1

Each reads the exercise files next to it (EXERCISE_DIR names another folder: the
project's tests point it at a solved copy) and, for ex2, your run's outputs under
outputs/ (EXERCISE_OUTPUTS names another folder). A failing check says in one line what
is still wrong.
"""

import ast
import os
from pathlib import Path

import numpy as np

import curriculum
from curriculum.common.exercise_checks import check_predicted_run, wrong

HERE = Path(__file__).resolve().parent
EXERCISES = Path(os.environ.get("EXERCISE_DIR", HERE))
OUTPUTS = Path(os.environ.get("EXERCISE_OUTPUTS", "outputs"))
DAGGER_PY = (Path(curriculum.__file__).parent / "phase1_imitation" / "ch1.4_dagger"
             / "dagger.py")


def function(path: Path, name: str, namespace: dict) -> dict:
    """Define the top-level function NAME of a tangled file in NAMESPACE, alone: the
    rest of the file (its flags, its demos, its training) stays unrun."""
    if not path.is_file():
        wrong(f"{path.name}: no such file in {path.parent}")
    problem, tree = None, None
    try:
        tree = ast.parse(path.read_text(), filename=path.name)
    except SyntaxError as error:
        problem = f"{path.name} does not parse: line {error.lineno}: {error.msg}"
    if problem:
        wrong(problem)  # outside `except`, so pytest shows no chained traceback
    node = next((node for node in tree.body if isinstance(node, ast.FunctionDef)
                 and node.name == name), None)
    if node is None:
        wrong(f"{path.name}: it defines no function {name} (`python -m tools tangle`)")
    exec(compile(ast.Module([node], type_ignores=[]), str(path), "exec"), namespace)
    return namespace


# %% checks.py#ex1 sha256:3b74504768
COLUMNS = ("obs", "action", "episode", "added", "seed", "val")


def demos(rng) -> dict:
    """`data` as the data region leaves it, small: 4 demo episodes, one validating."""
    episode = np.repeat(np.arange(4), (5, 9, 6, 7)).astype(np.int64)
    return {"obs": rng.normal(size=(len(episode), 10)).astype(np.float32),
            "action": rng.uniform(size=(len(episode), 2)).astype(np.float32),
            "episode": episode, "added": np.zeros(len(episode), np.int64),
            "seed": np.full(len(episode), -1), "val": episode == 2}


def labelled(rng, first_seed: int, episodes: int) -> dict:
    """What collect() gives add(): whole episodes in seed order from first_seed on,
    some starts skipped, the last episode cut short."""
    seeds = np.sort(rng.choice(np.arange(first_seed, first_seed + 3 * episodes),
                               episodes, replace=False))
    lengths = rng.integers(3, 12, episodes)
    lengths[-1] = 2
    seed = np.repeat(seeds, lengths).astype(np.int64)
    return {"obs": rng.normal(size=(len(seed), 10)).astype(np.float32),
            "action": rng.uniform(size=(len(seed), 2)).astype(np.float32),
            "seed": seed}


def slip(before: dict, got: dict, want: dict, frames: dict, iteration: int):
    """What is wrong with GOT, `data` after your add(frames, iteration), against WANT,
    the chapter's; None if nothing is."""
    old, new = len(before["obs"]), len(frames["seed"])
    if sorted(got) != sorted(COLUMNS):
        return (f"data's columns are now {sorted(got)}; add grows the six it has, "
                f"{', '.join(COLUMNS)}")
    for key in COLUMNS:
        if len(got[key]) != old + new:
            return (f"data[{key!r}] holds {len(got[key])} rows, not {old} + {new}: "
                    "every column grows by one row a frame")
        if got[key].dtype != want[key].dtype:
            return f"data[{key!r}] is now {got[key].dtype}, not {want[key].dtype}"
        if not np.array_equal(got[key][:old], before[key]):
            return f"the rows data[{key!r}] held before changed: add only appends"
    for key in ("obs", "action", "seed"):
        if not np.array_equal(got[key][old:], frames[key]):
            return f"the new rows of data[{key!r}] are not frames[{key!r}], in order"
    if not (got["added"][old:] == iteration).all():
        return (f"the new rows' `added` must be {iteration}, the iteration whose "
                "labels they are")
    ids, seeds = got["episode"][old:], np.unique(frames["seed"])
    if np.isin(ids, before["episode"]).any():
        return ("some new frames carry an episode id data already had: new ids come "
                "after data['episode'].max()")
    if not np.array_equal(ids, want["episode"][old:]):
        return ("the new episode ids are not one a reset seed, counting on from "
                "data['episode'].max() + 1 in seed order")
    split = [np.unique(got["val"][old:][frames["seed"] == s]) for s in seeds]
    if any(len(flags) > 1 for flags in split):
        return ("an episode is split between training and validation: a new "
                "episode goes to validation whole, or not at all")
    chosen, wanted = sum(bool(flags[0]) for flags in split), max(1, len(seeds) // 10)
    if chosen != wanted:
        return (f"{chosen} of the {len(seeds)} new episodes went to validation; a "
                f"tenth of them, at least one, is {wanted}")
    if not np.array_equal(got["val"][old:], want["val"][old:]):
        return ("a tenth of the new episodes validate, but not the ones the chapter "
                "draws: shuffle the new seeds with rng.permutation and take the first, "
                "as the demos' split does")
    return None


def test_ex1_add_aggregates_what_the_chapters_aggregates():
    rng = np.random.default_rng(0)  # the made-up data: two rounds of labels
    rounds = [(1, labelled(rng, 50_000, 23)), (2, labelled(rng, 51_000, 9))]
    yours, theirs = ({"np": np, "data": demos(np.random.default_rng(1)),
                      "rng": np.random.default_rng(7)} for _ in range(2))
    function(EXERCISES / "ex1_completion_aggregation.py", "add", yours)
    function(DAGGER_PY, "add", theirs)
    for iteration, frames in rounds:
        before = {key: column.copy() for key, column in yours["data"].items()}
        problem = None
        try:
            yours["add"]({key: column.copy() for key, column in frames.items()},
                         iteration)
        except Exception as error:  # the learner's code: report it in one line
            problem = f"{type(error).__name__}: {error}"
        if problem:
            wrong(f"ex1: add(frames, {iteration}) raised {problem}")
        theirs["add"](frames, iteration)
        problem = slip(before, yours["data"], theirs["data"], frames, iteration)
        if problem:
            wrong(f"ex1: after add(frames, {iteration}), {problem}")
        if yours["rng"].bit_generator.state != theirs["rng"].bit_generator.state:
            wrong(f"ex1: add(frames, {iteration}) drew more from rng than the split "
                  "needs: every later draw of the run would change")


# %% checks.py#ex2 sha256:a52d358d1d
def ex2_problem(prediction) -> str | None:
    if not isinstance(prediction, dict):
        return "it must be a dict with disagreement and best_iteration"
    if prediction.get("disagreement") not in ("falls", "does not fall"):
        return ("disagreement must be 'falls' or 'does not fall', not "
                f"{prediction.get('disagreement')!r}")
    if prediction.get("best_iteration") not in (0, 1, 2, 3):
        return ("best_iteration must be 0, 1, 2 or 3, not "
                f"{prediction.get('best_iteration')!r}")
    return None


def test_ex2_prediction_is_made_and_the_run_agrees_with_what_it_printed():
    check_predicted_run("ex2", EXERCISES / "ex2_predict_iterations.py",
                        OUTPUTS / "ch1.4-dagger-ex2", ex2_problem)
