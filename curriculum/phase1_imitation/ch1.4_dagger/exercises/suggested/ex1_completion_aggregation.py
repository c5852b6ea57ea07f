# Generated from chapters/phase1_imitation/ch1.4_dagger.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.4_dagger/exercises/suggested/ex1_completion_aggregation.py`.
# %% dagger.py#setup sha256:dc4ab90a19
"""Chapter 1.4, DAgger: the policy chooses the states, the expert labels them.

Iteration 0 is chapter 1.1's behavior cloning on the demos. Each later iteration i
rolls the latest policy out from new training starts, running at each step the
expert's action with probability beta_i = p**i (--beta_decay p) and the policy's
otherwise; the scripted expert labels every state visited, the labelled frames join the
dataset, and a fresh network is fitted to all of it. Ross, Gordon and Bagnell 2011, "A
Reduction of Imitation Learning and Structured Prediction to No-Regret Online
Learning", for the method and the beta schedule.

    python curriculum/phase1_imitation/ch1.4_dagger/dagger.py --seed 0
    python curriculum/phase1_imitation/ch1.4_dagger/dagger.py --smoke  # tiny, for CI
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from curriculum.common import evaluation
from curriculum.common.assert_parity import assert_parity
from curriculum.common.demos import load_demos
from curriculum.common.device import banner, detect_device, tune_cpu
from curriculum.common.envs.pusht import PushTBatch, PushTEnv, ScriptedExpert, gen_demos
from curriculum.common.export_onnx import export_policy
from curriculum.common.flags import positive, seed
from curriculum.common.outputs import StagedOutput
from curriculum.common.seeding import set_seed
from curriculum.common.training import fit

# Reset seeds nothing else trains or is graded on: demos use 0.. (make demos: 0..499),
# evaluation 10_000..10_499, the playground's recordings 30_000..30_049 and the
# expert's held-out check 100_000..100_499. Iteration i plays starts from its own block,
# TRAIN_SEEDS + BLOCK * (i - 1) onwards, the same for every run whatever its --seed.
TRAIN_SEEDS, BLOCK = 50_000, 1_000
EXTRA_DEMO_SEEDS = 500  # --extra_demo_labels: the demos make demos would write next


def probability(text):  # an argparse type: a number in [0, 1]
    value = float(text)
    if not 0.0 <= value <= 1.0:  # `not` also refuses nan
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text}")
    return value


def count(text):  # an argparse type: a whole number >= 0
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"),
                    help="LeRobot v3.0 demos from `make demos` (--smoke makes its own)")
parser.add_argument("--out", type=Path, default=Path("outputs/ch1.4-dagger"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--iterations", type=positive(int, most=50), default=4,
                    help="policies trained, one per iteration; 0 is BC on the demos")
parser.add_argument("--labels_per_iteration", type=positive(int, most=10**6),
                    default=10_000, help="expert-labelled frames each later one adds")
parser.add_argument("--beta_decay", type=probability, default=0.5, metavar="P",
                    help="beta_i = P**i: the chance a step runs the expert's action")
parser.add_argument("--extra_demo_labels", type=count, default=0, metavar="N",
                    help="N more frames of expert demos (reset seeds 500..) before "
                         "iteration 0: the equal-label baseline")
parser.add_argument("--epochs", type=positive(int), default=100,
                    help="data passes, each iteration")
parser.add_argument("--batch_size", type=positive(int), default=128)
parser.add_argument("--lr", type=positive(float), default=1e-3, help="Adam's first lr")
parser.add_argument("--hidden_dim", type=positive(int, most=8192), default=512,
                    help="MLP width, chapter 1.1's")
parser.add_argument("--seed", type=seed, default=0, help="for every random draw below")
parser.add_argument("--eval_episodes", type=positive(int, most=evaluation.EVAL_STARTS),
                    default=evaluation.EVAL_STARTS,
                    help="of the fixed held-out starts, how many each iteration plays")
parser.add_argument("--device", choices=("cuda", "mps", "cpu"), default=detect_device(),
                    help="default: the fastest here; only cpu runs repeat bit for bit")
parser.add_argument("--smoke", action="store_true",
                    help="at most 2 iterations of 3 epochs, 300 labels, 5 eval "
                         "starts, cpu, 6 new demos: for CI")
args = parser.parse_args()

if args.smoke:  # everything the byte-identical metrics.json depends on is pinned here
    args.iterations = min(args.iterations, 2)  # 1 stays 1: the baseline's smoke
    args.labels_per_iteration, args.epochs = 300, 3
    args.eval_episodes, args.device = 5, "cpu"
rng = set_seed(args.seed)  # the one Generator every draw below comes from
device = torch.device(args.device)
banner(f"ch1.4-dagger seed {args.seed}", device=args.device)
# Files go to a staging folder that replaces --out only when the run is complete.
out = StagedOutput(args.out, kind="dagger-run", program="dagger.py")


# %% ex1.py#data sha256:d32733efdc
if args.smoke:  # hermetic: 6 demos from this run's seed, inside this run's own folder
    args.data = gen_demos.smoke_demos(out.path, args.seed)
demos = load_demos(args.data)  # offline; a missing or damaged dataset: one line, exit
obs = np.concatenate([demos["observation.state"],  # (frames, 10), as in chapter 1.1
                      demos["observation.environment_state"]], axis=1)
episode_ids = demos["episode_index"]
episodes = np.unique(episode_ids)
if len(episodes) < 2:
    sys.exit(f"error: {args.data} holds {len(episodes)} episode(s); the split needs 2")
# Chapter 1.1's split, the same draw from --seed: a tenth of the demo episodes validate.
shuffled = rng.permutation(episodes)
val_episodes = np.sort(shuffled[: max(1, len(episodes) // 10)])
tune_cpu(args.device)  # one thread, denormals flushed: after the data (device.py)

# The dataset every iteration grows: one row per expert-labelled frame. `added` is the
# iteration whose labels it is (0: demos), `seed` its episode's reset seed (-1 for a
# demo from --data, whose seed the dataset does not keep), `val` its split.
data = {"obs": obs, "action": demos["action"], "episode": episode_ids.astype(np.int64),
        "added": np.zeros(len(obs), np.int64), "seed": np.full(len(obs), -1),
        "val": np.isin(episode_ids, val_episodes)}


def add(frames, iteration):
    """Append labelled episodes, frames in episode order, and send a tenth of the new
    episodes (at least one) to validation, drawn from --seed as the demos' split was."""
    # ---- YOUR CODE: join FRAMES to every column of `data`, in place ---------------
    # frames["obs"], ["action"], ["seed"]: one row a frame, whole episodes, seed order
    raise NotImplementedError("ex1: write add(); see the exercise card")


