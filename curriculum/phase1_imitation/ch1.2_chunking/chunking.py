# Generated from chapters/phase1_imitation/ch1.2_chunking.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.2_chunking/chunking.py`.
# %% chunking.py#setup sha256:94042d22ec
"""Chapter 1.2, action chunking: predict the next K actions at once, run some, replan.

The policy is chapter 1.1's MLP with a wider head: from one observation it predicts a
chunk of K future pusher velocities, fitted to the demos' next K actions (the tail past
an episode's end masked out of the loss). A rollout runs --n_action_steps of each chunk
before it plans again or, with --ensemble M, plans every step and averages the chunks
that cover it: ACT's temporal ensembling (Zhao et al. 2023, "Learning Fine-Grained
Bimanual Manipulation with Low-Cost Hardware").

    python curriculum/phase1_imitation/ch1.2_chunking/chunking.py --seed 0
    python curriculum/phase1_imitation/ch1.2_chunking/chunking.py --smoke --no-rerun
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from curriculum.common import evaluation, plans
from curriculum.common.assert_parity import assert_parity
from curriculum.common.demos import load_demos
from curriculum.common.device import banner, detect_device, tune_cpu
from curriculum.common.envs.pusht import PushTBatch, PushTEnv, gen_demos
from curriculum.common.export_chunks import export_chunk_policy
from curriculum.common.flags import finite, positive, seed
from curriculum.common.outputs import StagedOutput
from curriculum.common.recording import log_episodes, recorded_episodes
from curriculum.common.seeding import set_seed
from curriculum.common.training import fit

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"),
                    help="LeRobot v3.0 demos from `make demos` (--smoke makes its own)")
parser.add_argument("--out", type=Path, default=Path("outputs/ch1.2-chunking"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--chunk_size", type=positive(int, most=64), default=4,
                    help="K, actions predicted per observation (1 is chapter 1.1's BC)")
parser.add_argument("--n_action_steps", type=positive(int), default=None,
                    help="actions of each chunk run before the next plan (default K/2)")
parser.add_argument("--ensemble", type=finite, default=None, metavar="M",
                    help="plan every step, run the average of the chunks covering it, "
                         "the i-th oldest weighted exp(-M i) (ACT: M = 0.01)")
parser.add_argument("--loss", choices=("l1", "mse"), default="l1",
                    help="per action entry: absolute error (l1) or squared error (mse)")
parser.add_argument("--epochs", type=positive(int), default=600, help="data passes")
parser.add_argument("--batch_size", type=positive(int), default=128)
parser.add_argument("--lr", type=positive(float), default=1e-3, help="Adam's first lr")
parser.add_argument("--hidden_dim", type=positive(int, most=8192), default=512,
                    help="MLP width")
parser.add_argument("--seed", type=seed, default=0, help="for every random draw below")
parser.add_argument("--eval_episodes", default=evaluation.EVAL_STARTS,  # all 500
                    type=positive(int, most=evaluation.EVAL_STARTS),
                    help="how many of chapter 1.1's fixed held-out starts to roll out")
parser.add_argument("--also_n_action_steps", type=positive(int), nargs="+", default=[],
                    metavar="N", help="re-evaluate the network, N per plan (also.nN)")
parser.add_argument("--also_ensemble", type=finite, default=None, metavar="M",
                    help="re-evaluate it, ensembled with M (also.ensemble)")
parser.add_argument("--shove", type=positive(float), default=None, metavar="METERS",
                    help="Break it: each evaluation again, blocks moved at --shove_at")
parser.add_argument("--shove_at", type=positive(int), default=17,
                    help="17: one step after every plan of K <= 16 began")
parser.add_argument("--device", choices=("cuda", "mps", "cpu"), default=detect_device(),
                    help="default: the fastest here; only cpu runs repeat bit for bit")
parser.add_argument("--smoke", action="store_true",
                    help="3 epochs, 5 eval episodes, cpu, 6 new demos: for CI")
parser.add_argument("--rerun", action=argparse.BooleanOptionalAction, default=True,
                    help="record curves, rollouts and plans to OUT/chunking.rrd")
args = parser.parse_args()
K = args.chunk_size
if args.ensemble is not None:  # it plans at every step: record that, whatever was given
    args.n_action_steps = 1
elif args.n_action_steps is None:
    args.n_action_steps = max(1, K // 2)
for flag, steps in (("n_action_steps", [args.n_action_steps]),
                    ("also_n_action_steps", args.also_n_action_steps)):
    if max(steps, default=0) > K:  # a chunk holds only K actions
        parser.error(f"argument --{flag}: at most --chunk_size ({K}), got {max(steps)}")
if args.smoke:  # everything the byte-identical metrics.json depends on is pinned here
    args.epochs, args.eval_episodes, args.device = 3, 5, "cpu"
rng = set_seed(args.seed)  # the one Generator every draw below comes from
device = torch.device(args.device)
banner(f"ch1.2-chunking seed {args.seed}", device=args.device)
out = StagedOutput(args.out, kind="chunking-run", program="chunking.py")


# %% chunking.py#data sha256:fb3cc3c27e
if args.smoke:  # hermetic: 6 demos from this run's seed, inside this run's own folder
    args.data = gen_demos.smoke_demos(out.path, args.seed)
demos = load_demos(args.data)  # offline; a missing or damaged dataset: one line, exit
state, scene = demos["observation.state"], demos["observation.environment_state"]
obs = np.concatenate([state, scene], axis=1)  # (frames, 10), as in chapter 1.1
actions, episode_ids = demos["action"], demos["episode_index"]
episodes, first_frames, lengths = np.unique(episode_ids, return_index=True,
                                            return_counts=True)
if len(episodes) < 2:
    sys.exit(f"error: {args.data} holds {len(episodes)} episode(s); the split needs 2")
if np.any(np.diff(episode_ids) < 0):  # a chunk is a run of consecutive frames
    sys.exit(f"error: {args.data}: its frames are not stored episode by episode")

# The target of frame t is its episode's actions t .. t+K-1. Near an episode's end fewer
# than K remain: the rest repeat its last action (so every target has K rows) and
# is_pad marks them, to be left out of the loss. Nothing comes from the next episode.
last_frame = np.repeat(first_frames + lengths - 1, lengths)  # of each frame's episode
future = np.arange(len(actions))[:, None] + np.arange(K)[None, :]  # (frames, K)
is_pad = future > last_frame[:, None]
chunks = actions[np.minimum(future, last_frame[:, None])]  # (frames, K, 2)
if K > lengths.min():
    print(f"note: K={K} is longer than the shortest demo ({lengths.min()} steps): its "
          f"chunks end in padding, masked out ({is_pad.mean():.0%} of all targets)")

# Whole episodes to validation, never frames, with chapter 1.1's draw from --seed.
shuffled = rng.permutation(episodes)
val_episodes = np.sort(shuffled[: max(1, len(episodes) // 10)])
in_val = np.isin(episode_ids, val_episodes)


def min_and_range(values: np.ndarray):
    low, high = values.min(axis=0), values.max(axis=0)
    return low, np.where(high - low > 1e-6, high - low, 1.0).astype(np.float32)


obs_min, obs_range = min_and_range(obs[~in_val])
act_min, act_range = min_and_range(actions[~in_val])
split = {name: [torch.from_numpy(a[rows]).to(device) for a in (obs, chunks, ~is_pad)]
         for name, rows in (("train", ~in_val), ("val", in_val))}
print(f"data: {len(episodes)} episodes, {len(obs)} frames, chunks of {K}; "
      f"{len(episodes) - len(val_episodes)} train / {len(val_episodes)} val episodes")


# %% chunking.py#model sha256:7adc153d83
class ChunkPolicy(nn.Module):
    """Raw observation float32[B, 10] in, raw actions float32[B, K, 2] out.

    Chapter 1.1's MLP and in-graph min/max stats; only the last layer is K times wider.
    """

    def __init__(self, hidden_dim: int, chunk_size: int, obs_min, obs_range, act_min,
                 act_range):
        super().__init__()
        self.chunk_size = chunk_size
        self.net = nn.Sequential(
            nn.Linear(PushTEnv.OBS_DIM, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, chunk_size * PushTEnv.ACT_DIM),
        )
        self.register_buffer("obs_min", torch.as_tensor(obs_min))
        self.register_buffer("obs_range", torch.as_tensor(obs_range))
        self.register_buffer("act_min", torch.as_tensor(act_min))
        self.register_buffer("act_range", torch.as_tensor(act_range))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        scaled_obs = 2.0 * (obs - self.obs_min) / self.obs_range - 1.0
        scaled = self.net(scaled_obs.clamp(-1.0, 1.0))  # clamped, as in chapter 1.1
        scaled = scaled.reshape(-1, self.chunk_size, PushTEnv.ACT_DIM)
        return (scaled + 1.0) / 2.0 * self.act_range + self.act_min


policy = ChunkPolicy(args.hidden_dim, K, obs_min, obs_range, act_min, act_range)
policy = policy.to(device)


# %% chunking.py#train sha256:a27254a84d
def chunk_loss(predicted, target, valid):
    """Mean error per action entry over each chunk's real actions, padding left out.

    With K = 1 and mse this is chapter 1.1's loss, nn.functional.mse_loss."""
    error = predicted - target
    error = error.abs() if args.loss == "l1" else error.square()
    return (error * valid[..., None]).sum() / (valid.sum() * PushTEnv.ACT_DIM)


