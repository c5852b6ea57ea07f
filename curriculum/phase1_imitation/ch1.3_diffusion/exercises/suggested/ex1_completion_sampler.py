# Generated from chapters/phase1_imitation/ch1.3_diffusion.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.3_diffusion/exercises/suggested/ex1_completion_sampler.py`.
# %% diffusion.py#setup sha256:49faab9018
"""Chapter 1.3, diffusion policy: sample a chunk of actions instead of regressing one.

The policy is a denoiser: given the observation, a noisy chunk of K future pusher
velocities and a time t in [0, 1], it predicts the direction from noise to the demos'
chunk (flow matching, Lipman et al. 2023, "Flow Matching for Generative Modeling"). To
plan, it starts from Gaussian noise and takes --steps Euler steps along that direction;
the rollout runs --n_action_steps of each chunk, then plans again, as in chapter 1.2.
Diffusion Policy (Chi et al. 2023, "Diffusion Policy: Visuomotor Policy Learning via
Action Diffusion") did this with DDPM's objective; this program keeps its idea and its
receding horizon, with a simpler objective and a smaller network.

    python curriculum/phase1_imitation/ch1.3_diffusion/diffusion.py --seed 0
    python curriculum/phase1_imitation/ch1.3_diffusion/diffusion.py --smoke --no-rerun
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
from curriculum.common.chunks import chunk_targets, graded, receding_rollout
from curriculum.common.demos import load_demos
from curriculum.common.device import banner, detect_device, tune_cpu
from curriculum.common.envs.pusht import PushTBatch, PushTEnv
from curriculum.common.envs.pusht.gen_two_mode_demos import smoke_demos
from curriculum.common.export_denoiser import assert_step_parity, export_denoiser
from curriculum.common.flags import positive, seed
from curriculum.common.outputs import StagedOutput
from curriculum.common.recording import log_episodes, recorded_episodes
from curriculum.common.seeding import set_seed
from curriculum.common.training import fit

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--data", type=Path, default=Path("outputs/pusht-two-mode-demos"),
                    help="LeRobot v3.0 demos (gen_two_mode_demos.py; "
                         "--smoke makes its own)")
parser.add_argument("--out", type=Path, default=Path("outputs/ch1.3-diffusion"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--chunk_size", type=positive(int, most=64), default=8,
                    help="K, actions in each sampled chunk")
parser.add_argument("--n_action_steps", type=positive(int), default=None,
                    help="actions of each chunk run before the next plan (default K/2)")
parser.add_argument("--steps", type=positive(int, most=1000), default=10,
                    help="Euler steps from noise to a chunk, per plan")
parser.add_argument("--epochs", type=positive(int), default=600, help="data passes")
parser.add_argument("--batch_size", type=positive(int), default=256)
parser.add_argument("--lr", type=positive(float), default=1e-3, help="Adam's first lr")
parser.add_argument("--hidden_dim", type=positive(int, most=8192), default=512,
                    help="MLP width")
parser.add_argument("--seed", type=seed, default=0, help="for every random draw below")
parser.add_argument("--eval_episodes", default=evaluation.EVAL_STARTS,  # all 500
                    type=positive(int, most=evaluation.EVAL_STARTS),
                    help="how many of chapter 1.1's fixed held-out starts to roll out")
parser.add_argument("--also_steps", type=positive(int, most=1000), nargs="+",
                    default=[], metavar="S",
                    help="re-evaluate the network with S Euler steps (also.sS)")
parser.add_argument("--also_n_action_steps", type=positive(int), nargs="+", default=[],
                    metavar="N", help="re-evaluate it, N actions run a plan (also.nN)")
parser.add_argument("--device", choices=("cuda", "mps", "cpu"), default=detect_device(),
                    help="default: the fastest here; only cpu runs repeat bit for bit")
parser.add_argument("--smoke", action="store_true",
                    help="3 epochs, 5 eval episodes, cpu, 8 new two-mode demos: for CI")
parser.add_argument("--rerun", action=argparse.BooleanOptionalAction, default=True,
                    help="record the loss curves and rollouts to OUT/diffusion.rrd")
args = parser.parse_args()
K = args.chunk_size
if args.n_action_steps is None:
    args.n_action_steps = max(1, K // 2)
for flag in ("n_action_steps", "also_n_action_steps"):  # a chunk holds only K actions
    if max(np.atleast_1d(getattr(args, flag)), default=0) > K:
        parser.error(f"argument --{flag}: at most --chunk_size ({K}), "
                     f"got {getattr(args, flag)}")
if args.smoke:  # everything the byte-identical metrics.json depends on is pinned here
    args.epochs, args.eval_episodes, args.device = 3, 5, "cpu"
rng = set_seed(args.seed)  # the one Generator every draw below comes from
device = torch.device(args.device)
banner(f"ch1.3-diffusion seed {args.seed}", device=args.device)
out = StagedOutput(args.out, kind="diffusion-run", program="diffusion.py")


# %% diffusion.py#data sha256:74de1c3242
if args.smoke:  # hermetic: 8 two-mode demos from this run's seed, in its own folder
    args.data = smoke_demos(out.path, args.seed)
demos = load_demos(args.data)  # offline; a missing or damaged dataset: one line, exit
obs = np.concatenate([demos["observation.state"],
                      demos["observation.environment_state"]], axis=1)  # (frames, 10)
actions, episode_ids = demos["action"], demos["episode_index"]
episodes, lengths = np.unique(episode_ids, return_counts=True)
if len(episodes) < 2:
    sys.exit(f"error: {args.data} holds {len(episodes)} episode(s); the split needs 2")
try:  # chapter 1.2's targets: the next K actions, the tail past the end padded
    chunks, is_pad = chunk_targets(actions, episode_ids, K)
except ValueError as error:
    sys.exit(f"error: {args.data}: {error}")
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
# fit() hands the model one tensor per batch: the observation and its chunk side by side
rows = np.concatenate([obs, chunks.reshape(len(obs), -1)], axis=1)
split = {name: [torch.from_numpy(a[part]).to(device) for a in (rows, ~is_pad)]
         for name, part in (("train", ~in_val), ("val", in_val))}
print(f"data: {len(episodes)} episodes, {len(obs)} frames, chunks of {K}; "
      f"{len(episodes) - len(val_episodes)} train / {len(val_episodes)} val episodes")


# %% diffusion.py#model sha256:6904ae29d0
def time_features(t: torch.Tensor, dim: int = 32) -> torch.Tensor:
    """float32[B] times in [0, 1] -> float32[B, dim]: sines and cosines of t at dim/2
    frequencies from 1 to 1000 per unit time, the Transformer's position code."""
    frequencies = torch.exp(torch.linspace(0.0, np.log(1000.0), dim // 2,
                                           device=t.device))
    angles = t[:, None] * frequencies[None, :]
    return torch.cat([angles.sin(), angles.cos()], dim=1)