# %% dagger.py#model sha256:04d6a8830d
class BCPolicy(nn.Module):
    """Chapter 1.1's policy: raw observation float32[B, 10] in, raw action float32[B, 2]
    out, a 3-layer MLP with the min/max stats inside, as buffers."""

    def __init__(self, hidden_dim: int, obs_min, obs_range, act_min, act_range):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(PushTEnv.OBS_DIM, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, PushTEnv.ACT_DIM),
        )
        self.register_buffer("obs_min", torch.as_tensor(obs_min))
        self.register_buffer("obs_range", torch.as_tensor(obs_range))
        self.register_buffer("act_min", torch.as_tensor(act_min))
        self.register_buffer("act_range", torch.as_tensor(act_range))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        scaled_obs = 2.0 * (obs - self.obs_min) / self.obs_range - 1.0
        scaled_action = self.net(scaled_obs.clamp(-1.0, 1.0))  # clamped, as in 1.1
        return (scaled_action + 1.0) / 2.0 * self.act_range + self.act_min


def min_and_range(values: np.ndarray):
    low, high = values.min(axis=0), values.max(axis=0)
    # A constant dim (the target's 4) has range 0: use 1, so it maps to a constant.
    return low, np.where(high - low > 1e-6, high - low, 1.0).astype(np.float32)


def train():
    """A fresh network fitted to every frame labelled so far, its stats taken from them:
    states the demos never reached are then inside [-1, 1], not clamped to its edge."""
    rows = ~data["val"]
    policy = BCPolicy(args.hidden_dim, *min_and_range(data["obs"][rows]),
                      *min_and_range(data["action"][rows])).to(device)
    split = [tuple(torch.from_numpy(data[key][mask]).to(device)
                   for key in ("obs", "action")) for mask in (rows, ~rows)]
    # Chapter 1.1's loop (Adam, minibatches, cosine decay) as one call: training.py.
    fitted = fit(policy, nn.functional.mse_loss, *split, epochs=args.epochs,
                 batch_size=args.batch_size, lr=args.lr, rng=rng)
    return policy, fitted


def acting(policy):  # the policy as play() wants it: raw obs[N, 10] in, actions out
    def act(obs_now):
        with torch.no_grad():
            return policy(torch.from_numpy(obs_now).to(device)).cpu().numpy()
    return act