if args.rerun:
    import rerun as rr

    rr.init("zero2robot_ch1_2_chunking", spawn=False)
    rr.save(str(out.path / "chunking.rrd"))
tune_cpu(args.device)  # as in 1.1: one thread, denormal floats flushed to zero
# Chapter 1.1's loop, Adam on shuffled minibatches with a cosine decay, as one call:
# only the loss is new here (curriculum/common/training.py).
fitted = fit(policy, chunk_loss, split["train"], split["val"], epochs=args.epochs,
             batch_size=args.batch_size, lr=args.lr, rng=rng,
             rr=rr if args.rerun else None)


# %% chunking.py#ensemble sha256:9f767f0949
def ensembled(recent, m):
    """ACT's temporal ensemble: this step's action from every chunk that covers it.

    `recent` holds the last J chunks float32[N, K, 2], oldest first, one planned per
    step: chunk j was planned J-1-j steps ago, so its entry J-1-j is for this step. The
    weights are exp(-m j): m > 0 trusts older plans more, as ACT does; m < 0 newer ones.
    """
    predictions = np.stack([chunk[:, len(recent) - 1 - j]
                            for j, chunk in enumerate(recent)])
    weights = np.exp(-m * np.arange(len(recent)))[:, None, None]
    return (weights * predictions).sum(axis=0) / weights.sum()


