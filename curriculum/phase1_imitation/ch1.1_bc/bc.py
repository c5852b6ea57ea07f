# Generated from chapters/phase1_imitation/ch1.1_bc.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.1_bc/bc.py`.
# %% bc.py#setup sha256:525415c7b2
"""Chapter 1.1, behavior cloning: fit an MLP from PushT observations to expert actions.

Train on LeRobot-format demos with mean squared error, roll the policy out on start
poses it never trained on, export it to ONNX (tensor contract v1) and check the export.
Background: Pomerleau 1989 (ALVINN) for cloning a driver; Ross, Gordon and Bagnell 2011
(DAgger) for covariate shift; Chi et al. 2023 (Diffusion Policy) for PushT and min/max
normalization to [-1, 1].

    python curriculum/phase1_imitation/ch1.1_bc/bc.py --seed 0
    python curriculum/phase1_imitation/ch1.1_bc/bc.py --smoke --no-rerun  # tiny, for CI
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from curriculum.common.assert_parity import assert_parity
from curriculum.common.demos import load_demos
from curriculum.common.device import banner, detect_device, tune_cpu
from curriculum.common.envs.pusht import PushTBatch, PushTEnv, gen_demos
from curriculum.common.evaluation import (
    EVAL_STARTS,
    episode_records,
    held_out_seeds,
    summary,
)
from curriculum.common.export_onnx import export_policy
from curriculum.common.flags import positive, seed
from curriculum.common.outputs import StagedOutput
from curriculum.common.recording import log_episodes, recorded_episodes
from curriculum.common.seeding import set_seed

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"),
                    help="LeRobot v3.0 demos from `make demos` (--smoke makes its own)")
parser.add_argument("--out", type=Path, default=Path("outputs/ch1.1-bc"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--epochs", type=positive(int), default=600, help="data passes")
parser.add_argument("--batch_size", type=positive(int), default=128)
parser.add_argument("--lr", type=positive(float), default=1e-3, help="Adam's first lr")
parser.add_argument("--lr_schedule", choices=("cosine", "constant"), default="cosine",
                    help="cosine: decay to 0 over the run; constant: --lr throughout")
parser.add_argument("--hidden_dim", type=positive(int, most=8192), default=512,
                    help="MLP width (past 8192 the weights alone outgrow a laptop)")
parser.add_argument("--seed", type=seed, default=0, help="for every random draw below")
parser.add_argument("--eval_episodes", type=positive(int, most=EVAL_STARTS),
                    default=EVAL_STARTS, help="of the fixed held-out starts every run "
                    "is graded on, how many to roll out")
parser.add_argument("--normalize", choices=("full", "narrow"), default="full",
                    help="stats from all training episodes (full) or the 20%% starting "
                         "nearest the target")
parser.add_argument("--device", choices=("cuda", "mps", "cpu"), default=detect_device(),
                    help="default: the fastest here; only cpu runs repeat bit for bit")
parser.add_argument("--smoke", action="store_true",
                    help="3 epochs, 5 eval episodes, cpu, 6 new demos: for CI")
parser.add_argument("--rerun", action=argparse.BooleanOptionalAction, default=True,
                    help="record curves and rollouts to OUT/bc.rrd")
args = parser.parse_args()

if args.smoke:  # everything the byte-identical metrics.json depends on is pinned here
    args.epochs, args.eval_episodes, args.device = 3, 5, "cpu"
rng = set_seed(args.seed)  # the one Generator every draw below comes from
device = torch.device(args.device)
banner(f"ch1.1-bc seed {args.seed}", device=args.device)  # after --smoke: the real one
# Every file goes to a staging folder that replaces --out only when the run is complete,
# so --out holds all of the last run or all of this one. A bad --out stops here.
out = StagedOutput(args.out, kind="bc-run", program="bc.py")


# %% bc.py#data sha256:0b8695b774
if args.smoke:  # hermetic: 6 demos from this run's seed, inside this run's own folder
    args.data = gen_demos.smoke_demos(out.path, args.seed)

demos = load_demos(args.data)  # offline; a missing or damaged dataset: one line, exit
# LeRobot keeps the robot's own state (pusher x, y) apart from the scene's (block and
# target pose); the policy sees both, joined in PushTEnv.OBS_LAYOUT order: (frames, 10).
state, scene = demos["observation.state"], demos["observation.environment_state"]
obs = np.concatenate([state, scene], axis=1)
actions = demos["action"]  # (frames, 2), pusher velocity in [-1, 1]
episode_ids = demos["episode_index"]  # (frames,) the demo each frame belongs to

# Split whole episodes, never frames: neighbouring frames are 0.1 s apart and nearly
# equal, so a frame split would grade the net on near-copies of its training data.
episodes, first_frames = np.unique(episode_ids, return_index=True)
if len(episodes) < 2:
    sys.exit(f"error: {args.data} holds {len(episodes)} episode(s); the split needs 2")
shuffled = rng.permutation(episodes)
val_episodes = np.sort(shuffled[: max(1, len(episodes) // 10)])  # 10 %, at least one
train_episodes = np.sort(shuffled[len(val_episodes):])
in_val = np.isin(episode_ids, val_episodes)

# Min/max stats map each input and output dim to [-1, 1]. `narrow` takes them from the
# fifth of training episodes whose block starts nearest the target (the Break it flag).
if args.normalize == "narrow":
    start = obs[first_frames[np.searchsorted(episodes, train_episodes)]]
    start_distance = PushTEnv.block_target_distance(start)
    by_distance = np.argsort(start_distance, kind="stable")
    nearest = train_episodes[by_distance[: max(1, len(train_episodes) // 5)]]
    stats_frames = np.isin(episode_ids, nearest)
else:
    stats_frames = ~in_val


def min_and_range(values: np.ndarray):
    low, high = values.min(axis=0), values.max(axis=0)
    # A constant dim (the target's 4) has range 0: use 1, so it maps to a constant.
    return low, np.where(high - low > 1e-6, high - low, 1.0).astype(np.float32)


obs_min, obs_range = min_and_range(obs[stats_frames])
act_min, act_range = min_and_range(actions[stats_frames])
train_obs = torch.from_numpy(obs[~in_val]).to(device)
train_actions = torch.from_numpy(actions[~in_val]).to(device)
val_obs = torch.from_numpy(obs[in_val]).to(device)
val_actions = torch.from_numpy(actions[in_val]).to(device)
print(f"data: {len(episodes)} episodes, {len(obs)} frames; {len(train_episodes)} train "
      f"/ {len(val_episodes)} val episodes; stats from {int(stats_frames.sum())} "
      f"frames ({args.normalize})")


# %% bc.py#model sha256:4695a2daa3
class BCPolicy(nn.Module):
    """Raw observation float32[B, 10] in, raw action float32[B, 2] out: a 3-layer MLP.

    The min/max stats are buffers: they travel inside the checkpoint, the exported
    file and the ONNX graph, so no consumer (the playground included) can forget them or
    apply them twice. The MLP is plain on purpose: what limits cloning is the demos.
    """

    def __init__(self, hidden_dim: int, obs_min, obs_range, act_min, act_range):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(PushTEnv.OBS_DIM, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, PushTEnv.ACT_DIM),
        )
        self.register_buffer("obs_min", torch.as_tensor(obs_min))  # saved, not trained
        self.register_buffer("obs_range", torch.as_tensor(obs_range))
        self.register_buffer("act_min", torch.as_tensor(act_min))
        self.register_buffer("act_range", torch.as_tensor(act_range))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        scaled_obs = 2.0 * (obs - self.obs_min) / self.obs_range - 1.0
        # Training inputs already lie in [-1, 1], so the clamp only acts on states the
        # stats never covered: there it pins them to the edge of the known world.
        scaled_action = self.net(scaled_obs.clamp(-1.0, 1.0))
        return (scaled_action + 1.0) / 2.0 * self.act_range + self.act_min


policy = BCPolicy(args.hidden_dim, obs_min, obs_range, act_min, act_range).to(device)


# %% bc.py#train sha256:332811bf49
if args.rerun:
    import rerun as rr

    rr.init("zero2robot_ch1_1_bc", spawn=False)  # rerun ids: letters, digits, _ and -
    rr.save(str(out.path / "bc.rrd"))
# One CPU thread, denormals flushed to zero (device.py says why): after the data.
tune_cpu(args.device)

# Plain minibatch SGD on tensors in memory: a batch is a slice of a shuffled index.
# MSE fits the mean action the demos took in each state, which is right when they agree
# and wrong when they disagree (chapter 1.2 starts there).
# fused: one kernel for the whole Adam update; unfused, it took half of each CPU step.
optimizer = torch.optim.Adam(policy.parameters(), args.lr, fused=device.type != "mps")
total_steps = args.epochs * math.ceil(len(train_obs) / args.batch_size)
schedule = torch.optim.lr_scheduler  # cosine: decay to 0 so the last epochs settle
scheduler = (schedule.CosineAnnealingLR(optimizer, T_max=total_steps)
             if args.lr_schedule == "cosine" else schedule.ConstantLR(optimizer, 1.0))
batch_order = torch.Generator().manual_seed(int(rng.integers(2**62)))  # from --seed too
step, train_started, loss_curve = 0, time.perf_counter(), {"train": [], "val": []}
for epoch in range(args.epochs):
    policy.train()
    step_losses = []
    shuffled_rows = torch.randperm(len(train_obs), generator=batch_order)
    for batch in shuffled_rows.split(args.batch_size):
        loss = nn.functional.mse_loss(policy(train_obs[batch]), train_actions[batch])
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        scheduler.step()
        step_losses.append(loss.detach())
    step_losses = torch.stack(step_losses).cpu().numpy()  # one device sync per epoch
    if not np.isfinite(step_losses).all():  # diverged: every later number is noise
        bad = int(np.argmin(np.isfinite(step_losses)))
        sys.exit(f"error: the loss became {step_losses[bad]} at epoch {epoch}, step "
                 f"{step + bad} (try a smaller --lr); nothing saved")
    policy.eval()
    with torch.no_grad():
        val_loss = nn.functional.mse_loss(policy(val_obs), val_actions).item()
    train_loss = float(step_losses.mean())
    loss_curve["train"].append(float(f"{train_loss:.6g}"))  # 6 significant digits
    loss_curve["val"].append(float(f"{val_loss:.6g}"))
    if args.rerun:  # an epoch of losses in one call: logging stays off the hot path
        epoch_steps = np.arange(step, step + len(step_losses))
        rr.send_columns("policy/loss/train",
                        indexes=[rr.TimeColumn("step", sequence=epoch_steps)],
                        columns=rr.Scalars.columns(scalars=step_losses.astype(float)))
        rr.set_time("step", sequence=epoch_steps[-1])
        rr.log("policy/loss/val", rr.Scalars([val_loss]))
    step += len(step_losses)
    if epoch % 50 == 0 or epoch == args.epochs - 1:
        print(f"epoch {epoch:4d}  train_loss {train_loss:.5f}  val_loss {val_loss:.5f}")
train_seconds = time.perf_counter() - train_started
print(f"train: {step} steps in {train_seconds:.1f} s "
      f"({1e3 * train_seconds / step:.2f} ms/step, {torch.get_num_threads()} threads)")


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


# %% bc.py#eval sha256:bb8d5810ee
# The loss graded the policy on the expert's states; a rollout lets the policy choose
# its own states, and small errors compound there (covariate shift). Rollouts show it.
def act(obs_now):  # the policy as rollout() wants it: raw obs[N, 10] in, actions out
    with torch.no_grad():
        return policy(torch.from_numpy(obs_now).to(device)).cpu().numpy()


eval_started = time.perf_counter()
try:  # the same fixed held-out starts for every run, whatever its --seed
    rollouts, trace = rollout(act, PushTBatch(), held_out_seeds(args.eval_episodes))
except ValueError as error:  # a NaN action names its start; nothing is saved
    sys.exit(f"error: {error}; nothing saved")
headline = summary(rollouts)  # successes, success_rate and the per-episode means
print(f"eval: {headline['successes']}/{args.eval_episodes} held-out starts solved in "
      f"{time.perf_counter() - eval_started:.1f} s, mean return "
      f"{headline['mean_episode_return']:.3f}, mean final coverage "
      f"{headline['mean_final_coverage']:.3f}")
recorded = recorded_episodes(rollouts)  # first 10, then up to 10 failures
if args.rerun:  # laid end to end on the sim_time timeline
    log_episodes(rr, rollouts, trace, recorded)
# Near/far split for Break it: starts whose block lies within NEAR_M of the target.
NEAR_M = 0.12  # near and far: Break it shows how many starts fall on each side
near = [r["success"] for r in rollouts if r["start_distance"] < NEAR_M]
far = [r["success"] for r in rollouts if r["start_distance"] >= NEAR_M]
near_far = {"near_m": NEAR_M, "near": {"episodes": len(near), "successes": sum(near)},
            "far": {"episodes": len(far), "successes": sum(far)}}


# %% bc.py#export sha256:5f7f8d906b
# Export for the browser, then refuse to call it done unless onnxruntime agrees.
# bc_policy.pt: the state dict (weights and stats), for torch.load(weights_only=True);
# bc_policy.pt2: the torch.export program, which runs without BCPolicy's source.
torch.save(policy.state_dict(), out.path / "bc_policy.pt")
onnx_path = export_policy(policy, PushTEnv.OBS_DIM, PushTEnv.ACT_DIM, out.path /
                          "bc_policy.onnx", program=out.path / "bc_policy.pt2")
parity_delta = assert_parity(policy, onnx_path, PushTEnv.OBS_DIM, tol=1e-4)
print(f"onnx: max |torch - onnxruntime| = {parity_delta:.1e}")

flags = ("epochs", "eval_episodes", "hidden_dim", "lr_schedule", "normalize", "seed")
metrics = {name: getattr(args, name) for name in (*flags, "smoke")} | {
    "final_train_loss": round(train_loss, 6), "final_val_loss": round(val_loss, 6),
    "loss_curve": loss_curve,  # per epoch: mean train step loss, val loss
    "parity_delta": float(f"{parity_delta:.2e}"),  # two significant digits; gate 1e-4
    "episodes": rollouts,  # per held-out start: where it began and how it ended
    "near_far": near_far, "val_episodes": val_episodes.tolist(),
    "recorded_episodes": recorded,  # the episodes bc.rrd shows, in its order
} | headline
metrics_text = json.dumps(metrics, indent=2, sort_keys=True) + "\n"
(out.path / "metrics.json").write_text(metrics_text, encoding="utf-8")
if args.rerun:
    rr.disconnect()  # flush the recording before the folder moves into place
out.commit()  # the swap: --out now holds this run, all of it
print(f"outputs: {args.out}/ (metrics.json, bc_policy.onnx, .pt, .pt2)")
if args.rerun:
    print(f"recording: view it with `rerun {args.out / 'bc.rrd'}`")
