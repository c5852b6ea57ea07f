# Generated from chapters/phase1_imitation/ch1.1_bc.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/solutions/ex1_bughunt_normalize_twice.py`.
# %% bc.py#setup sha256:6d430848a6
"""Chapter 1.1, behavior cloning: fit an MLP from PushT observations to expert actions.

Train on LeRobot-format demos with mean squared error, roll the policy out on start poses
it never trained on, export it to ONNX (tensor contract v1) and check the export.
Background: Pomerleau 1989 (ALVINN) for cloning a driver; Ross, Gordon and Bagnell 2011
(DAgger) for covariate shift; Chi et al. 2023 (Diffusion Policy) for PushT and min/max
normalization to [-1, 1].

    python curriculum/phase1_imitation/ch1.1_bc/bc.py --seed 0
    python curriculum/phase1_imitation/ch1.1_bc/bc.py --smoke --no-rerun   # tiny, hermetic, for CI
"""

import argparse
import json
import math
import os
import shutil
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn

# The book's scripts run from the repo root as plain files; this makes `curriculum.common` importable.
sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

from curriculum.common.assert_parity import assert_parity  # noqa: E402
from curriculum.common.device import banner, detect_device  # noqa: E402
from curriculum.common.envs.pusht import PushTEnv, gen_demos  # noqa: E402
from curriculum.common.export_onnx import export_policy  # noqa: E402
from curriculum.common.seeding import set_seed  # noqa: E402


def positive(kind):
    def parse(text):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value
    return parse


parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"),
                    help="LeRobot v3.0 demo dataset, e.g. `make demos` output (--smoke makes its own)")
parser.add_argument("--out", type=Path, default=Path("outputs/ch1.1-bc"), help="folder for this run's files")
parser.add_argument("--epochs", type=positive(int), default=600, help="passes over the training frames")
parser.add_argument("--batch_size", type=positive(int), default=128)
parser.add_argument("--lr", type=positive(float), default=1e-3, help="Adam's starting lr; cosine decay to 0")
parser.add_argument("--hidden_dim", type=positive(int), default=512, help="width of both hidden layers")
parser.add_argument("--seed", type=int, default=0, help="drives the split, init, batch order and eval starts")
parser.add_argument("--eval_episodes", type=positive(int), default=50, help="rollouts on held-out starts")
parser.add_argument("--normalize", choices=("full", "narrow"), default="full",
                    help="stats from all training episodes (full) or the 20%% starting nearest the target")
parser.add_argument("--device", choices=("cuda", "mps", "cpu"), default=detect_device(),
                    help="default: the fastest here; only cpu runs are bit-for-bit reproducible")
parser.add_argument("--smoke", action="store_true",
                    help="3 epochs, 5 eval episodes, cpu, on 6 fresh demos: a run CI can byte-compare")
parser.add_argument("--rerun", action=argparse.BooleanOptionalAction, default=True,
                    help="record curves and rollouts to OUT/bc.rrd")
args = parser.parse_args()
if args.seed < 0:
    parser.error(f"argument --seed: must be >= 0, got {args.seed}")

if args.smoke:  # everything the byte-identical metrics.json depends on is pinned here
    args.epochs, args.eval_episodes, args.device = 3, 5, "cpu"
rng = set_seed(args.seed)  # the one Generator every draw below comes from
device = torch.device(args.device)
if device.type == "cpu":
    # A 512-wide MLP at batch 128 is too little work to split across threads: on a busy
    # machine the hand-offs between threads cost more than the matmuls (benchmarks/bench_bc.py
    # measures it). One thread is also the most reproducible choice.
    torch.set_num_threads(1)
    # Late in training Adam's second moments shrink into denormal floats, which x86 CPUs
    # compute far slower; flushing them to zero took 60 epochs from 4.2 to 2.9 ms a step.
    torch.set_flush_denormal(True)
banner(f"ch1.1-bc seed {args.seed}", device=args.device)  # after --smoke: the device really used


def write_atomically(path: Path, write) -> None:
    """`write(tmp)`, then rename tmp to `path`: a crash never leaves a half-written file."""
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


# %% bc.py#data sha256:747e1e37c8
if args.smoke:
    # Hermetic: rebuild the 6 demos from this run's seed every time. A leftover set from
    # another seed would train on the wrong data while metrics.json claims this seed.
    args.data = args.out / "smoke-demos"
    shutil.rmtree(args.data, ignore_errors=True)
    args.out.mkdir(parents=True, exist_ok=True)
    gen_demos.main(["--episodes", "6", "--seed", str(args.seed), "--out", str(args.data), "--no-video"])

