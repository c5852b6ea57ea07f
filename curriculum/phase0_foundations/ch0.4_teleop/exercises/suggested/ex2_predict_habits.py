# Generated from chapters/phase0_foundations/ch0.4_teleop.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase0_foundations/ch0.4_teleop/exercises/suggested/ex2_predict_habits.py`.
# %% ex2.py#doc sha256:d7e7bbe61b
"""Exercise 2, chapter 0.4: predict which habit costs the cloned policy most; run.

Four runs of the chapter's own habits.py, one after another, each recording 50 demos and
training bc.py on them for 200 epochs at the same seed:

    none     the clean expert
    pause    8 steps still before each push
    noise    Gaussian noise of 0.5 on every command
    lag      0.8 of the last command carried into the next

Each policy is graded on the chapter's 500 fixed held-out starts. Fill in PREDICTION
first, then run it (about five minutes on a 2-core CPU), then check. From the repo root,
with the venv active:

    EX=curriculum/phase0_foundations/ch0.4_teleop/exercises/suggested
    python $EX/ex2_predict_habits.py
    pytest $EX/checks.py -k ex2
"""


# %% ex2.py#imports sha256:cadc806c56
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

# The chapter's own habits.py, wherever this file is: the editable install knows it.
HABITS_PY = (Path(curriculum.__file__).parent / "phase0_foundations" / "ch0.4_teleop"
             / "habits.py")


# %% ex2.py#prediction sha256:07f84a49f3
# ---- PREDICTION: fill in both before you run; the run records them -------------
PREDICTION = {
    # "pause", "noise" or "lag": whose policy solves the fewest held-out starts?
    "costs_most": None,
    # "more" or "fewer": the pausing operator's policy stalls in ... steps than
    # the clean one's
    "pause_stalls": None,
}


# %% ex2.py#sweep sha256:b39e484c81
ARMS = {"none": 0.0, "pause": 8, "noise": 0.5, "lag": 0.8}  # habit -> strength
# The page's predict options, by (costs_most, pause_stalls); metrics.json names one.
ANSWERS = {("pause", "more"): "A", ("noise", "more"): "B", ("lag", "more"): "C",
           ("pause", "fewer"): "D", ("noise", "fewer"): "E", ("lag", "fewer"): "F"}


def verdict(arms: dict) -> dict:
    """The habit whose policy solved the fewest (the first listed on a tie), and the
    pausing operator's policy's stalls against the clean one's."""
    costs_most = min(("pause", "noise", "lag"), key=lambda h: arms[h]["successes"])
    more = arms["pause"]["mean_stall_share"] > arms["none"]["mean_stall_share"]
    pause_stalls = "more" if more else "fewer"
    return {"costs_most": costs_most, "pause_stalls": pause_stalls,
            "answer": ANSWERS[(costs_most, pause_stalls)]}


def summary(metrics: dict) -> str:
    """The table the run prints at the end; summary.txt holds the same text."""
    lines = [f"{'habit':<6} {'strength':>8} {'frames':>6} {'solved':>8} "
             f"{'stall share':>11} {'gym-pusht':>9}"]
    for habit in ARMS:
        arm = metrics["arms"][habit]
        lines.append(f"{habit:<6} {arm['strength']:>8} {arm['frames']:>6} "
                     f"{arm['successes']:>4}/{arm['eval_episodes']:<3} "
                     f"{arm['mean_stall_share']:>11.3f} {arm['gym_pusht_score']:>9.3f}")
    lines.append(f"measured: {metrics['costs_most']} costs most; the pausing "
                 f"operator's policy stalls {metrics['pause_stalls']} "
                 f"(answer {metrics['answer']})")
    guess = metrics["prediction"]
    lines.append(f"you predicted: {guess['costs_most']} costs most; it stalls "
                 f"{guess['pause_stalls']}")
    return "\n".join(lines) + "\n"


# %% ex2.py#main sha256:9d89ec2bbf
def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/ch0.4-teleop-ex2"),
                        help="folder for the four runs, metrics.json, summary.txt")
    parser.add_argument("--seed", type=int, default=0, help="training, all arms")
    parser.add_argument("--smoke", action="store_true",
                        help="habits.py --smoke per arm: a CI-sized run")
    args = parser.parse_args()
    # --out is replaced whole, and only if it is new, empty or an earlier ex2 run
    out = StagedOutput(args.out, kind="ch0.4-ex2", program="ex2_predict_habits.py")
    if None in PREDICTION.values():
        print("note: PREDICTION is empty; the check will ask for it (predict first)")
    started, arms = time.perf_counter(), {}
    for number, (habit, strength) in enumerate(ARMS.items(), start=1):
        print(f"\n[{number}/{len(ARMS)}] {habit} {strength}", flush=True)
        with tempfile.TemporaryDirectory(prefix="ex2-") as scratch:
            run_out = Path(scratch) / habit  # habits.py stages its own folder too
            command = [sys.executable, str(HABITS_PY), "--habit", habit, "--seed",
                       str(args.seed), "--out", str(run_out)]
            command += ["--strength", str(strength)] if habit != "none" else []
            command += ["--smoke"] if args.smoke else ["--demos", "50", "--epochs",
                                                       "200"]
            if subprocess.run(command).returncode != 0:  # habits.py prints progress
                sys.exit(f"error: habits.py failed for {habit}; its output is above; "
                         f"nothing written to {args.out}")
            shutil.move(run_out, out.path / habit)
        run = json.loads((out.path / habit / "metrics.json").read_text())
        arms[habit] = {key: run[key] for key in (
            "strength", "demos", "epochs", "eval_episodes", "successes",
            "mean_stall_share", "gym_pusht_score")} | {
            "frames": run["session"]["frames"],
            "episodes": [{"seed": e["seed"], "success": e["success"]}
                         for e in run["episodes"]]}
    metrics = {"arms": arms, **verdict(arms), "prediction": PREDICTION,
               "seed": args.seed, "smoke": args.smoke,
               "wall_time_s": round(time.perf_counter() - started, 1)}
    text = summary(metrics)
    print("\n" + text, end="")
    (out.path / "summary.txt").write_text(text, encoding="utf-8")
    (out.path / "metrics.json").write_text(
        json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    out.commit()  # --out now holds this run, all of it
    print(f"metrics: {args.out / 'metrics.json'}; now run the check: pytest "
          "curriculum/phase0_foundations/ch0.4_teleop/exercises/suggested/checks.py "
          "-k ex2")


if __name__ == "__main__":
    main()