class Denoiser(nn.Module):
    """(raw obs float32[B, 10], chunk x float32[B, K, 2], time t float32[B]) in, the
    velocity dx/dt float32[B, K, 2] out; x lives in the actions' [-1, 1] scaling.

    Chapter 1.1's MLP, one layer deeper, reading the noisy chunk and the time as well.
    """

    def __init__(self, hidden_dim, chunk_size, obs_min, obs_range):
        super().__init__()
        self.chunk_size = chunk_size
        width = PushTEnv.OBS_DIM + chunk_size * PushTEnv.ACT_DIM + 32
        self.net = nn.Sequential(
            nn.Linear(width, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, hidden_dim), nn.ReLU(),
            nn.Linear(hidden_dim, chunk_size * PushTEnv.ACT_DIM),
        )
        self.register_buffer("obs_min", torch.as_tensor(obs_min))
        self.register_buffer("obs_range", torch.as_tensor(obs_range))

    def forward(self, obs, x, t):
        scaled_obs = (2.0 * (obs - self.obs_min) / self.obs_range - 1.0).clamp(-1, 1)
        inputs = torch.cat([scaled_obs, x.flatten(1), time_features(t)], dim=1)
        return self.net(inputs).reshape(-1, self.chunk_size, PushTEnv.ACT_DIM)