# Cheap checks first: the LeRobot import below costs seconds and a gigabyte.
info_file = args.data / "meta" / "info.json"
if not info_file.is_file():
    sys.exit(f"error: no dataset at {args.data} (no meta/info.json); make one with `make demos` or "
             f"`python curriculum/common/envs/pusht/gen_demos.py --episodes 500 --out {args.data} --no-video`")
try:
    features = json.loads(info_file.read_text())["features"]
except (json.JSONDecodeError, KeyError, TypeError) as err:
    sys.exit(f"error: {info_file} is not a LeRobot info.json ({type(err).__name__}: {err})")
for key, width in (("observation.state", PushTEnv.OBS_DIM), ("action", PushTEnv.ACT_DIM)):
    shape = tuple(features.get(key, {}).get("shape", ()))
    if shape != (width,):
        sys.exit(f"error: {info_file}: feature {key!r} has shape {shape or 'missing'}, "
                 f"but PushT needs ({width},)")

from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

# `[:]` reads each column as one array; stepping through a column row by row is far slower.
dataset = LeRobotDataset("local/pusht-demos", root=args.data, video_backend="pyav")
columns = dataset.hf_dataset.with_format("numpy")[:]
obs = np.asarray(columns["observation.state"], dtype=np.float32)  # (frames, 10), layout in pusht_env.py
actions = np.asarray(columns["action"], dtype=np.float32)  # (frames, 2), pusher velocity in [-1, 1]
episode_ids = np.asarray(columns["episode_index"])  # (frames,) the demo each frame belongs to

# Split whole episodes, never frames: neighbouring frames are 0.1 s apart and nearly equal,
# so a frame split would grade the net on near-copies of its training data.
episodes, first_frames = np.unique(episode_ids, return_index=True)
if len(episodes) < 2:
    sys.exit(f"error: {args.data} holds {len(episodes)} episode(s); the train/val split needs at least 2")
