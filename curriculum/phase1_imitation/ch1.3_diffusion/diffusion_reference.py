"""Reference run for chapter 1.3: LeRobot's own DiffusionPolicy on our demos, graded on
our starts by the rollout that grades every chapter 1.3 arm.

Not tangled from the chapter (like chapter 1.2's act_reference.py): it trains with
``lerobot-train --policy.type=diffusion`` as a subprocess offline (local dataset root,
no Hub, no wandb), then loads the saved policy and its pre- and post-processors as
``lerobot-eval`` does. The rollout is chunks.receding_rollout itself, as for
diffusion.py and regression.py: ``plan(obs)`` is LeRobot's preprocessor ->
``policy.predict_action_chunk`` (n_obs_steps = 1, queues empty, so the batch is used
as given) -> postprocessor, the first n_action_steps of each chunk run open loop, then
it plans again. metrics.json has the other arms' episodes and chunks.graded's summary.

Every input is normalized, the scene too: LeRobot's diffusion leaves ENV features
(observation.environment_state) unnormalized by default, so ``normalization_mapping``
adds ENV as MIN_MAX (see NORMALIZATION). The target pose is constant in our demos (min
= max): LeRobot's MIN_MAX then divides by eps = 1e-8 instead of 0, and since the env's
target equals the stats bit for bit, those four inputs are exactly -1, never NaN or
inf; the script refuses a normalized observation that is not finite or is above 1e3.

The defaults are a reduced LeRobot diffusion (4.1 M parameters): U-Net widths (128,
256) instead of (512, 1024, 2048), horizon 8 (a multiple of 2**len(down_dims); the
shortest demo has 9 steps), 4 actions run per plan (diffusion.py's K = 8, K/2), DDIM
with 10 inference steps of LeRobot's 100 training timesteps, LeRobot's loss (padding
not masked), its drop_n_last_frames rule (horizon - n_action_steps - n_obs_steps + 1)
and its lr schedule (cosine, 500 warm-up steps), 3000 steps of batch 64 (192 k samples,
6.5 passes over the two-mode demos' 29.7 k frames). CPU time on one thread, measured
with two other trainings on both cores: 0.39 s a step (0.25 s loading LeRobot's batch,
0.13 s the update), 2.0 s a plan for 500 episodes, 0.11 s an env step of 500; so about
20 min of training, 2 min of evaluation (50 plans, 200 steps) and under a minute of
start-up on a quiet 2-core machine. Wall time under that load was 13x the CPU time (a
niced process got a twelfth of a core), so no wall time taken then predicts a quiet
one. It is LeRobot's diffusion at this budget, not its ceiling (LeRobot's PushT recipe
trains 200 k steps); a GPU reruns it by flags alone (``--steps 50000 --num_workers
8``).

    python curriculum/phase1_imitation/ch1.3_diffusion/diffusion_reference.py --seed 0
    python curriculum/phase1_imitation/ch1.3_diffusion/diffusion_reference.py --smoke
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np
import torch

from curriculum.common.chunks import graded, receding_rollout
from curriculum.common.demos import REPO_ID, load_demos  # sets HF_HUB_OFFLINE
from curriculum.common.device import banner, detect_device
from curriculum.common.envs.pusht import PushTBatch, PushTEnv, gen_demos
from curriculum.common.evaluation import EVAL_STARTS, held_out_seeds
from curriculum.common.flags import positive
from curriculum.common.outputs import StagedOutput

NORMALIZATION = ('{"VISUAL": "MEAN_STD", "STATE": "MIN_MAX", "ENV": "MIN_MAX", '
                 '"ACTION": "MIN_MAX"}')  # LeRobot's default plus ENV

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--data", type=Path, default=Path("outputs/pusht-two-mode-demos"),
                    help="LeRobot v3.0 demos (--smoke makes its own)")
parser.add_argument("--out", type=Path, default=Path("outputs/ch1.3-lerobot-diffusion"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--steps", type=positive(int), default=3000,
                    help="lerobot-train optimizer steps (0.39 s CPU each, batch 64)")
parser.add_argument("--batch_size", type=positive(int), default=64)
parser.add_argument("--lr", type=positive(float), default=1e-4,
                    help="AdamW's lr: LeRobot's default")
parser.add_argument("--down_dims", type=positive(int, most=4096), nargs="+",
                    default=[128, 256], help="U-Net widths (LeRobot's 512 1024 2048)")
parser.add_argument("--horizon", type=positive(int, most=256), default=8,
                    help="actions per chunk: diffusion.py's K")
parser.add_argument("--n_action_steps", type=positive(int), default=None,
                    help="actions of each chunk run before it plans again (default "
                         "K/2)")
parser.add_argument("--num_inference_steps", type=positive(int, most=100), default=10,
                    help="DDIM denoising steps a plan (of 100 training timesteps)")
parser.add_argument("--num_workers", type=int, default=0,
                    help="lerobot-train's data loader processes (a GPU machine "
                         "wants several)")
parser.add_argument("--seed", type=int, default=0,
                    help="lerobot-train's, and the rollout's noise")
parser.add_argument("--eval_episodes", type=positive(int), default=EVAL_STARTS,
                    help=f"held-out starts to roll out (at most {EVAL_STARTS})")
parser.add_argument("--device", choices=("cuda", "mps", "cpu"), default=detect_device(),
                    help="default: the fastest here; only cpu runs repeat bit for bit")
parser.add_argument("--smoke", action="store_true",
                    help="4 steps, 5 eval episodes, cpu, 6 new demos: for CI")
args = parser.parse_args()
if args.n_action_steps is None:
    args.n_action_steps = max(1, args.horizon // 2)
if args.n_action_steps > args.horizon:  # n_obs_steps = 1: all horizon actions usable
    parser.error(f"argument --n_action_steps: at most --horizon ({args.horizon}), the "
                 f"actions a chunk holds; got {args.n_action_steps}")
if args.horizon % 2 ** len(args.down_dims):
    parser.error(f"argument --horizon: must be a multiple of 2**len(--down_dims) = "
                 f"{2 ** len(args.down_dims)} (the U-Net halves it per width), got "
                 f"{args.horizon}")
if args.eval_episodes > EVAL_STARTS:
    parser.error(f"argument --eval_episodes: at most {EVAL_STARTS}, the fixed held-out "
                 f"starts every run is graded on; got {args.eval_episodes}")
if not 0 <= args.seed < 2**32:  # lerobot seeds numpy's legacy state, 32 bits
    parser.error(f"argument --seed: must be in [0, 2**32), got {args.seed}")
if args.num_workers < 0:
    parser.error(f"argument --num_workers: must be >= 0, got {args.num_workers}")
if args.smoke:  # everything the byte-identical metrics.json depends on is pinned here
    args.steps, args.batch_size, args.eval_episodes, args.device = 4, 8, 5, "cpu"
    args.num_workers = 0
if args.device == "cpu":
    torch.set_num_threads(1)  # as in chapter 1.1: more were slower on 2 shared cores
banner(f"ch1.3-lerobot-diffusion seed {args.seed}", device=args.device)
out = StagedOutput(args.out, kind="diffusion-reference-run",
                   program="diffusion_reference.py")

if args.smoke:
    args.data = gen_demos.smoke_demos(out.path, args.seed)
demos = load_demos(args.data)  # one line for a missing, damaged or non-PushT dataset
shortest = int(np.unique(demos["episode_index"], return_counts=True)[1].min())
if args.horizon > shortest:  # lerobot pads such chunks by repeating the last action
    print(f"note: --horizon {args.horizon} is longer than the shortest demo "
          f"({shortest} steps); LeRobot pads those chunks with its last action")
del demos


# ---- train: lerobot-train, offline, into the staging folder --------------------------
train_dir = out.path / "train"
command = [
    sys.executable, "-m", "lerobot.scripts.lerobot_train",  # lerobot-train, this Python
    f"--dataset.repo_id={REPO_ID}", f"--dataset.root={args.data.absolute()}",
    "--dataset.video_backend=pyav",  # torchcodec wants a system FFmpeg we do not need
    "--policy.type=diffusion", f"--policy.device={args.device}",
    "--policy.push_to_hub=false", f"--policy.normalization_mapping={NORMALIZATION}",
    "--policy.n_obs_steps=1", f"--policy.horizon={args.horizon}",
    f"--policy.n_action_steps={args.n_action_steps}",
    f"--policy.drop_n_last_frames={args.horizon - args.n_action_steps}",
    f"--policy.down_dims=[{','.join(map(str, args.down_dims))}]",
    "--policy.noise_scheduler_type=DDIM",
    f"--policy.num_inference_steps={args.num_inference_steps}",
    f"--policy.optimizer_lr={args.lr}",
    "--wandb.enable=false", f"--num_workers={args.num_workers}", f"--seed={args.seed}",
    f"--steps={args.steps}", f"--batch_size={args.batch_size}",
    f"--log_freq={max(1, args.steps // 50)}", f"--save_freq={args.steps}",
    f"--output_dir={train_dir}",
]
env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1",
       "WANDB_MODE": "disabled"}
if args.device == "cpu":
    env["OMP_NUM_THREADS"] = "1"  # lerobot-train leaves torch's thread count to OpenMP
LOG_LINE = re.compile(r"step:\S+ .*\bloss:(\S+)")
print("train: " + " ".join(["lerobot-train", *command[3:]]), flush=True)
train_started, logged_loss, tail = time.perf_counter(), [], deque(maxlen=30)
trainer = subprocess.Popen(command, env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True, bufsize=1)
try:
    for line in trainer.stdout:  # tqdm's \r updates arrive as lines: keep only the logs
        tail.append(line.rstrip())
        found = LOG_LINE.search(line)
        if found:
            print("  " + line[found.start():].rstrip(), flush=True)
            logged_loss.append(float(found[1]))
            if not math.isfinite(logged_loss[-1]):  # diverged: the rest is noise
                trainer.terminate()
                step = len(logged_loss) * max(1, args.steps // 50)
                sys.exit(f"error: lerobot-train's loss became {found[1]} by step "
                         f"{step} (try a smaller --lr); nothing saved")
    trainer.wait()
finally:
    if trainer.poll() is None:  # we were interrupted: the trainer goes with us
        trainer.terminate()
        trainer.wait()
train_seconds = time.perf_counter() - train_started
saved = train_dir / "checkpoints" / "last" / "pretrained_model"
if trainer.returncode != 0 or not (saved / "model.safetensors").is_file():
    print("\n".join(tail), file=sys.stderr)
    sys.exit(f"error: lerobot-train failed (exit {trainer.returncode}; its last lines "
             "are above); nothing saved")
print(f"train: {args.steps} steps in {train_seconds:.1f} s, lerobot-train's start-up "
      f"included ({train_seconds / args.steps:.2f} s/step overall)", flush=True)
policy_dir = out.path / "policy"
shutil.move(saved, policy_dir)  # the policy and its processors, not the optimizer
shutil.rmtree(train_dir)


# ---- evaluate: LeRobot's processors around predict_action_chunk, our rollout ---------
from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.envs.utils import preprocess_observation  # noqa: E402
from lerobot.policies.factory import (  # noqa: E402
    get_policy_class,
    make_pre_post_processors,
)

config = PreTrainedConfig.from_pretrained(policy_dir)
config.device = args.device
policy = get_policy_class(config.type).from_pretrained(policy_dir, config=config)
policy.eval()
policy.reset()  # empty queues: predict_action_chunk takes the batch as given
parameters = sum(p.numel() for p in policy.parameters())
if not all(torch.isfinite(p).all() for p in policy.parameters()):
    sys.exit("error: the trained policy holds NaN or infinite weights (try a smaller "
             "--lr); nothing saved")
preprocessor, postprocessor = make_pre_post_processors(
    policy.config, pretrained_path=policy_dir,
    preprocessor_overrides={"device_processor": {"device": args.device}})
largest = 0.0  # the largest normalized input seen


def plan(obs):
    """Raw obs float32[N, 10] -> raw chunks float32[N, n_action_steps, 2]."""
    global largest
    state, scene = PushTEnv.split_obs(obs)  # what lerobot-eval gets from a gym PushT
    batch = preprocess_observation({"agent_pos": np.ascontiguousarray(state),
                                    "environment_state": np.ascontiguousarray(scene)})
    batch["task"] = [""] * len(obs)
    batch = preprocessor(batch)
    inputs = {key: batch[key][:, None] for key in  # (N, n_obs_steps = 1, dim)
              ("observation.state", "observation.environment_state")}
    seen = max(float(v.abs().max()) for v in inputs.values())  # NaN propagates
    if not seen <= 1e3:
        raise ValueError(f"a normalized observation reached {seen}")
    largest = max(largest, seen)
    with torch.inference_mode():
        chunk = postprocessor(policy.predict_action_chunk(inputs))
    return chunk.to("cpu").numpy()


eval_started = time.perf_counter()
torch.manual_seed(args.seed)  # the denoiser's noise: torch's global generator
try:
    episodes, _, plans = receding_rollout(plan, PushTBatch(),
                                          held_out_seeds(args.eval_episodes),
                                          args.n_action_steps)
except ValueError as error:  # a NaN action names its start; nothing is saved
    sys.exit(f"error: {error}; nothing saved")
headline = graded(episodes)
print(f"eval: {headline['successes']}/{args.eval_episodes} held-out starts solved in "
      f"{time.perf_counter() - eval_started:.1f} s ({plans} plans; gym-pusht "
      f"{headline['gym_pusht_successes']} at 95 %, score "
      f"{headline['gym_pusht_score']:.3f}), sides {headline['sides']}; largest "
      f"normalized input {largest:.3f}")

import lerobot  # noqa: E402

flags = ("steps", "batch_size", "lr", "down_dims", "horizon", "n_action_steps",
         "num_inference_steps", "num_workers", "seed", "eval_episodes", "device",
         "smoke")
metrics = {name: getattr(args, name) for name in flags} | {
    "policy": "lerobot diffusion", "lerobot_version": lerobot.__version__,
    "data": "smoke" if args.smoke else args.data.name,
    "chunk_size": args.horizon, "denoising_steps": args.num_inference_steps,
    "noise_scheduler_type": "DDIM", "normalization_mapping": json.loads(NORMALIZATION),
    "parameters": parameters, "logged_loss": logged_loss,
    "samples_seen": args.steps * args.batch_size, "episodes": episodes,
} | headline
(out.path / "metrics.json").write_text(
    json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8")
out.commit()
print(f"outputs: {args.out}/ (metrics.json, policy/: LeRobot's pretrained_model)")
