# Generated from chapters/phase1_imitation/ch1.4_dagger.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.4_dagger/exercises/suggested/ex2_predict_iterations.py`.
# %% ex2.py#doc sha256:42cc0d9b9c
"""Exercise 2, chapter 1.4: predict what three rounds of DAgger change; run.

One run of the chapter's own dagger.py at its defaults and --seed 0, on the CPU:

    iteration 0    behavior cloning on the demos
    iterations 1-3 each 10,000 more labels, from the last policy's own rollouts

Every iteration's policy plays the chapter's 500 fixed held-out starts. Fill in
PREDICTION first, then run it (one full run: as long as the chapter's run `default`),
then check. From the repo root, with the venv active and the demos made (make demos):

    EX=curriculum/phase1_imitation/ch1.4_dagger/exercises/suggested
    python $EX/ex2_predict_iterations.py
    pytest $EX/checks.py -k ex2
"""


# %% ex2.py#imports sha256:e388d7d675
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

# The chapter's own dagger.py, wherever this file is: the editable install knows it.
DAGGER_PY = (Path(curriculum.__file__).parent / "phase1_imitation" / "ch1.4_dagger"
             / "dagger.py")


# %% ex2.py#prediction sha256:356cb94a97
# ---- PREDICTION: fill in both before you run; the run records them -------------
PREDICTION = {
    # "falls" or "does not fall": the last policy's disagreement with the expert on
    # the states it visits itself, against iteration 0's
    "disagreement": None,
    # 0, 1, 2 or 3: the iteration whose policy solves the most held-out starts (the
    # earliest of them, on a tie)
    "best_iteration": None,
}


# %% ex2.py#verdict sha256:2b37cb1c07
KEYS = ("labels", "successes", "disagreement", "disagreement_on_demos", "off_demos")
# The page's predict options by (disagreement, best_iteration); metrics.json names one.
ANSWERS = {("falls", 0): "A", ("falls", 1): "B", ("falls", 2): "C", ("falls", 3): "D",
           ("does not fall", 0): "E", ("does not fall", 1): "F",
           ("does not fall", 2): "G", ("does not fall", 3): "H"}


def verdict(iterations: list) -> dict:
    """Whether the last policy disagrees with the expert on its own states less than
    iteration 0's did, and which iteration solves the most starts (the earliest, on a
    tie)."""
    falls = iterations[-1]["disagreement"] < iterations[0]["disagreement"]
    solved = [it["successes"] for it in iterations]
    moved = "falls" if falls else "does not fall"
    best = solved.index(max(solved))
    return {"disagreement": moved, "best_iteration": best,
            "answer": ANSWERS.get((moved, best))}  # None past 4 iterations


def summary(metrics: dict) -> str:
    """The table the run prints at the end; summary.txt holds the same text."""
    lines = [f"{'iteration':>9} {'labels':>7} {'solved':>8} {'disagreement':>12} "
             f"{'off the demos':>13}"]
    for n, it in enumerate(metrics["iterations"]):
        lines.append(f"{n:>9} {it['labels']:>7} "
                     f"{it['successes']:>4}/{metrics['eval_episodes']:<3} "
                     f"{it['disagreement']:>12.3f} {it['off_demos']:>13.1%}")
    last = len(metrics["iterations"]) - 1
    lines.append(f"measured: the disagreement {metrics['disagreement']} from "
                 f"iteration 0 to {last}; iteration {metrics['best_iteration']} solves "
                 f"the most (answer {metrics['answer']})")
    guess = metrics["prediction"]
    lines.append(f"you predicted: it {guess['disagreement']}; iteration "
                 f"{guess['best_iteration']} solves the most")
    return "\n".join(lines) + "\n"


# %% ex2.py#main sha256:2e0d01a7cd
def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"),
                        help="the demos from `make demos`, as in Run it")
    parser.add_argument("--out", type=Path, default=Path("outputs/ch1.4-dagger-ex2"),
                        help="folder for the run, metrics.json, summary.txt")
    parser.add_argument("--seed", type=int, default=0, help="dagger.py's --seed")
    parser.add_argument("--smoke", action="store_true",
                        help="dagger.py --smoke: a CI-sized run, two iterations")
    args = parser.parse_args()
    # --out is replaced whole, and only if it is new, empty or an earlier ex2 run
    out = StagedOutput(args.out, kind="ch1.4-ex2", program="ex2_predict_iterations.py")
    if None in PREDICTION.values():
        print("note: PREDICTION is empty; the check will ask for it (predict first)")
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ex2-") as scratch:
        run_out = Path(scratch) / "run"  # dagger.py stages its own folder too
        command = [sys.executable, str(DAGGER_PY), "--seed", str(args.seed),
                   "--device", "cpu", "--out", str(run_out)]
        command += ["--smoke"] if args.smoke else ["--data", str(args.data)]
        if subprocess.run(command).returncode != 0:  # dagger.py prints progress
            sys.exit(f"error: dagger.py failed; its output is above; nothing "
                     f"written to {args.out}")
        shutil.move(run_out, out.path / "run")
    run = json.loads((out.path / "run" / "metrics.json").read_text())
    iterations = [{key: it[key] for key in KEYS} for it in run["iterations_run"]]
    metrics = {"iterations": iterations, **verdict(iterations),
               "prediction": PREDICTION, "seed": args.seed, "smoke": args.smoke,
               "eval_episodes": run["eval_episodes"], "epochs": run["epochs"],
               "wall_time_s": round(time.perf_counter() - started, 1)}
    text = summary(metrics)
    print("\n" + text, end="")
    (out.path / "summary.txt").write_text(text, encoding="utf-8")
    (out.path / "metrics.json").write_text(
        json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    out.commit()  # --out now holds this run, all of it
    print(f"metrics: {args.out / 'metrics.json'}; now run the check: pytest "
          "curriculum/phase1_imitation/ch1.4_dagger/exercises/suggested/checks.py "
          "-k ex2")


if __name__ == "__main__":
    main()
