# Generated from chapters/phase1_imitation/ch1.1_bc.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/checks.py`.
# %% checks.py#common sha256:51e995499e
"""Checks for chapter 1.1's exercises, one per exercise:

    pytest curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/checks.py -k ex1

Each reads the exercise files next to it (EXERCISE_DIR names another folder: the
project's tests point it at a folder of solved files) and, for ex3 and ex4, your run's
outputs under outputs/ (EXERCISE_OUTPUTS names another folder). A failing check says in
one line what is still wrong.
"""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from curriculum.common.envs.pusht import PushTBatch, PushTEnv, ScriptedExpert
from curriculum.common.evaluation import episode_records, held_out_seeds

HERE = Path(__file__).resolve().parent
ROOT = next(p for p in HERE.parents if (p / "curriculum").is_dir())
EXERCISES = Path(os.environ.get("EXERCISE_DIR", HERE))
OUTPUTS = Path(os.environ.get("EXERCISE_OUTPUTS", ROOT / "outputs"))
BC_PY = ROOT / "curriculum" / "phase1_imitation" / "ch1.1_bc" / "bc.py"


def wrong(message: str):
    """Fail with one line, no traceback: the line is the whole report."""
    pytest.fail(message, pytrace=False)


def load(path: Path):
    """Import an exercise file as a module; its main() stays unrun."""
    if not path.is_file():
        wrong(f"{path.name}: no such file in {path.parent}")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
        return module
    except Exception as error:  # the learner's file: report it, don't crash the check
        problem = f"{path.name} does not import: {type(error).__name__}: {error}"
    wrong(problem)  # outside `except`, so pytest shows no chained traceback