# %% chunking.py#rollout sha256:b91a8d5e30
def rollout(plan, envs, seeds, n_action_steps, ensemble=None, shove=None, shove_at=0):
    """Play one episode per start seed, all at once, with chunks from `plan`.

    `plan` maps obs float32[N, 10] to chunks float32[N, K, 2]. Without `ensemble`, the
    first n_action_steps actions of each chunk run open loop, then it plans again; with
    it, it plans every step and runs `ensembled`. `shove` (m) moves every block still
    in play at step `shove_at`, each in a direction drawn from its start seed.
    """
    obs = envs.reset(seeds)
    start_distance = PushTEnv.block_target_distance(obs)
    returns, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    trace = {"pusher_xy": [obs[:, :2]], "action": [], "pos_err": [], "plan": []}
    recent, t = [], 0  # the chunks that still cover step t, oldest first
    while not done.all():
        if shove and t == shove_at:
            angle = np.array([np.random.default_rng(s).uniform(0, 2 * np.pi)
                              for s in seeds])
            running = np.flatnonzero(~done)
            obs = envs.displace_block(running, shove * np.cos(angle[running]),
                                      shove * np.sin(angle[running]))
        if ensemble is not None or t % n_action_steps == 0:
            recent = [*recent, plan(obs)][-K:]  # obs -> K actions, for every episode
            trace["plan"].append((t, recent[-1]))
        if ensemble is None:
            action = recent[-1][:, t % n_action_steps]  # open loop until the next plan
        else:
            action = ensembled(recent, ensemble)
        obs, reward, done, info = envs.step(action)  # rows already done stay put
        returns += reward
        t += 1
        trace["pusher_xy"].append(obs[:, :2])
        trace["action"].append(action)
        trace["pos_err"].append(info["pos_err"])
    records = evaluation.episode_records(seeds, start_distance,
                                         np.stack(trace["pusher_xy"]), returns, info,
                                         envs.steps)
    return records, trace