denoiser = Denoiser(args.hidden_dim, K, obs_min, obs_range).to(device)
act_low = torch.as_tensor(act_min, device=device)
act_scale = torch.as_tensor(act_range, device=device)


# %% diffusion.py#train sha256:ef9aebee85
class FlowMatching(nn.Module):
    """The training objective as a module, so chapter 1.1's loop can fit it: rows of
    [obs, flattened chunk] in, the denoiser's error on one noisy version of each out.

    x_t = (1 - t) noise + t chunk lies on the straight line from a noise draw to the
    chunk; along it dx/dt = chunk - noise, which the denoiser learns to predict from
    (obs, x_t, t) alone. Averaged over the draws, the best it can do is the mean
    direction over every chunk the demos pair with a similar observation: following
    that field from noise lands on one of those chunks, not on their average.
    """

    def __init__(self, denoiser, generator):
        super().__init__()
        self.denoiser, self.generator = denoiser, generator

    def forward(self, rows):
        obs = rows[:, :PushTEnv.OBS_DIM]
        chunk = rows[:, PushTEnv.OBS_DIM:].reshape(-1, K, PushTEnv.ACT_DIM)
        chunk = 2.0 * (chunk - act_low) / act_scale - 1.0  # actions in [-1, 1]
        noise = torch.randn(chunk.shape, generator=self.generator, device=rows.device)
        t = torch.rand(len(rows), generator=self.generator, device=rows.device)
        x_t = (1.0 - t[:, None, None]) * noise + t[:, None, None] * chunk
        return self.denoiser(obs, x_t, t) - (chunk - noise)


def flow_loss(error, valid):
    """Mean squared error per action entry over each chunk's real actions."""
    return (error.square() * valid[..., None]).sum() / (valid.sum() * PushTEnv.ACT_DIM)


if args.rerun:
    import rerun as rr

    rr.init("zero2robot_ch1_3_diffusion", spawn=False)
    rr.save(str(out.path / "diffusion.rrd"))
tune_cpu(args.device)  # as in 1.1: one thread, denormal floats flushed to zero
noise_draws = torch.Generator(device).manual_seed(int(rng.integers(2**62)))
fitted = fit(FlowMatching(denoiser, noise_draws), flow_loss, split["train"],
             split["val"], epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
             rng=rng, rr=rr if args.rerun else None)
denoiser.eval()


# %% ex1.py#sample sha256:556109eb68
def sample(obs, steps, generator):
    """Plans for raw obs float32[N, 10]: raw chunks float32[N, K, 2], one draw each.

    From noise at t = 0, `steps` Euler steps of size 1/steps along the denoiser's
    velocity reach t = 1; the chunk is clipped to the actions' range and unscaled.
    """
    with torch.no_grad():
        obs = torch.from_numpy(obs).to(device)
        x = torch.randn((len(obs), K, PushTEnv.ACT_DIM), generator=generator,
                        device=device)
        # ---- YOUR CODE: `steps` Euler steps taking x from t = 0 to t = 1 ----------
        # denoiser(obs, x, t) is dx/dt at time t; t is float32[N], one time per plan
        raise NotImplementedError("ex1: write the Euler steps; see the exercise card")
        return ((x.clamp(-1.0, 1.0) + 1.0) / 2.0 * act_scale + act_low).cpu().numpy()


