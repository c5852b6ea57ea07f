# Generated from chapters/phase1_imitation/ch1.1_bc.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/solutions/ex4_shove_sweep.py`.
# %% ex4.py#doc sha256:68b969506a
"""Exercise 4, chapter 1.1: shove the block mid-episode; does demo count buy recovery?

Two policies, trained by the chapter's own bc.py with the same flags except the number
of demos (50 and 200), are rolled out on the same held-out starts with a shove: after
control step SHOVE_STEP the block is displaced sideways by delta metres, at rest, as a
visitor dragging it in the playground would. Sideways means perpendicular to the line
from the block's centre to the target's centre, turned counter-clockwise: the shove
takes the block off its path without bringing it nearer the target. Success is
measured at each delta. Pick A, B, C or D in PREDICTION first, then run it (a few
minutes on a laptop CPU). From the repo root, with the venv active:

    EX=curriculum/phase1_imitation/ch1.1_bc/exercises/suggested
    python $EX/ex4_shove_sweep.py
    pytest $EX/checks.py -k ex4
"""


# %% ex4.py#imports sha256:fcefed6c8a
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

import curriculum
from curriculum.common.atomic import write_text_atomically
from curriculum.common.envs.pusht import PushTBatch, PushTEnv, gen_demos
from curriculum.common.evaluation import EVAL_STARTS, episode_records, held_out_seeds
from curriculum.common.export_onnx import load_program

# The chapter's own bc.py, wherever this file is: the editable install knows the repo.
BC_PY = Path(curriculum.__file__).parent / "phase1_imitation" / "ch1.1_bc" / "bc.py"


# %% ex4-solution.py#prediction sha256:c62cfad159
# ---- PREDICTION: before you run, sketch success against delta for both ---------
# Which statement matches your sketch? (the run records your pick)
#   A  The shove dominates: once shoved, both fail about equally.
#   B  Demo count dominates: 200 demos stay above 50 by a steady gap at every delta.
#   C  The gap widens with delta: more demos buy robustness where shoves lead.
#   D  The curves converge at large delta: far off the demos, both are lost.
PREDICTION = "B"  # what the reference run measured


# %% ex4.py#shove sha256:88ca7fef7e
DEMOS = (50, 200)
DELTAS = (0.0, 0.02, 0.04, 0.06, 0.08, 0.10)  # metres; the T's bar is 0.2 m wide
SHOVE_STEP = 25  # the shove comes after this many control steps (2.5 s)
TRAIN_FLAGS = ["--epochs", "300", "--hidden_dim", "256"]  # as in the Break it runs
# A success-rate gap counted as real: over 500 shared starts, a gap's paired 95 %
# interval spans about 5 points either way, so 10 is well clear of chance.
TAU = 0.10


def sideways(obs) -> np.ndarray:
    """Unit vectors float64[N, 2] perpendicular to block -> target, turned left."""
    to_target = (obs[:, 6:8] - obs[:, 2:4]).astype(np.float64)
    length = np.hypot(to_target[:, 0], to_target[:, 1])[:, None]
    turned = np.stack([-to_target[:, 1], to_target[:, 0]], axis=1)
    # A block on the target: any direction is sideways; take +x.
    return np.where(length < 1e-9, [1.0, 0.0], turned / np.maximum(length, 1e-9))


class ShovedBatch:
    """A PushTBatch whose blocks move `delta` m sideways after SHOVE_STEP steps.

    An episode solved by step SHOVE_STEP ends before it and is never shoved. Everything
    else, rollout() included, sees an ordinary PushTBatch.
    """

    def __init__(self, envs: PushTBatch, delta: float):
        self.envs, self.delta = envs, delta

    def __getattr__(self, name):  # rollout() reads envs.steps
        return getattr(self.envs, name)

    def reset(self, seeds):
        return self.envs.reset(seeds)

    def step(self, actions):
        obs, reward, done, info = self.envs.step(actions)
        shove = np.flatnonzero((self.envs.steps == SHOVE_STEP) & ~done)
        if len(shove) and self.delta > 0:
            dx, dy = (self.delta * sideways(obs[shove])).T
            obs = self.envs.displace_block(shove, dx, dy)  # what the policy sees next
        return obs, reward, done, info


