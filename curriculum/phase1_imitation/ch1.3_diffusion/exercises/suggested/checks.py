# Generated from chapters/phase1_imitation/ch1.3_diffusion.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.3_diffusion/exercises/suggested/checks.py`.
# %% checks.py#common sha256:731cb2373f
"""Checks for chapter 1.3's exercises, one per exercise:

    EX=curriculum/phase1_imitation/ch1.3_diffusion/exercises/suggested
    pytest $EX/checks.py -k ex1

Each reads the exercise files next to it (EXERCISE_DIR names another folder: the
project's tests point it at a solved copy) and, for ex2, your run's outputs under
outputs/ (EXERCISE_OUTPUTS names another folder). A failing check says in one line what
is still wrong.
"""

import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

import curriculum
from curriculum.common.envs.pusht import PushTEnv
from curriculum.common.exercise_checks import check_predicted_run, wrong

HERE = Path(__file__).resolve().parent
EXERCISES = Path(os.environ.get("EXERCISE_DIR", HERE))
OUTPUTS = Path(os.environ.get("EXERCISE_OUTPUTS", "outputs"))
DIFFUSION_PY = (Path(curriculum.__file__).parent / "phase1_imitation"
                / "ch1.3_diffusion" / "diffusion.py")


def region(path: Path, name: str, namespace: dict | None = None) -> dict:
    """Run one region of a tangled file on its own, in NAMESPACE (a fresh one if None),
    and return what it defined."""
    if not path.is_file():
        wrong(f"{path.name}: no such file in {path.parent}")
    text = path.read_text()
    marker = next((line for line in text.splitlines() if line.startswith("# %% ")
                   and line.split()[2].endswith(f"#{name}")), None)
    if marker is None:
        wrong(f"{path.name}: its region {name} is missing (`python -m tools tangle`)")
    start = text.index(marker)
    end = text.find("\n# %% ", start + 1)
    namespace = {"np": np} if namespace is None else namespace
    problem = None
    try:
        exec(text[start:end if end > 0 else None], namespace)  # top-level code only
    except Exception as error:  # the learner's code: report it, don't crash the check
        problem = (f"{path.name}: region {name} does not run: "
                   f"{type(error).__name__}: {error}")
    if problem:
        wrong(problem)  # outside `except`, so pytest shows no chained traceback
    return namespace


# %% checks.py#ex1 sha256:ad87cc2b99
def untrained_model(seed: int = 0) -> dict:
    """What the sample region reads, around a small untrained denoiser: diffusion.py's
    own model region run with made-up scalings, its weights drawn from `seed`."""
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    names = {"np": np, "torch": torch, "nn": torch.nn, "PushTEnv": PushTEnv, "K": 8,
             "args": SimpleNamespace(hidden_dim=64), "device": torch.device("cpu"),
             "obs_min": rng.uniform(-1.0, 0.0, PushTEnv.OBS_DIM).astype(np.float32),
             "obs_range": rng.uniform(1.0, 2.0, PushTEnv.OBS_DIM).astype(np.float32),
             "act_min": np.float32([-0.9, -0.7]), "act_range": np.float32([1.8, 1.5])}
    return region(DIFFUSION_PY, "model", names)


def plan(sampler, obs, steps: int, seed: int) -> np.ndarray:
    """One call of a sampler, its noise drawn from a Generator seeded with `seed`."""
    return np.asarray(sampler(obs, steps, torch.Generator().manual_seed(seed)))


def slipped(names: dict, obs, steps: int, seed: int, at: float, size: float):
    """The chapter's plan with a slip made on purpose: step i reads the velocity at
    time (i + at)/steps and moves x by `size` times it."""
    x = torch.randn((len(obs), names["K"], PushTEnv.ACT_DIM),
                    generator=torch.Generator().manual_seed(seed))
    with torch.no_grad():
        for i in range(steps):
            t = torch.full((len(obs),), (i + at) / steps)
            x = x + size * names["denoiser"](torch.from_numpy(obs), x, t)
    x = (x.clamp(-1.0, 1.0) + 1.0) / 2.0 * names["act_scale"] + names["act_low"]
    return x.numpy()


def slips(steps: int):
    """(at, size, what a plan that matches it does) for the slips the check names."""
    return (
        (1.0, 1.0 / steps, "each step reads the velocity at the end of its interval, "
                           "(i + 1)/steps; Euler reads it where the step starts"),
        (0.0, 1.0, "each step moves x by the whole velocity; a step over 1/steps of "
                   "time moves it by the velocity times 1/steps"),
        (0.0, 0.0, "x never moves: the plan is the starting noise, clipped and "
                   "unscaled"),
    )


def test_ex1_sampler_plans_what_the_chapters_plans():
    names = untrained_model()
    yours = region(EXERCISES / "ex1_completion_sampler.py", "sample", dict(names))
    reference = region(DIFFUSION_PY, "sample", dict(names))["sample"]
    low, span = names["obs_min"], names["obs_range"]
    obs = (low + span * np.random.default_rng(1).uniform(size=(6, PushTEnv.OBS_DIM))
           ).astype(np.float32)
    for steps in (1, 2, 5, 10):  # the noise of each count from its own seed
        try:
            got = plan(yours["sample"], obs, steps, steps)
            again = plan(yours["sample"], obs, steps, steps)
        except Exception as error:
            got, problem = None, f"{type(error).__name__}: {error}"
        if got is None:
            wrong(f"ex1: sample(obs, steps={steps}) raised {problem}")
        want = plan(reference, obs, steps, steps)
        if got.shape != want.shape:
            wrong(f"ex1: sample gives shape {got.shape} for {len(obs)} observations; "
                  f"one chunk of K actions each is {want.shape}")
        if not np.array_equal(got, again):
            wrong(f"ex1: with steps={steps}, two calls with the same generator gave "
                  "different plans: the only randomness is the noise drawn before "
                  "the steps")
        if np.allclose(got, want, atol=1e-5):
            continue
        hint = next((what for at, size, what in slips(steps) if np.allclose(
            got, slipped(names, obs, steps, steps, at, size), atol=1e-5)), None)
        fixed = [count for count in (1, 2, 5, 10, 20) if count != steps
                 and np.allclose(got, plan(reference, obs, count, steps), atol=1e-5)]
        if hint is None and fixed:
            hint = f"your plan takes {fixed[0]} step(s) whatever `steps` says"
        wrong(f"ex1: with steps={steps} your plan differs from the chapter's by "
              f"{np.abs(got - want).max():.3g}: " + (hint or "step i reads the "
              "velocity at t = i/steps and moves x by it times 1/steps"))


# %% checks.py#ex2 sha256:c77a3b47ec
def ex2_problem(prediction) -> str | None:
    if not isinstance(prediction, dict):
        return "it must be a dict with fewest_steps and one_step_stalls"
    if prediction.get("fewest_steps") not in (1, 2, 5, 10):
        return ("fewest_steps must be 1, 2, 5 or 10, not "
                f"{prediction.get('fewest_steps')!r}")
    if prediction.get("one_step_stalls") not in ("more", "fewer"):
        return ("one_step_stalls must be 'more' or 'fewer', not "
                f"{prediction.get('one_step_stalls')!r}")
    return None


def test_ex2_prediction_is_made_and_the_run_agrees_with_what_it_printed():
    check_predicted_run("ex2", EXERCISES / "ex2_predict_steps.py",
                        OUTPUTS / "ch1.3-diffusion-ex2", ex2_problem)