# %% dagger.py#play sha256:b09472deb7
def play(act, seeds, beta):
    """One episode per start seed, all at once, with the expert riding along.

    Each episode carries its own ScriptedExpert, shown every state the episode visits,
    in order, so its one bit of memory (approaching or pushing) follows those states.
    Its action is each state's label; the action run is the expert's with probability
    `beta`, drawn per episode and per step, else the policy's: `act` maps obs[N, 10]
    to actions[N, 2] (None: the expert alone). Returns one record per episode, and per
    step t and episode n the state, label, policy action and running flag: [T, N, ...].
    """
    envs = PushTBatch()
    obs = envs.reset(seeds)
    experts = [ScriptedExpert() for _ in seeds]  # each starts approaching, as at reset
    start_distance = PushTEnv.block_target_distance(obs)
    returns, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    steps = {"obs": [], "label": [], "policy": [], "expert_ran": [], "running": []}
    pusher_xy = [obs[:, :2]]
    while not done.all():
        label = np.zeros((len(seeds), PushTEnv.ACT_DIM), dtype=np.float32)
        for n in np.flatnonzero(~done):  # an expert stops with its episode
            label[n] = experts[n].act(obs[n])
        mine = label if act is None else act(obs)
        # beta 0 or 1 draws nothing: evaluation and the demos leave --seed's stream be
        expert_runs = (rng.random(len(seeds)) < beta if 0 < beta < 1
                       else np.full(len(seeds), beta == 1))
        for key, value in zip(steps, (obs, label, mine, expert_runs, ~done),
                              strict=True):
            steps[key].append(value)
        obs, reward, done, info = envs.step(np.where(expert_runs[:, None], label, mine))
        returns += reward
        pusher_xy.append(obs[:, :2])
    records = evaluation.episode_records(seeds, start_distance, np.stack(pusher_xy),
                                         returns, info, envs.steps)
    return records, {key: np.stack(value) for key, value in steps.items()}