# %% bc.py#rollout sha256:f16140a0d9
def rollout(act, envs, seeds):
    """Play one episode from each start seed, all at once, until every one is done.

    `act` maps observations float32[N, 10] to actions float32[N, 2]: the policy is
    called once a control step for the whole batch. `envs` is a PushTBatch, PushTEnv's
    rules over N episodes: an episode that is done stops, and its reward is 0 after.
    Returns one dict per episode and a per-step `trace` for the recording. Nothing is
    logged here: the same act and seeds always give the same result.
    """
    obs = envs.reset(seeds)
    start_distance = PushTEnv.block_target_distance(obs)
    returns, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    trace = {"pusher_xy": [obs[:, :2]], "action": [], "pos_err": []}
    while not done.all():
        action = act(obs)  # obs -> action, for every episode at once
        obs, reward, done, info = envs.step(action)  # rows already done stay put
        returns += reward
        trace["pusher_xy"].append(obs[:, :2])
        trace["action"].append(action)
        trace["pos_err"].append(info["pos_err"])
    # one record per episode: where it began, how it ended, its share of stalled steps
    return episode_records(seeds, start_distance, np.stack(trace["pusher_xy"]), returns,
                           info, envs.steps), trace


# %% ex4.py#sweep sha256:09718134d2
def answer(success: dict) -> str:
    """The option the sweep supports, by the rule stated on the chapter page.

    gap(delta) = success of 200 demos - success of 50 demos, at each delta.
    A if every shoved gap is within TAU of 0; else C if the gap at the largest delta
    exceeds the unshoved gap by TAU or more; else D if it falls short of it by TAU or
    more; else B (a gap that neither grows nor shrinks).
    """
    gaps = [high - low for low, high in zip(success["50"], success["200"], strict=True)]
    if all(abs(gap) < TAU for gap in gaps[1:]):
        return "A"
    if gaps[-1] - gaps[0] >= TAU:
        return "C"
    if gaps[0] - gaps[-1] >= TAU:
        return "D"
    return "B"


def summary(metrics: dict) -> str:
    """The table the run prints at the end; summary.txt holds the same text."""
    policies = [metrics["policies"][str(name)] for name in DEMOS]
    labels = [f"{policy['demos']} demos" for policy in policies]
    lines = [f"{'delta':>7} {labels[0]:>10} {labels[1]:>10} {'gap':>7}"]
    for i, delta in enumerate(metrics["deltas"]):
        low, high = (policy["success_rate"][i] for policy in policies)
        lines.append(f"{delta:>6.2f}m {low:>10.0%} {high:>10.0%} {high - low:>+7.0%}")
    lines.append(f"measured answer: {metrics['answer']}; you predicted: "
                 f"{metrics['prediction']}")
    return "\n".join(lines) + "\n"



def sweep(policy_file: Path, episodes: int, progress) -> dict:
    """Roll the exported policy out at every delta; per delta, who succeeded."""
    policy = load_program(policy_file)  # bc.py's torch.export file: no class needed

    def act(obs):
        with torch.no_grad():
            return policy(torch.from_numpy(obs)).numpy()

    out = {"success_rate": [], "successes": [], "solved_before_shove": 0,
           "episodes": []}
    seeds = held_out_seeds(episodes)  # the starts bc.py's own eval used
    for delta in DELTAS:
        results, _ = rollout(act, ShovedBatch(PushTBatch(), delta), seeds)
        solved = sum(r["success"] for r in results)
        if delta == 0:  # solved by SHOVE_STEP: the same at every delta, unshoved
            out["solved_before_shove"] = sum(r["success"] and r["steps"] <= SHOVE_STEP
                                             for r in results)
        out["successes"].append(solved)
        out["success_rate"].append(round(solved / episodes, 6))
        out["episodes"].append([r["success"] for r in results])  # per start, in order
        progress.update(episodes)
    return out


