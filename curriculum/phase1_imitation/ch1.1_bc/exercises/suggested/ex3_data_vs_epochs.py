# Generated from chapters/phase1_imitation/ch1.1_bc.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/ex3_data_vs_epochs.py`.
# %% ex3.py#doc sha256:79f575f0ee
"""Exercise 3, chapter 1.1: spend 10x more on a starved policy as data or as epochs.

Three trainings of the chapter's own bc.py, one after another, on demos generated here
(demo i starts from reset seed SEED + i, so the 20 demos are the first 20 of the 200):

    baseline   20 demos,  60 epochs
    data      200 demos,  60 epochs   (10x the data)
    epochs     20 demos, 600 epochs   (10x the epochs)

Each is rolled out on the same held-out starts as bc.py's eval. Fill in PREDICTION
first, then run it (a few minutes on a laptop CPU), then check. From the repo root, with
the venv active:

    EX=curriculum/phase1_imitation/ch1.1_bc/exercises/suggested
    python $EX/ex3_data_vs_epochs.py
    pytest $EX/checks.py -k ex3
"""


# %% ex3.py#imports sha256:92d00b378b
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import curriculum
from curriculum.common.atomic import write_text_atomically
from curriculum.common.envs.pusht import gen_demos
from curriculum.common.evaluation import EVAL_STARTS

# The chapter's own bc.py, wherever this file is: the editable install knows the repo.
BC_PY = Path(curriculum.__file__).parent / "phase1_imitation" / "ch1.1_bc" / "bc.py"


# %% ex3.py#prediction sha256:d6d6b4cee4
# ---- PREDICTION: fill in both before you run; the run records them -------------
PREDICTION = {
    # "data" or "epochs": which arm solves more held-out starts?
    "winner": None,
    # "higher" or "lower": the losing arm's final val loss, next to the winner's
    "loser_val_loss": None,
}


# %% ex3.py#arms sha256:2e40f95dcc
# The page's predict options by (winner, loser's val loss); metrics.json names one.
ANSWERS = {("data", "higher"): "A", ("data", "lower"): "B",
           ("epochs", "higher"): "C", ("epochs", "lower"): "D"}
# Rough costs measured on a 2-core x86 CPU, only for the duration printed up front.
SECONDS_PER_DEMO, SECONDS_PER_EPOCH_PER_DEMO, SECONDS_PER_RUN = 0.15, 0.0025, 15.0
SECONDS_PER_ROLLOUT = 0.02  # a batched rollout, per start


def arms(smoke: bool) -> dict:
    """name -> (demos, epochs): the baseline, then 10x its data, then 10x its epochs."""
    demos, epochs = (3, 2) if smoke else (20, 60)
    return {"baseline": (demos, epochs), "data": (10 * demos, epochs),
            "epochs": (demos, 10 * epochs)}


def expected_seconds(plan: dict, eval_episodes: int) -> float:
    demo_sets = {demos for demos, _ in plan.values()}
    return (SECONDS_PER_DEMO * sum(demo_sets)
            + sum(SECONDS_PER_RUN + SECONDS_PER_EPOCH_PER_DEMO * demos * epochs
                  + SECONDS_PER_ROLLOUT * eval_episodes
                  for demos, epochs in plan.values()))


def verdict(results: dict) -> dict:
    """The winner on success (mean return breaks a tie); the loser's val loss vs its."""
    def score(name):
        return results[name]["success_rate"], results[name]["mean_episode_return"]

    winner = "data" if score("data") >= score("epochs") else "epochs"
    loser = "epochs" if winner == "data" else "data"
    higher = results[loser]["final_val_loss"] > results[winner]["final_val_loss"]
    loser_val_loss = "higher" if higher else "lower"
    return {"winner": winner, "loser_val_loss": loser_val_loss,
            "answer": ANSWERS[(winner, loser_val_loss)]}