# %% chunking.py#eval sha256:9f0ec4ece5
def plan(obs_now):  # the policy as rollout() wants it: raw obs[N, 10] in, chunks out
    with torch.no_grad():
        return policy(torch.from_numpy(obs_now).to(device)).cpu().numpy()


def evaluate(n_action_steps, ensemble):
    """The policy on chapter 1.1's held-out starts, run one way (and shoved, with
    --shove): its metrics, and the trace of the unshoved rollout for the recording."""
    rollouts, trace = rollout(plan, PushTBatch(), seeds, n_action_steps, ensemble)
    result = evaluation.summary(rollouts) | {
        "n_action_steps": n_action_steps, "ensemble": ensemble, "episodes": rollouts,
        # at each stall that began with a plan, the speed it asked of each of K entries
        "plan_at_stalls": plans.speeds_at_stalls(trace, rollouts)}
    if args.shove:  # the same policy on the same starts, once more with a shove
        shoved, _ = rollout(plan, PushTBatch(), seeds, n_action_steps, ensemble,
                            args.shove, args.shove_at)
        result["shoved"] = {"successes": sum(r["success"] for r in shoved),
                            "episodes": shoved}
    print(f"eval, {n_action_steps} per plan, ensemble {ensemble}: {result['successes']}"
          f"/{len(seeds)} solved, stall share {result['mean_stall_share']:.3f}"
          + (f", shoved {result['shoved']['successes']}" if args.shove else ""))
    return result, trace


seeds = evaluation.held_out_seeds(args.eval_episodes)  # the same, whatever the --seed
eval_started = time.perf_counter()
try:
    headline, trace = evaluate(args.n_action_steps, args.ensemble)
    also = {f"n{n}": evaluate(n, None)[0] for n in args.also_n_action_steps}
    if args.also_ensemble is not None:
        also["ensemble"] = evaluate(1, args.also_ensemble)[0]
except ValueError as error:  # a NaN action names its start; nothing is saved
    sys.exit(f"error: {error}; nothing saved")
print(f"eval: {time.perf_counter() - eval_started:.1f} s")
recorded = recorded_episodes(headline["episodes"])  # first 10, then up to 10 failures
if args.rerun:  # and each plan, drawn where it would take the pusher
    draw_plan = plans.plan_drawer(rr, trace)
    log_episodes(rr, headline["episodes"], trace, recorded, per_step=draw_plan)


# %% chunking.py#export sha256:334d845cf7
# As in chapter 1.1: the state dict, the torch.export program, and ONNX checked against
# torch before anything is called done. The ONNX file also says how it was run.
torch.save(policy.state_dict(), out.path / "chunk_policy.pt")
onnx_path = export_chunk_policy(
    policy, K, out.path / "chunk_policy.onnx", n_action_steps=args.n_action_steps,
    ensemble=args.ensemble, program=out.path / "chunk_policy.pt2")
parity_delta = assert_parity(policy, onnx_path, PushTEnv.OBS_DIM, tol=1e-4)
print(f"onnx: max |torch - onnxruntime| = {parity_delta:.1e}")

flags = ("chunk_size", "loss", "epochs", "eval_episodes", "hidden_dim", "seed", "shove",
         "shove_at", "smoke")
metrics = {name: getattr(args, name) for name in flags} | headline | {
    "final_train_loss": round(fitted["train_loss"], 6),
    "final_val_loss": round(fitted["val_loss"], 6),
    "loss_curve": fitted["loss_curve"],  # per epoch: mean train step loss, val loss
    "parity_delta": float(f"{parity_delta:.2e}"),  # two significant digits; gate 1e-4
    "val_episodes": val_episodes.tolist(), "recorded_episodes": recorded,
} | ({"also": also} if also else {})  # other ways of running the same network
metrics_text = json.dumps(metrics, indent=2, sort_keys=True) + "\n"
(out.path / "metrics.json").write_text(metrics_text, encoding="utf-8")
if args.rerun:
    rr.disconnect()  # flush the recording before the folder moves into place
out.commit()  # the swap: --out now holds this run, all of it
print(f"outputs: {args.out}/ (metrics.json, chunk_policy.onnx, .pt, .pt2)")