# %% checks.py#ex1 sha256:dac85f8d74
def smoke_run(script: Path, out: Path) -> subprocess.Popen:
    """`script --smoke --seed 0 --no-rerun`, started in the background."""
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    command = [sys.executable, str(script), "--smoke", "--seed", "0", "--no-rerun",
               "--out", str(out)]
    return subprocess.Popen(command, cwd=ROOT, env={**os.environ, "PYTHONPATH": path},
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def test_ex1_fixed_file_reproduces_bc_smoke_metrics(tmp_path):
    yours = EXERCISES / "ex1_bughunt_normalize_twice.py"
    if not yours.is_file():
        wrong(f"ex1: {yours} is missing")
    runs = {"bc.py": smoke_run(BC_PY, tmp_path / "bc"),  # both at once: two cores
            yours.name: smoke_run(yours, tmp_path / "yours")}
    for name, run in runs.items():
        log = run.communicate()[0]
        if run.returncode != 0:
            last = (log.strip().splitlines() or ["(no output)"])[-1]
            wrong(f"ex1: {name} --smoke exited with {run.returncode}: {last}")
    ref, got = (json.loads((tmp_path / run / "metrics.json").read_text())
                for run in ("bc", "yours"))
    losses = ("final_train_loss", "final_val_loss")
    if any(ref[k] != got[k] for k in losses):
        wrong(f"ex1: your val loss is {got['final_val_loss']}, bc.py's "
              f"{ref['final_val_loss']}: the bug is not in training; undo that change")
    for mine, theirs in zip(got["episodes"], ref["episodes"], strict=True):
        if mine != theirs:
            wrong(f"ex1: losses match bc.py's, rollouts do not (start {theirs['seed']}:"
                  f" return {mine['episode_return']} vs {theirs['episode_return']}):"
                  " look at what the policy is given during a rollout")
    differ = sorted(k for k in ref if ref[k] != got.get(k))
    if differ:
        wrong(f"ex1: metrics.json differs from bc.py's in {', '.join(differ)}")


# %% checks.py#ex2 sha256:df762011ba
def reference_rollout():
    """bc.py's own rollout(), read from its region in the tangled bc.py."""
    text = BC_PY.read_text()
    start = text.index("# %% bc.py#rollout")
    end = text.find("\n# %% ", start + 1)
    namespace = {"PushTEnv": PushTEnv, "np": np, "episode_records": episode_records}
    exec(text[start:end if end > 0 else None], namespace)  # a region is top-level code
    return namespace["rollout"]


def do_nothing(obs):
    return np.zeros((len(obs), PushTEnv.ACT_DIM), dtype=np.float32)


def play(rollout, policy: str, seeds) -> list:
    act = do_nothing
    if policy == "expert":
        team = [ScriptedExpert() for _ in seeds]  # fresh: its phase is all it remembers

        def act(obs):
            return np.stack([e.act(o) for e, o in zip(team, obs, strict=True)])
    result, problem = None, None
    try:
        result = rollout(act, PushTBatch(threads=1), list(seeds))
    except NotImplementedError:
        problem = "ex2: rollout() still raises NotImplementedError: write its body"
    except Exception as error:
        problem = (f"ex2: rollout() with the {policy} on seeds {seeds[0]}.. raised "
                   f"{type(error).__name__}: {error}")
    if problem:
        wrong(problem)
    episodes = result[0] if isinstance(result, tuple) and result else None
    needed = {"seed", "success", "episode_return"}
    if not (isinstance(episodes, list) and len(episodes) == len(seeds)
            and all(isinstance(e, dict) and needed <= set(e) for e in episodes)):
        wrong("ex2: rollout() must return (episodes, trace), episodes a list of one "
              "dict per seed with seed, success and episode_return")
    return episodes


@pytest.mark.parametrize("policy, seeds", [
    ("expert", held_out_seeds(8)),  # bc.py's first held-out starts; most end early
    ("do-nothing policy", held_out_seeds(2)),  # never succeeds: all 200 steps count
], ids=["expert", "do-nothing"])
def test_ex2_rollout_reproduces_the_reference_rollout(policy, seeds):
    rollout = load(EXERCISES / "ex2_completion_rollout.py").rollout
    mine, ref = play(rollout, policy, seeds), play(reference_rollout(), policy, seeds)
    for got, want in zip(mine, ref, strict=True):
        if got["success"] != want["success"]:
            wrong(f"ex2: with the {policy} on reset seed {want['seed']}, success is "
                  f"{got['success']!r}; the reference says {want['success']!r}")
        if got["episode_return"] != want["episode_return"]:
            wrong(f"ex2: with the {policy} on reset seed {want['seed']}, the return is "
                  f"{got['episode_return']!r}, the reference's "
                  f"{want['episode_return']!r} "
                  "(the sum of every step's reward, rounded to 6 decimals)")
        for key in sorted(set(want) - {"success", "episode_return"}):
            if got.get(key) != want[key]:
                wrong(f"ex2: with the {policy} on reset seed {want['seed']}, {key} is "
                      f"{got.get(key)!r}; the reference says {want[key]!r}")


# %% checks.py#ex3-ex4 sha256:fc98ba0fa8
EXERCISE_FILES = {"ex3": "ex3_data_vs_epochs.py", "ex4": "ex4_shove_sweep.py"}


def run_outputs(name: str, folder: str) -> tuple[dict, str]:
    """The run's metrics.json and summary.txt (what it printed at the end)."""
    out = OUTPUTS / folder
    metrics, printed = out / "metrics.json", out / "summary.txt"
    for path in (metrics, printed):
        if not path.is_file():
            wrong(f"{name}: no {path}: run {EXERCISE_FILES[name]} first (see its card)")
    try:
        return json.loads(metrics.read_text()), printed.read_text()
    except json.JSONDecodeError as error:
        problem = f"{name}: {metrics} is not JSON ({error})"
    wrong(problem)  # outside `except`: no chained traceback


def check_investigation(name: str, folder: str, valid) -> None:
    module = load(EXERCISES / EXERCISE_FILES[name])
    problem = valid(module.PREDICTION)
    if problem:
        wrong(f"{name}: PREDICTION is not filled in: {problem}")
    metrics, printed = run_outputs(name, folder)
    if metrics.get("prediction") != module.PREDICTION:
        wrong(f"{name}: the run in {OUTPUTS / folder} recorded PREDICTION = "
              f"{metrics.get('prediction')!r}, the file says {module.PREDICTION!r}: "
              "predict first, then rerun")
    expected, problem = None, None
    try:
        expected = module.summary(metrics)
    except (KeyError, TypeError, IndexError) as error:
        problem = f"{name}: {OUTPUTS / folder}/metrics.json lacks {error!r}: rerun"
    if problem:
        wrong(problem)
    if printed != expected:
        wrong(f"{name}: {OUTPUTS / folder}/summary.txt (what the run printed) does not "
              "agree with its metrics.json: rerun")


def ex3_problem(prediction) -> str | None:
    if not isinstance(prediction, dict):
        return "it must be a dict with winner and loser_val_loss"
    if prediction.get("winner") not in ("data", "epochs"):
        return f"winner must be 'data' or 'epochs', not {prediction.get('winner')!r}"
    if prediction.get("loser_val_loss") not in ("higher", "lower"):
        return ("loser_val_loss must be 'higher' or 'lower', not "
                f"{prediction.get('loser_val_loss')!r}")
    return None


def ex4_problem(prediction) -> str | None:
    if prediction not in ("A", "B", "C", "D"):
        return f"it must be one of 'A', 'B', 'C', 'D', not {prediction!r}"
    return None


def test_ex3_prediction_is_made_and_the_run_agrees_with_what_it_printed():
    check_investigation("ex3", "ch1.1-bc-ex3", ex3_problem)


def test_ex4_prediction_is_made_and_the_run_agrees_with_what_it_printed():
    check_investigation("ex4", "ch1.1-bc-ex4", ex4_problem)
