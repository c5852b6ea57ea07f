# Generated from chapters/phase1_imitation/ch1.2_chunking.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.2_chunking/exercises/suggested/ex2_predict_chunk_sweep.py`.
# %% ex2.py#doc sha256:37f4bcc53e
"""Exercise 2, chapter 1.2: predict how the chunk size moves success and stalls; run.

Three trainings of the chapter's own chunking.py on the same demos, one after another,
each with the other flags at a short budget, and each executing half of every chunk:

    K = 1    one action per observation: chapter 1.1's network, with the l1 loss
    K = 4    plans of 0.4 s, replanned every 2 steps
    K = 16   plans of 1.6 s, replanned every 8 steps

Each is rolled out on the chapter's 500 fixed held-out starts. Fill in PREDICTION
first, then run it (about ten minutes on a 2-core CPU), then check. From the repo root,
with the venv active:

    EX=curriculum/phase1_imitation/ch1.2_chunking/exercises/suggested
    python $EX/ex2_predict_chunk_sweep.py
    pytest $EX/checks.py -k ex2
"""


# %% ex2.py#imports sha256:3fe53185e1
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import curriculum
from curriculum.common.atomic import write_atomically

# The chapter's own chunking.py, wherever this file is: the editable install knows it.
CHUNKING_PY = (Path(curriculum.__file__).parent / "phase1_imitation" / "ch1.2_chunking"
               / "chunking.py")


# %% ex2.py#prediction sha256:9f1c6094eb
# ---- PREDICTION: fill in both before you run; the run records them -------------
PREDICTION = {
    # 1, 4 or 16: which chunk size solves the most held-out starts?
    "most_solved": None,
    # "fall" or "rise": the share of stalled steps from K = 1 to K = 16
    "stalls": None,
}


# %% ex2.py#sweep sha256:eabf4535e9
SIZES = (1, 4, 16)
# The page's predict options, by (most_solved, stalls); metrics.json names one.
ANSWERS = {(1, "fall"): "A", (4, "fall"): "B", (16, "fall"): "C",
           (1, "rise"): "D", (4, "rise"): "E", (16, "rise"): "F"}


def verdict(arms: dict) -> dict:
    """The size that solved the most (the smaller on a tie), and the stall trend."""
    most = max(SIZES, key=lambda k: (arms[str(k)]["successes"], -k))
    stall = {k: arms[str(k)]["mean_stall_share"] for k in SIZES}
    fall = stall[SIZES[-1]] < stall[SIZES[0]]
    stalls = "fall" if fall else "rise"
    return {"most_solved": most, "stalls": stalls, "answer": ANSWERS[(most, stalls)]}


def summary(metrics: dict) -> str:
    """The table the run prints at the end; summary.txt holds the same text."""
    lines = [f"{'K':>3} {'executed':>8} {'solved':>8} {'stall share':>11}"]
    for k in SIZES:
        arm = metrics["arms"][str(k)]
        lines.append(f"{k:>3} {arm['n_action_steps']:>8} "
                     f"{arm['successes']:>4}/{arm['eval_episodes']:<3} "
                     f"{arm['mean_stall_share']:>11.3f}")
    lines.append(f"measured: K = {metrics['most_solved']} solves the most; stalls "
                 f"{metrics['stalls']} with K (answer {metrics['answer']})")
    guess = metrics["prediction"]
    lines.append(f"you predicted: K = {guess['most_solved']} solves the most; stalls "
                 f"{guess['stalls']}")
    return "\n".join(lines) + "\n"


# %% ex2.py#main sha256:2bd0ed65d6
def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"),
                        help="the demos every arm trains on (`make demos`)")
    parser.add_argument("--out", type=Path, default=Path("outputs/ch1.2-chunking-ex2"),
                        help="folder for the three runs, metrics.json, summary.txt")
    parser.add_argument("--seed", type=int, default=0, help="training, all arms")
    parser.add_argument("--epochs", type=int, default=100, help="per arm")
    parser.add_argument("--smoke", action="store_true",
                        help="chunking.py --smoke per arm: a CI-sized run")
    args = parser.parse_args()
    if None in PREDICTION.values():
        print("note: PREDICTION is empty; the check will ask for it (predict first)")
    args.out.mkdir(parents=True, exist_ok=True)
    started, arms = time.perf_counter(), {}
    for number, k in enumerate(SIZES, start=1):
        print(f"\n[{number}/{len(SIZES)}] K = {k}", flush=True)
        run_out = args.out / f"k{k}"
        command = [sys.executable, str(CHUNKING_PY), "--chunk_size", str(k),
                   "--n_action_steps", str(max(1, k // 2)), "--seed", str(args.seed),
                   "--no-rerun", "--device", "cpu", "--out", str(run_out)]
        command += ["--smoke"] if args.smoke else ["--data", str(args.data),
                                                   "--epochs", str(args.epochs)]
        if subprocess.run(command).returncode != 0:  # chunking.py prints the progress
            sys.exit(f"error: chunking.py failed for K = {k}; its output is above")
        run = json.loads((run_out / "metrics.json").read_text())
        arms[str(k)] = {key: run[key] for key in (
            "n_action_steps", "epochs", "eval_episodes", "successes",
            "mean_stall_share", "mean_final_coverage")} | {
            "episodes": [{"seed": e["seed"], "success": e["success"]}
                         for e in run["episodes"]]}
    metrics = {"arms": arms, **verdict(arms), "prediction": PREDICTION,
               "seed": args.seed, "smoke": args.smoke,
               "wall_time_s": round(time.perf_counter() - started, 1)}
    text = summary(metrics)
    print("\n" + text, end="")
    write_atomically(args.out / "summary.txt", lambda tmp: tmp.write_text(text))
    write_atomically(args.out / "metrics.json", lambda tmp: tmp.write_text(
        json.dumps(metrics, indent=2, sort_keys=True) + "\n"))
    print(f"metrics: {args.out / 'metrics.json'}; now run the check: pytest "
          "curriculum/phase1_imitation/ch1.2_chunking/exercises/suggested/checks.py "
          "-k ex2")


if __name__ == "__main__":
    main()