# %% diffusion.py#eval sha256:aeeff6a4bf
def evaluate(steps, n_action_steps):
    """The policy on chapter 1.1's held-out starts, `steps` Euler steps a plan and
    n_action_steps actions run from each: its metrics and the rollout's trace. The noise
    comes from its own Generator, seeded by one draw of --seed's: rerun, the same starts
    see the same plans. The plans' seconds go to `timing`, not to the metrics."""
    draws = torch.Generator(device).manual_seed(int(rng.integers(2**62)))
    spent = []

    def plan(obs):  # one plan for every episode at once, timed
        started = time.perf_counter()
        chunks = sample(obs, steps, draws)
        spent.append(time.perf_counter() - started)
        return chunks

    episodes, trace, plans = receding_rollout(plan, PushTBatch(), seeds, n_action_steps)
    result = graded(episodes) | {"denoising_steps": steps, "episodes": episodes,
                                 "n_action_steps": n_action_steps}
    one = [timed_plan(steps) for _ in range(50)]  # one observation: what a robot waits
    key = f"s{steps}.n{n_action_steps}"
    timing[key] = {"batch": len(seeds),
                   "batch_plan_ms": round(1e3 * float(np.median(spent)), 3),
                   "one_plan_ms": round(1e3 * float(np.median(one)), 3)}
    print(f"eval {key}: {result['successes']}/{len(seeds)} solved, gym-pusht "
          f"{result['gym_pusht_successes']} (score {result['gym_pusht_score']:.3f}), "
          f"stall share {result['mean_stall_share']:.3f}; {plans} plans, one "
          f"observation's takes {timing[key]['one_plan_ms']} ms")
    return result, trace


def timed_plan(steps):
    """Seconds for one plan of one observation, with noise that touches no run draw."""
    started = time.perf_counter()
    sample(obs[:1].astype(np.float32), steps, torch.Generator(device).manual_seed(0))
    return time.perf_counter() - started


seeds = evaluation.held_out_seeds(args.eval_episodes)  # the same, whatever the --seed
timing = {}  # plan times, machine-dependent: timing.json, beside the metrics
try:
    headline, trace = evaluate(args.steps, args.n_action_steps)
    also = {f"s{steps}": evaluate(steps, args.n_action_steps)[0]
            for steps in args.also_steps}
    also |= {f"n{n}": evaluate(args.steps, n)[0] for n in args.also_n_action_steps}
except ValueError as error:  # a NaN action names its start; nothing is saved
    sys.exit(f"error: {error}; nothing saved")
recorded = recorded_episodes(headline["episodes"])  # first 10, then up to 10 failures
if args.rerun:
    log_episodes(rr, headline["episodes"], trace, recorded)


# %% diffusion.py#export sha256:8f997cf929
# What ships is one denoising step, checked against torch before anything is called
# done; the ONNX file's metadata says how many steps, and how to unscale the chunk.
torch.save(denoiser.state_dict(), out.path / "denoiser.pt")
onnx_path = export_denoiser(denoiser, K, out.path / "denoiser.onnx", steps=args.steps,
                            n_action_steps=args.n_action_steps, act_min=act_min,
                            act_range=act_range)
parity_delta = assert_step_parity(denoiser, onnx_path, K, tol=1e-4)
print(f"onnx: max |torch - onnxruntime| = {parity_delta:.1e}")

flags = ("chunk_size", "n_action_steps", "epochs", "eval_episodes", "hidden_dim",
         "seed", "smoke")
metrics = {name: getattr(args, name) for name in flags} | headline | {
    "final_train_loss": round(fitted["train_loss"], 6),
    "final_val_loss": round(fitted["val_loss"], 6),
    "loss_curve": fitted["loss_curve"],  # per epoch: mean train step loss, val loss
    "parity_delta": float(f"{parity_delta:.2e}"),  # two significant digits; gate 1e-4
    "val_episodes": val_episodes.tolist(), "recorded_episodes": recorded,
    "demos": {"episodes": len(episodes), "frames": len(obs)},
} | ({"also": also} if also else {})  # the same network, sampled or run other ways
metrics_text = json.dumps(metrics, indent=2, sort_keys=True) + "\n"
(out.path / "metrics.json").write_text(metrics_text, encoding="utf-8")
(out.path / "timing.json").write_text(json.dumps(timing, indent=2, sort_keys=True)
                                      + "\n", encoding="utf-8")
if args.rerun:
    rr.disconnect()  # flush the recording before the folder moves into place
out.commit()  # the swap: --out now holds this run, all of it
print(f"outputs: {args.out}/ (metrics.json, denoiser.onnx, denoiser.pt)")