def summary(metrics: dict) -> str:
    """The table the run prints at the end; summary.txt holds the same text."""
    lines = [f"{'arm':<9} {'demos':>5} {'epochs':>6} {'success':>8} {'val loss':>9} "
             f"{'train loss':>10}"]
    for name, arm in metrics["arms"].items():
        lines.append(f"{name:<9} {arm['demos']:>5} {arm['epochs']:>6} "
                     f"{arm['successes']:>4}/{arm['eval_episodes']:<3} "
                     f"{arm['final_val_loss']:>9.5f} {arm['final_train_loss']:>10.5f}")
    lines.append(f"measured: {metrics['winner']} wins on success; the loser's val loss "
                 f"is {metrics['loser_val_loss']} (answer {metrics['answer']})")
    guess = metrics["prediction"]  # JSON sorts its keys: print them in a fixed order
    lines.append(f"you predicted: {guess['winner']} wins; the loser's val loss is "
                 f"{guess['loser_val_loss']}")
    return "\n".join(lines) + "\n"


# %% ex3.py#main sha256:65f957764f
def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/ch1.1-bc-ex3"),
                        help="folder for demos, runs, metrics.json, summary.txt")
    parser.add_argument("--seed", type=int, default=0, help="demos, training, starts")
    parser.add_argument("--eval_episodes", type=int, default=EVAL_STARTS,
                        help="held-out starts per arm, the same for every arm")
    parser.add_argument("--smoke", action="store_true",
                        help="3 demos x 2 epochs baseline, 2 episodes: a CI-sized run")
    args = parser.parse_args()
    if args.smoke:
        args.eval_episodes = 2
    plan = arms(args.smoke)
    if None in PREDICTION.values():
        print("note: PREDICTION is empty; the check will ask for it (predict first)")
    print(f"ex3: {len(plan)} trainings; expected about "
          f"{expected_seconds(plan, args.eval_episodes) / 60:.1f} min on a 2-core CPU")
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()

    demo_sets = {}
    for demos in sorted({demos for demos, _ in plan.values()}):
        demo_sets[demos] = args.out / f"demos-{demos}"
        gen_demos.main(["--episodes", str(demos), "--seed", str(args.seed),
                        "--out", str(demo_sets[demos]), "--no-video", "--force"])

    results = {}
    for number, (name, (demos, epochs)) in enumerate(plan.items(), start=1):
        print(f"\n[{number}/{len(plan)}] {name}: {demos} demos, {epochs} epochs",
              flush=True)
        run_out = args.out / name
        command = [sys.executable, str(BC_PY), "--data", str(demo_sets[demos]),
                   "--epochs", str(epochs), "--seed", str(args.seed),
                   "--eval_episodes", str(args.eval_episodes), "--no-rerun",
                   "--device", "cpu", "--out", str(run_out)]  # cpu: repeatable
        if subprocess.run(command).returncode != 0:  # bc.py's output is the progress
            sys.exit(f"error: bc.py failed on arm {name}; its output is above")
        run = json.loads((run_out / "metrics.json").read_text())
        info = json.loads((demo_sets[demos] / "meta" / "info.json").read_text())
        results[name] = {"demos": demos, "demos_kept": info["total_episodes"],
                         "epochs": epochs, "eval_episodes": run["eval_episodes"],
                         **{key: run[key] for key in ("successes", "success_rate",
                                                      "mean_episode_return",
                                                      "final_train_loss",
                                                      "final_val_loss")},
                         # per start, for comparisons between arms on the same starts
                         "episodes": [{"seed": e["seed"], "success": e["success"]}
                                      for e in run["episodes"]]}

    metrics = {"arms": results, **verdict(results), "prediction": PREDICTION,
               "eval_episodes": args.eval_episodes, "seed": args.seed,
               "smoke": args.smoke,
               "wall_time_s": round(time.perf_counter() - started, 1)}
    text = summary(metrics)
    print("\n" + text, end="")
    write_text_atomically(args.out / "summary.txt", text)
    write_text_atomically(args.out / "metrics.json",
                     json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    print(f"metrics: {args.out / 'metrics.json'}; now run the check: pytest "
          "curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/checks.py -k ex3")


if __name__ == "__main__":
    main()