shuffled = rng.permutation(episodes)
val_episodes = np.sort(shuffled[: max(1, len(episodes) // 10)])  # 10 %, at least one
train_episodes = np.sort(shuffled[len(val_episodes):])
in_val = np.isin(episode_ids, val_episodes)

# Min/max stats map each input and output dim to [-1, 1]. `narrow` takes them from the
# fifth of training episodes whose block starts nearest the target (the Break it flag).
if args.normalize == "narrow":
    start = obs[first_frames[np.searchsorted(episodes, train_episodes)]]
    start_distance = PushTEnv.block_target_distance(start)
    nearest = train_episodes[np.argsort(start_distance, kind="stable")[: max(1, len(train_episodes) // 5)]]
    stats_frames = np.isin(episode_ids, nearest)
else:
    stats_frames = ~in_val


def min_and_range(values: np.ndarray):
    low, high = values.min(axis=0), values.max(axis=0)
    # A constant dim (the target's 4) has range 0: use 1 so it maps to a constant, not to 0/0.
    return low, np.where(high - low > 1e-6, high - low, 1.0).astype(np.float32)


obs_min, obs_range = min_and_range(obs[stats_frames])
act_min, act_range = min_and_range(actions[stats_frames])
train_obs, train_actions = (torch.from_numpy(a[~in_val]).to(device) for a in (obs, actions))
val_obs, val_actions = (torch.from_numpy(a[in_val]).to(device) for a in (obs, actions))
print(f"data: {len(episodes)} episodes, {len(obs)} frames; {len(train_episodes)} train / "
      f"{len(val_episodes)} val episodes; stats from {int(stats_frames.sum())} frames ({args.normalize})")


# %% bc.py#model sha256:7d054e923e
class BCPolicy(nn.Module):
    """Raw observation float32[B, 10] in, raw action float32[B, 2] out, through a 3-layer MLP.

    The min/max stats are buffers: they travel inside the checkpoint, the TorchScript file
    and the ONNX graph, so no consumer (the playground included) can forget them or apply
    them twice. The MLP is plain on purpose: what limits cloning is the demos, not the width.
    """

    def __init__(self, hidden_dim: int, obs_min, obs_range, act_min, act_range):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(PushTEnv.OBS_DIM, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, PushTEnv.ACT_DIM),
        )
        self.register_buffer("obs_min", torch.as_tensor(obs_min))  # buffers: saved, never trained
        self.register_buffer("obs_range", torch.as_tensor(obs_range))
        self.register_buffer("act_min", torch.as_tensor(act_min))
        self.register_buffer("act_range", torch.as_tensor(act_range))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        scaled_obs = 2.0 * (obs - self.obs_min) / self.obs_range - 1.0
        # Training inputs already lie in [-1, 1], so the clamp only acts on states the stats
        # never covered: there it pins them to the edge of the known world.
        scaled_action = self.net(scaled_obs.clamp(-1.0, 1.0))
        return (scaled_action + 1.0) / 2.0 * self.act_range + self.act_min


policy = BCPolicy(args.hidden_dim, obs_min, obs_range, act_min, act_range).to(device)


# %% bc.py#train sha256:e126d3a3b9
args.out.mkdir(parents=True, exist_ok=True)
if args.rerun:
    import rerun as rr

    rr.init("zero2robot_ch1_1_bc", spawn=False)  # rerun ids: letters, digits, _ and -
    rr.save(str(args.out / "bc.rrd"))

# Plain minibatch SGD on tensors already in memory: a batch is a slice of a shuffled index.
# MSE fits the mean action the demos took in each state, which is right when they agree
# and wrong when they disagree (chapter 1.2 starts there).
# fused: one kernel for the whole Adam update; unfused, the update took half of each CPU step.
optimizer = torch.optim.Adam(policy.parameters(), lr=args.lr, fused=device.type in ("cpu", "cuda"))
steps_per_epoch = math.ceil(len(train_obs) / args.batch_size)
# Cosine decay to 0 over every step of the run, so the last epochs settle instead of bouncing.
scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=args.epochs * steps_per_epoch)
batch_order = torch.Generator().manual_seed(int(rng.integers(2**62)))  # the shuffle, from --seed too
step, train_started = 0, time.perf_counter()
for epoch in range(args.epochs):
    policy.train()
    step_losses = []
    for batch in torch.randperm(len(train_obs), generator=batch_order).split(args.batch_size):
        loss = nn.functional.mse_loss(policy(train_obs[batch]), train_actions[batch])
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        scheduler.step()
        step_losses.append(loss.detach())
    step_losses = torch.stack(step_losses).cpu().numpy()  # one device sync per epoch, not per step
    policy.eval()
    with torch.no_grad():
        val_loss = nn.functional.mse_loss(policy(val_obs), val_actions).item()
    train_loss = float(step_losses.mean())
    if args.rerun:  # a whole epoch of train losses in one call: logging stays off the hot path
        epoch_steps = np.arange(step, step + len(step_losses))
        rr.send_columns("policy/loss/train", indexes=[rr.TimeColumn("step", sequence=epoch_steps)],
                        columns=rr.Scalars.columns(scalars=step_losses.astype(np.float64)))
        rr.set_time("step", sequence=epoch_steps[-1])
        rr.log("policy/loss/val", rr.Scalars([val_loss]))
    step += len(step_losses)
    if epoch % 50 == 0 or epoch == args.epochs - 1:
        print(f"epoch {epoch:4d}  train_loss {train_loss:.5f}  val_loss {val_loss:.5f}")
train_seconds = time.perf_counter() - train_started
print(f"train: {step} steps in {train_seconds:.1f} s ({1e3 * train_seconds / step:.2f} ms/step)")

# bc_policy.pt: the state dict (weights and stats), loadable with torch.load(weights_only=True).
# bc_policy.ts.pt: TorchScript carries its own code, so assert_parity's CLI needs no BCPolicy.
write_atomically(args.out / "bc_policy.pt", lambda tmp: torch.save(policy.state_dict(), tmp))
with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=".*torch.jit.script.* is deprecated")
    scripted = torch.jit.script(policy)
write_atomically(args.out / "bc_policy.ts.pt", lambda tmp: scripted.save(str(tmp)))


# %% bc.py#rollout sha256:25b18b5543
def rollout(act, env, reset_seed):
    """Play one episode from `env.reset(seed=reset_seed)` until done; `act` picks the actions.

    `act` maps an observation float32[10] to an action float32[2]. The result says where
    the episode began and how it ended, plus a per-step `trace` for the recording. Nothing
    is logged here, so the same act and seed always give the same dict.
    """
    obs = env.reset(seed=reset_seed)
    start_distance = float(PushTEnv.block_target_distance(obs))
    episode_return, done = 0.0, False
    trace = {"sim_time": [], "action": [], "pos_err": []}
    while not done:
        action = act(obs)
        obs, reward, done, info = env.step(action)
        episode_return += reward
        trace["sim_time"].append(env.data.time)
        trace["action"].append(action)
        trace["pos_err"].append(info["pos_err"])
    return {"seed": reset_seed, "start_distance": round(start_distance, 6),
            "success": bool(info["success"]), "final_pos_err": round(info["pos_err"], 6),
            "final_coverage": round(info["coverage"], 6),
            "episode_return": round(episode_return, 6), "trace": trace}


# %% bc.py#eval sha256:016c5b211c
# The loss graded the policy on the expert's states; a rollout lets the policy choose its
# own states, and small errors compound there (covariate shift). Only rollouts show it.
env = PushTEnv()


def act(obs_now):  # the policy as rollout() wants it: one raw observation, one raw action
    with torch.no_grad():
        return policy(torch.from_numpy(obs_now).to(device)[None])[0].cpu().numpy()


if args.rerun:
    rr.reset_time()  # eval entities live on sim_time only, not at the last training step
episode_seconds = PushTEnv.MAX_STEPS / PushTEnv.CONTROL_HZ  # episodes end to end on sim_time
rollouts = []
for episode in range(args.eval_episodes):
    # Demo i used reset seed `seed + i`: these starts are held out.
    result = rollout(act, env, reset_seed=10_000 + args.seed + episode)
    trace = result.pop("trace")
    if args.rerun:
        for sim_time, action, pos_err in zip(*trace.values(), strict=True):
            rr.set_time("sim_time", duration=episode * episode_seconds + sim_time)
            rr.log("policy/action", rr.Scalars(action.astype(np.float64)))
            rr.log("eval/pos_err", rr.Scalars([pos_err]))
        rr.log("eval/success", rr.Scalars([float(result["success"])]))
        rr.log("eval/episode_return", rr.Scalars([result["episode_return"]]))
    rollouts.append(result)
successes = sum(r["success"] for r in rollouts)
mean_return = float(np.mean([r["episode_return"] for r in rollouts]))
print(f"eval: {successes}/{args.eval_episodes} held-out starts solved, mean return {mean_return:.3f}")
# Near/far split for Break it: starts whose block lies within NEAR_M of the target vs the rest.
NEAR_M = 0.12  # about half of the table's starts fall inside
near = [r["success"] for r in rollouts if r["start_distance"] < NEAR_M]
far = [r["success"] for r in rollouts if r["start_distance"] >= NEAR_M]
near_far = {"near_m": NEAR_M, "near": {"episodes": len(near), "successes": sum(near)},
            "far": {"episodes": len(far), "successes": sum(far)}}

# Export for the browser, then refuse to call it done unless onnxruntime agrees with torch.
onnx_path = export_policy(policy, PushTEnv.OBS_DIM, PushTEnv.ACT_DIM, args.out / "bc_policy.onnx")
parity_delta = assert_parity(policy, onnx_path, PushTEnv.OBS_DIM, tol=1e-4)
print(f"onnx: {onnx_path}, max |torch - onnxruntime| = {parity_delta:.1e}")

metrics = {
    "epochs": args.epochs,
    "eval_episodes": args.eval_episodes,
    "final_train_loss": round(train_loss, 6),
    "final_val_loss": round(val_loss, 6),
    "mean_episode_return": round(mean_return, 6),
    "normalize": args.normalize,
    "parity_delta": float(f"{parity_delta:.2e}"),  # two significant digits; the gate is 1e-4
    "seed": args.seed,
    "smoke": args.smoke,
    "success_rate": round(successes / args.eval_episodes, 6),
    "hidden_dim": args.hidden_dim,
    "val_episodes": val_episodes.tolist(),
    "episodes": rollouts,  # per held-out start: where it began and how it ended
    "near_far": near_far,
    "successes": successes,
}
write_atomically(args.out / "metrics.json",
                 lambda tmp: tmp.write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n"))
print(f"metrics: {args.out / 'metrics.json'}")
if args.rerun:
    rr.disconnect()  # flush the recording before saying it is ready
    print(f"recording: {args.out / 'bc.rrd'} (view it: rerun {args.out / 'bc.rrd'})")