def collect(act, beta, first_seed, budget, last_seed, successes_only=False):
    """Exactly `budget` labelled frames from episodes played from first_seed on: whole
    episodes in seed order, the last one cut where the budget ends. Starts are played in
    batches; what a batch plays past the budget is dropped and never counted."""
    frames, kept, next_seed = {"obs": [], "action": [], "seed": []}, 0, first_seed
    report = {"first_seed": first_seed, "starts": 0, "successes": 0, "expert_steps": 0}
    while kept < budget:
        starts = min(32, -(-(budget - kept) // 100))  # about 100 frames a start
        if next_seed + starts > last_seed:
            sys.exit(f"error: the starts {first_seed}..{last_seed - 1} gave fewer than "
                     f"{budget} frames; ask for fewer labels")
        records, steps = play(act, list(range(next_seed, next_seed + starts)), beta)
        next_seed += starts
        for n, record in enumerate(records):
            if kept == budget or (successes_only and not record["success"]):
                continue
            take = min(record["steps"], budget - kept)
            frames["obs"].append(steps["obs"][:take, n])
            frames["action"].append(steps["label"][:take, n])
            frames["seed"].append(np.full(take, record["seed"]))
            kept, report["starts"] = kept + take, report["starts"] + 1
            report["successes"] += record["success"]
            report["expert_steps"] += int(steps["expert_ran"][:take, n].sum())
    return {key: np.concatenate(value) for key, value in frames.items()}, report


# %% dagger.py#shift sha256:cbbafbf9af
# Covariate shift, measured: how far a state lies from the demos, in the demos' own
# [-1, 1] scaling (fixed, so that every iteration is measured with one ruler).
demo_obs = data["obs"].copy()
demo_min, demo_range = min_and_range(demo_obs)


def scaled(states):
    return torch.from_numpy(2.0 * (states - demo_min) / demo_range - 1.0)


def nearest_demo(states, own_episode=None):
    """Distance from each state to the nearest demo frame, 1,024 states at a time;
    with `own_episode` (each state's demo episode), that episode's frames do not
    count."""
    reference, found = scaled(demo_obs), []
    for start in range(0, len(states), 1024):
        distance = torch.cdist(scaled(states[start:start + 1024]), reference)
        if own_episode is not None:
            same = own_episode[start:start + 1024, None] == episode_ids[None, :]
            distance = distance.masked_fill(torch.from_numpy(same), float("inf"))
        found.append(distance.min(dim=1).values)
    return torch.cat(found).numpy().astype(np.float64)


# The yardstick: a demo frame's distance to the other demos. A state the policy reaches
# is "off the demos" when it lies farther out than 95 % of the demos' own frames do.
spread = nearest_demo(demo_obs, episode_ids)
demo_spread = {f"p{q}": round(float(np.percentile(spread, q)), 6) for q in (50, 90, 95)}


def shift(act, steps):
    """The policy's covariate shift on the states it visited (steps from play())."""
    running = steps["running"]
    distance = nearest_demo(steps["obs"][running])
    gap = np.linalg.norm(steps["label"][running] - steps["policy"][running], axis=1)
    held = data["val"] & (data["added"] == 0)  # demo frames no network trained on
    demo_gap = np.linalg.norm(act(data["obs"][held]) - data["action"][held], axis=1)
    return {"states": int(running.sum()),
            "distance_p50": round(float(np.median(distance)), 6),
            "distance_p90": round(float(np.percentile(distance, 90)), 6),
            "off_demos": round(float(np.mean(distance > demo_spread["p95"])), 6),
            "disagreement": round(float(gap.mean()), 6),  # |a_expert - a_policy|
            "disagreement_on_demos": round(float(demo_gap.mean()), 6)}


# %% dagger.py#loop sha256:97c51f5da8
if args.extra_demo_labels:  # the baseline: the same labels spent on more demos instead
    frames, extra = collect(None, 1.0, EXTRA_DEMO_SEEDS, args.extra_demo_labels,
                            evaluation.EVAL_SEED_BASE, successes_only=True)
    add(frames, 0)  # as make demos does: only the episodes the expert solved
    print(f"extra demos: {args.extra_demo_labels} frames, {extra['starts']} episodes")
eval_seeds = evaluation.held_out_seeds(args.eval_episodes)  # whatever the --seed
history, also, act = [], {}, None  # act: the latest policy, from iteration 0 on
for iteration in range(args.iterations):
    started, beta, report = time.perf_counter(), args.beta_decay**iteration, None
    if iteration > 0:  # the last policy drives (with the expert, beta of the time)
        frames, report = collect(act, beta, TRAIN_SEEDS + BLOCK * (iteration - 1),
                                 args.labels_per_iteration,
                                 TRAIN_SEEDS + BLOCK * iteration)
        add(frames, iteration)
    policy, fitted = train()  # from scratch, on every label so far
    act = acting(policy)
    try:  # the held-out starts, the policy alone (beta 0), the expert watching
        rollouts, steps = play(act, eval_seeds, 0.0)
    except ValueError as error:  # a NaN action names its start; nothing is saved
        sys.exit(f"error: {error}; nothing saved")
    headline, measured = evaluation.summary(rollouts), shift(act, steps)
    also[f"it{iteration}"] = headline | {"eval_episodes": args.eval_episodes,
                                         "episodes": rollouts}
    history.append({"iteration": iteration, "beta": beta, "labels": len(data["obs"]),
                    "train_frames": int((~data["val"]).sum()), "collected": report,
                    "final_train_loss": round(fitted["train_loss"], 6),
                    "final_val_loss": round(fitted["val_loss"], 6),
                    "loss_curve": fitted["loss_curve"]} | measured | headline)
    print(f"iteration {iteration}: beta {beta:.3f}, {len(data['obs'])} labels, "
          f"{headline['successes']}/{args.eval_episodes} solved, off the demos "
          f"{history[-1]['off_demos']:.1%}, {time.perf_counter() - started:.0f} s")


# %% dagger.py#export sha256:54a60b1a24
# As in chapter 1.1: the last iteration's network as a state dict, a torch.export
# program and ONNX, and nothing called done until onnxruntime agrees with torch.
torch.save(policy.state_dict(), out.path / "dagger_policy.pt")
onnx_path = export_policy(policy, PushTEnv.OBS_DIM, PushTEnv.ACT_DIM, out.path /
                          "dagger_policy.onnx", program=out.path / "dagger_policy.pt2")
parity_delta = assert_parity(policy, onnx_path, PushTEnv.OBS_DIM, tol=1e-4)
print(f"onnx: max |torch - onnxruntime| = {parity_delta:.1e}")
np.savez(out.path / "dataset.npz", **data)  # every label, where it came from, its split

flags = ("iterations", "labels_per_iteration", "beta_decay", "extra_demo_labels",
         "epochs", "hidden_dim", "eval_episodes", "seed", "smoke")
metrics = {name: getattr(args, name) for name in flags} | {
    "labels": len(data["obs"]),  # every expert-labelled frame, demos included
    "iterations_run": history,  # per iteration: labels, losses, shift, success
    "demo_spread": demo_spread,  # the demos' own distance to the other demos
    "shift": measured,  # the last iteration's, as every run has one
    "also": also,  # each iteration's evaluation: RUN@itN on the page
    "final_train_loss": history[-1]["final_train_loss"],
    "final_val_loss": history[-1]["final_val_loss"],
    "parity_delta": float(f"{parity_delta:.2e}"),  # two significant digits; gate 1e-4
    "episodes": rollouts, "val_episodes": val_episodes.tolist(),
} | headline
metrics_text = json.dumps(metrics, indent=2, sort_keys=True) + "\n"
(out.path / "metrics.json").write_text(metrics_text, encoding="utf-8")
out.commit()  # the swap: --out now holds this run, all of it
print(f"outputs: {args.out}/ (metrics.json, dataset.npz, dagger_policy.onnx, .pt2)")
