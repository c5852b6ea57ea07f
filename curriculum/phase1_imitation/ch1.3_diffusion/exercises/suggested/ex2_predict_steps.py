# Generated from chapters/phase1_imitation/ch1.3_diffusion.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.3_diffusion/exercises/suggested/ex2_predict_steps.py`.
# %% ex2.py#doc sha256:2993a8201b
"""Exercise 2, chapter 1.3: predict how many Euler steps a plan needs; run.

One training of the chapter's own diffusion.py at its defaults and --seed 0, then its
network graded five times on the chapter's 500 fixed held-out starts, each time with
another number of Euler steps a plan:

    1, 2, 5    fewer than the default, so cheaper plans: one network call a step
    10         the default (--steps)
    20         twice the default

The weights, the starts and the replanning are the same in all five. Fill in PREDICTION
first, then run it (one full training: as long as the chapter's run `default`), then
check. From the repo root, with the venv active and the two-mode demos made (Run it):

    EX=curriculum/phase1_imitation/ch1.3_diffusion/exercises/suggested
    python $EX/ex2_predict_steps.py
    pytest $EX/checks.py -k ex2
"""


# %% ex2.py#imports sha256:226b4c2d8b
import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import curriculum
from curriculum.common.outputs import StagedOutput

# The chapter's own diffusion.py, wherever this file is: the editable install knows it.
DIFFUSION_PY = (Path(curriculum.__file__).parent / "phase1_imitation"
                / "ch1.3_diffusion" / "diffusion.py")


# %% ex2.py#prediction sha256:5464bde71d
# ---- PREDICTION: fill in both before you run; the run records them -------------
PREDICTION = {
    # 1, 2, 5 or 10: the fewest Euler steps a plan that solve as many held-out starts
    # as 10 steps do, to within 2 points (10 if neither 1, 2 nor 5 does)
    "fewest_steps": None,
    # "more" or "fewer": with one step a plan, the policy stalls in ... of its steps
    # than with 10
    "one_step_stalls": None,
}


# %% ex2.py#sweep sha256:4c7788abef
STEPS = (1, 2, 5, 10, 20)  # 10 is diffusion.py's --steps; the rest are --also_steps
MARGIN = 0.02  # "as many as 10 steps solve": within 2 points of their success rate
# The page's predict options by (fewest_steps, one_step_stalls); metrics.json
# names one.
ANSWERS = {(1, "more"): "A", (2, "more"): "B", (5, "more"): "C", (10, "more"): "D",
           (1, "fewer"): "E", (2, "fewer"): "F", (5, "fewer"): "G", (10, "fewer"): "H"}


def verdict(arms: dict) -> dict:
    """The fewest of 1, 2 and 5 steps that solve within MARGIN of 10 steps' count (10
    if none does), and one step's stall share against 10 steps'."""
    ten = arms["10"]
    enough = ten["successes"] - MARGIN * ten["eval_episodes"]
    fewest = min(s for s in (1, 2, 5, 10) if arms[str(s)]["successes"] >= enough)
    more = arms["1"]["mean_stall_share"] > ten["mean_stall_share"]
    stalls = "more" if more else "fewer"
    return {"fewest_steps": fewest, "one_step_stalls": stalls,
            "answer": ANSWERS[(fewest, stalls)]}


def summary(metrics: dict) -> str:
    """The table the run prints at the end; summary.txt holds the same text."""
    lines = [f"{'steps':>5} {'solved':>8} {'stall share':>11} {'gym-pusht':>9}"]
    for steps in STEPS:
        arm = metrics["arms"][str(steps)]
        lines.append(f"{steps:>5} {arm['successes']:>4}/{arm['eval_episodes']:<3} "
                     f"{arm['mean_stall_share']:>11.3f} {arm['gym_pusht_score']:>9.3f}")
    lines.append(f"measured: {metrics['fewest_steps']} step(s) a plan solve as many as "
                 f"10, within {MARGIN:.0%}; one step stalls "
                 f"{metrics['one_step_stalls']} (answer {metrics['answer']})")
    guess = metrics["prediction"]
    lines.append(f"you predicted: {guess['fewest_steps']} step(s); one step stalls "
                 f"{guess['one_step_stalls']}")
    return "\n".join(lines) + "\n"


# %% ex2.py#main sha256:5844971dad
def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path,
                        default=Path("outputs/pusht-two-mode-demos"),
                        help="the two-mode demos (gen_two_mode_demos.py, as in Run it)")
    parser.add_argument("--out", type=Path, default=Path("outputs/ch1.3-diffusion-ex2"),
                        help="folder for the run, metrics.json, summary.txt")
    parser.add_argument("--seed", type=int, default=0, help="training and sampling")
    parser.add_argument("--smoke", action="store_true",
                        help="diffusion.py --smoke: a CI-sized run")
    args = parser.parse_args()
    # --out is replaced whole, and only if it is new, empty or an earlier ex2 run
    out = StagedOutput(args.out, kind="ch1.3-ex2", program="ex2_predict_steps.py")
    if None in PREDICTION.values():
        print("note: PREDICTION is empty; the check will ask for it (predict first)")
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ex2-") as scratch:
        run_out = Path(scratch) / "run"  # diffusion.py stages its own folder too
        command = [sys.executable, str(DIFFUSION_PY), "--seed", str(args.seed),
                   "--also_steps", *(str(s) for s in STEPS if s != 10),
                   "--device", "cpu", "--no-rerun", "--out", str(run_out)]
        command += ["--smoke"] if args.smoke else ["--data", str(args.data)]
        if subprocess.run(command).returncode != 0:  # diffusion.py prints progress
            sys.exit(f"error: diffusion.py failed; its output is above; nothing "
                     f"written to {args.out}")
        shutil.move(run_out, out.path / "run")
    run = json.loads((out.path / "run" / "metrics.json").read_text())
    arms = {}
    for steps in STEPS:  # the headline is --steps' grading, the rest are under also
        graded = run if steps == run["denoising_steps"] else run["also"][f"s{steps}"]
        arms[str(steps)] = {key: graded[key] for key in (
            "denoising_steps", "successes", "mean_stall_share", "gym_pusht_score")} | {
            "eval_episodes": len(graded["episodes"]),
            "episodes": [{"seed": e["seed"], "success": e["success"]}
                         for e in graded["episodes"]]}
    metrics = {"arms": arms, **verdict(arms), "prediction": PREDICTION,
               "seed": args.seed, "smoke": args.smoke, "epochs": run["epochs"],
               "wall_time_s": round(time.perf_counter() - started, 1)}
    text = summary(metrics)
    print("\n" + text, end="")
    (out.path / "summary.txt").write_text(text, encoding="utf-8")
    (out.path / "metrics.json").write_text(
        json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    out.commit()  # --out now holds this run, all of it
    print(f"metrics: {args.out / 'metrics.json'}; now run the check: pytest "
          "curriculum/phase1_imitation/ch1.3_diffusion/exercises/suggested/checks.py "
          "-k ex2")


if __name__ == "__main__":
    main()