# %% ex4.py#main sha256:0f7dcb8d46
def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/ch1.1-bc-ex4"),
                        help="folder for demos, both runs, metrics.json, summary.txt")
    parser.add_argument("--seed", type=int, default=0, help="demos, training, starts")
    parser.add_argument("--eval_episodes", type=int, default=EVAL_STARTS,
                        help="held-out starts a delta, the same at every delta")
    parser.add_argument("--smoke", action="store_true",
                        help="4 vs 16 demos, 2 epochs, 2 episodes: a CI-sized run")
    args = parser.parse_args()
    demos_of = dict(zip(DEMOS, (4, 16) if args.smoke else DEMOS, strict=True))
    train_flags = ["--epochs", "2"] if args.smoke else TRAIN_FLAGS
    if args.smoke:
        args.eval_episodes = 2
    if PREDICTION is None:
        print("note: PREDICTION is empty; the check will ask for it (predict first)")
    print(f"ex4: 2 trainings, then {2 * len(DELTAS) * args.eval_episodes} rollouts; "
          "expected about 5 min on a 2-core CPU")
    torch.set_num_threads(1)  # one small MLP per step: threads only add hand-offs
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()

    policies = {}
    for name, demos in demos_of.items():
        data, run_out = args.out / f"demos-{demos}", args.out / f"policy-{name}"
        gen_demos.main(["--episodes", str(demos), "--seed", str(args.seed),
                        "--out", str(data), "--no-video", "--force"])
        print(f"\ntraining on {demos} demos", flush=True)
        command = [sys.executable, str(BC_PY), "--data", str(data), *train_flags,
                   "--seed", str(args.seed), "--eval_episodes", str(args.eval_episodes),
                   "--no-rerun", "--device", "cpu",  # cpu: repeatable
                   "--out", str(run_out)]
        if subprocess.run(command).returncode != 0:  # bc.py's output is the progress
            sys.exit(f"error: bc.py failed on {demos} demos; its output is above")
        run = json.loads((run_out / "metrics.json").read_text())
        info = json.loads((data / "meta" / "info.json").read_text())
        policies[str(name)] = {"demos": demos, "demos_kept": info["total_episodes"],
                               "final_val_loss": run["final_val_loss"],
                               "bc_eval_successes": run["successes"]}

    with tqdm(total=len(demos_of) * len(DELTAS) * args.eval_episodes,
              desc="shoved rollouts", unit="ep") as progress:
        for name in policies:
            found = sweep(args.out / f"policy-{name}" / "bc_policy.pt2",
                          args.eval_episodes, progress)
            policies[name].update(found)
            # Same starts, same rollout, no shove: it must be bc.py's own eval.
            unshoved = found["successes"][0]
            bc_eval = policies[name]["bc_eval_successes"]
            if unshoved != bc_eval:
                sys.exit(f"error: unshoved, the {name}-demo policy solved {unshoved}"
                         f" starts; bc.py's eval of it solved {bc_eval}")

    success = {name: policy["success_rate"] for name, policy in policies.items()}
    by_delta = {f"{round(100 * delta)}cm": {f"demos_{name}": policy["success_rate"][i]
                                             for name, policy in policies.items()}
                for i, delta in enumerate(DELTAS)}  # flat keys for the page's roles
    metrics = {"deltas": list(DELTAS), "shove_step": SHOVE_STEP, "tau": TAU,
               "policies": policies, "by_delta": by_delta, "answer": answer(success),
               "prediction": PREDICTION, "eval_episodes": args.eval_episodes,
               "seed": args.seed, "smoke": args.smoke,
               "wall_time_s": round(time.perf_counter() - started, 1)}
    text = summary(metrics)
    print("\n" + text, end="")
    write_text_atomically(args.out / "summary.txt", text)
    write_text_atomically(args.out / "metrics.json",
                     json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    print(f"metrics: {args.out / 'metrics.json'}; now run the check: pytest "
          "curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/checks.py -k ex4")


if __name__ == "__main__":
    main()
