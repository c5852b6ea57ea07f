"""Reference run for chapter 1.2: LeRobot's own ACT on our demos, graded on our starts.

Not tangled from the chapter (like curriculum/common/envs/pusht/evaluate_expert.py): it
trains with LeRobot's own training entry, ``lerobot-train --policy.type=act``, run as a
subprocess offline (local dataset root, no Hub, no wandb; HF_HOME as set), then loads the
saved policy the way ``lerobot-eval`` does and rolls it out on the fixed held-out starts
(``held_out_seeds``) with ``PushTBatch``, every episode at once:
``preprocess_observation`` -> LeRobot's preprocessor -> ``policy.select_action`` ->
postprocessor, ``policy.reset()`` once (ACT's action queue is batched, and every episode
starts at step 0). metrics.json has chunking.py's per-episode schema, so every comparison
with chapters 1.1 and 1.2 is paired start by start.

The defaults are a small ACT (width 256, feed-forward 1024: 7.4 M parameters, CVAE on, as
LeRobot's ACT) with chunking.py's chunk (K = 8, 4 run per chunk, so every chunk fits inside
the shortest demo, 9 steps), 1600 steps of batch 64: about 0.8 s a step on one torch thread
of two shared cores, so 20 to 27 minutes of training. It is LeRobot's ACT at this budget,
not ACT's ceiling; a GPU reruns it with more steps by flags alone (``--steps 20000
--num_workers 8``).

    python curriculum/phase1_imitation/ch1.2_chunking/act_reference.py --seed 0
    python curriculum/phase1_imitation/ch1.2_chunking/act_reference.py --smoke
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

from curriculum.common.demos import REPO_ID, load_demos  # sets HF_HUB_OFFLINE
from curriculum.common.device import banner, detect_device
from curriculum.common.envs.pusht import PushTBatch, PushTEnv, gen_demos
from curriculum.common.evaluation import (
    EVAL_STARTS,
    episode_records,
    held_out_seeds,
    summary,
)
from curriculum.common.flags import positive
from curriculum.common.outputs import StagedOutput

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"),
                    help="LeRobot v3.0 demos from `make demos` (--smoke makes its own)")
parser.add_argument("--out", type=Path, default=Path("outputs/ch1.2-act"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--steps", type=positive(int), default=1600,
                    help="lerobot-train optimizer steps (0.8 s each on 1 loaded CPU thread)")
parser.add_argument("--batch_size", type=positive(int), default=64)
parser.add_argument("--lr", type=positive(float), default=1e-4,
                    help="AdamW's lr (LeRobot's 1e-5 default is for a pretrained backbone)")
parser.add_argument("--dim_model", type=positive(int, most=4096), default=256,
                    help="transformer width (LeRobot's default 512: 40 M parameters)")
parser.add_argument("--dim_feedforward", type=positive(int, most=16384), default=1024,
                    help="transformer feed-forward width (LeRobot's default 3200)")
parser.add_argument("--chunk_size", type=positive(int, most=200), default=8,
                    help="actions per chunk: chunking.py's K (LeRobot's 100 outlasts a "
                         "median demo, 56 steps)")
parser.add_argument("--n_action_steps", type=positive(int), default=None,
                    help="actions of each chunk run before ACT predicts again (default "
                         "K/2, as chunking.py)")
parser.add_argument("--vae", action=argparse.BooleanOptionalAction, default=True,
                    help="ACT's CVAE latent (LeRobot's default); --no-vae trains faster")
parser.add_argument("--num_workers", type=int, default=0,
                    help="lerobot-train's data loader processes (0: in the trainer; a GPU "
                         "machine with spare cores wants several)")
parser.add_argument("--seed", type=int, default=0, help="lerobot-train's --seed")
parser.add_argument("--eval_episodes", type=positive(int), default=EVAL_STARTS,
                    help=f"held-out starts to roll out (at most {EVAL_STARTS})")
parser.add_argument("--device", choices=("cuda", "mps", "cpu"), default=detect_device(),
                    help="default: the fastest here; only cpu runs repeat bit for bit")
parser.add_argument("--smoke", action="store_true",
                    help="4 steps, 5 eval episodes, cpu, 6 new demos: for CI")
args = parser.parse_args()
if args.n_action_steps is None:
    args.n_action_steps = max(1, args.chunk_size // 2)
if args.n_action_steps > args.chunk_size:
    parser.error(f"argument --n_action_steps: at most --chunk_size ({args.chunk_size}), the "
                 f"actions a chunk holds; got {args.n_action_steps}")
if args.eval_episodes > EVAL_STARTS:
    parser.error(f"argument --eval_episodes: at most {EVAL_STARTS}, the fixed held-out "
                 f"starts every run is graded on; got {args.eval_episodes}")
if not 0 <= args.seed < 2**32:  # lerobot seeds numpy's legacy state, 32 bits
    parser.error(f"argument --seed: must be in [0, 2**32), got {args.seed}")
if args.num_workers < 0:
    parser.error(f"argument --num_workers: must be >= 0, got {args.num_workers}")
if args.dim_model % 8:
    parser.error(f"argument --dim_model: must be a multiple of 8 (ACT's 8 attention heads),"
                 f" got {args.dim_model}")
if args.smoke:  # everything the byte-identical metrics.json depends on is pinned here
    args.steps, args.batch_size, args.eval_episodes, args.device = 4, 8, 5, "cpu"
    args.num_workers = 0
if args.device == "cpu":
    torch.set_num_threads(1)  # as in chapter 1.1: more threads were slower on 2 shared cores
banner(f"ch1.2-act seed {args.seed}", device=args.device)
out = StagedOutput(args.out, kind="act-reference-run", program="act_reference.py")

if args.smoke:
    args.data = gen_demos.smoke_demos(out.path, args.seed)
demos = load_demos(args.data)  # one line for a missing, damaged or non-PushT dataset
lengths = np.unique(demos["episode_index"], return_counts=True)[1]
if args.chunk_size > lengths.min():  # lerobot pads such chunks and masks them (action_is_pad)
    print(f"note: --chunk_size {args.chunk_size} is longer than the shortest demo "
          f"({lengths.min()} steps); LeRobot pads those chunks and masks the padding")
del demos


# ---- train: lerobot-train, offline, into the staging folder ------------------------------
train_dir = out.path / "train"
command = [
    sys.executable, "-m", "lerobot.scripts.lerobot_train",  # = lerobot-train, this Python's
    f"--dataset.repo_id={REPO_ID}", f"--dataset.root={args.data.absolute()}",
    "--dataset.video_backend=pyav",  # torchcodec wants a system FFmpeg we do not need
    "--policy.type=act", f"--policy.device={args.device}", "--policy.push_to_hub=false",
    f"--policy.dim_model={args.dim_model}", f"--policy.dim_feedforward={args.dim_feedforward}",
    f"--policy.chunk_size={args.chunk_size}", f"--policy.n_action_steps={args.n_action_steps}",
    f"--policy.use_vae={str(args.vae).lower()}", f"--policy.optimizer_lr={args.lr}",
    "--wandb.enable=false", f"--num_workers={args.num_workers}", f"--seed={args.seed}",
    f"--steps={args.steps}", f"--batch_size={args.batch_size}",
    f"--log_freq={max(1, args.steps // 50)}", f"--save_freq={args.steps}",
    f"--output_dir={train_dir}",
]
env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1", "WANDB_MODE": "disabled"}
if args.device == "cpu":
    env["OMP_NUM_THREADS"] = "1"  # lerobot-train leaves torch's thread count to OpenMP
LOG_LINE = re.compile(r"step:\S+ .*\bloss:(\S+)")
print("train: " + " ".join(["lerobot-train", *command[3:]]), flush=True)
train_started, logged_loss, tail = time.perf_counter(), [], deque(maxlen=30)
trainer = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, bufsize=1)
try:
    for line in trainer.stdout:  # tqdm's \r updates arrive as lines too: keep only the logs
        tail.append(line.rstrip())
        found = LOG_LINE.search(line)
        if found:
            print("  " + line[found.start():].rstrip(), flush=True)
            logged_loss.append(float(found[1]))
            if not math.isfinite(logged_loss[-1]):  # diverged: every later number is noise
                trainer.terminate()
                sys.exit(f"error: lerobot-train's loss became {found[1]} by step "
                         f"{len(logged_loss) * max(1, args.steps // 50)} (try a smaller --lr);"
                         " nothing saved")
    trainer.wait()
finally:
    if trainer.poll() is None:  # we were interrupted: the trainer goes with us
        trainer.terminate()
        trainer.wait()
train_seconds = time.perf_counter() - train_started
saved = train_dir / "checkpoints" / "last" / "pretrained_model"
if trainer.returncode != 0 or not (saved / "model.safetensors").is_file():
    print("\n".join(tail), file=sys.stderr)
    sys.exit(f"error: lerobot-train failed (exit {trainer.returncode}; its last lines are "
             "above); nothing saved")
print(f"train: {args.steps} steps in {train_seconds:.1f} s, lerobot-train's start-up "
      f"included ({train_seconds / args.steps:.2f} s/step overall)", flush=True)
policy_dir = out.path / "policy"
shutil.move(saved, policy_dir)  # the policy and its processors; the optimizer state goes
shutil.rmtree(train_dir)


# ---- evaluate: lerobot-eval's wiring on PushTBatch -----------------------------------------
from lerobot.configs.policies import PreTrainedConfig  # noqa: E402
from lerobot.envs.utils import preprocess_observation  # noqa: E402
from lerobot.policies.factory import get_policy_class, make_pre_post_processors  # noqa: E402

config = PreTrainedConfig.from_pretrained(policy_dir)
config.device = args.device
policy = get_policy_class(config.type).from_pretrained(policy_dir, config=config)
policy.eval()
parameters = sum(p.numel() for p in policy.parameters())
if not all(torch.isfinite(p).all() for p in policy.parameters()):
    sys.exit("error: the trained ACT holds NaN or infinite weights (try a smaller --lr); "
             "nothing saved")
preprocessor, postprocessor = make_pre_post_processors(
    policy.config, pretrained_path=policy_dir,
    preprocessor_overrides={"device_processor": {"device": args.device}})


def rollout(envs, seeds):
    """One episode per start seed, all at once; chunking.py's per-episode schema."""
    obs = envs.reset(seeds)
    start_distance = PushTEnv.block_target_distance(obs)
    returns, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    pusher_xy = [obs[:, :2]]
    policy.reset()
    while not done.all():
        state, scene = PushTEnv.split_obs(obs)  # what lerobot-eval gets from a gym PushT
        batch = preprocess_observation({"agent_pos": np.ascontiguousarray(state),
                                        "environment_state": np.ascontiguousarray(scene)})
        batch["task"] = [""] * len(seeds)
        with torch.inference_mode():
            action = postprocessor(policy.select_action(preprocessor(batch)))
        obs, reward, done, info = envs.step(action.to("cpu").numpy())
        returns += reward
        pusher_xy.append(obs[:, :2])
    return episode_records(seeds, start_distance, np.stack(pusher_xy), returns, info,
                           envs.steps)


eval_started = time.perf_counter()
try:
    rollouts = rollout(PushTBatch(), held_out_seeds(args.eval_episodes))
except ValueError as error:  # a NaN action names its start; nothing is saved
    sys.exit(f"error: {error}; nothing saved")
headline = summary(rollouts)
print(f"eval: {headline['successes']}/{args.eval_episodes} held-out starts solved in "
      f"{time.perf_counter() - eval_started:.1f} s, mean stall share "
      f"{headline['mean_stall_share']:.3f}, mean final coverage "
      f"{headline['mean_final_coverage']:.3f}")

import lerobot  # noqa: E402

flags = ("steps", "batch_size", "lr", "dim_model", "dim_feedforward", "chunk_size",
         "n_action_steps", "vae", "seed", "eval_episodes", "smoke")
metrics = {name: getattr(args, name) for name in flags} | {
    "policy": "lerobot act", "lerobot_version": lerobot.__version__,
    "parameters": parameters, "logged_loss": logged_loss,
    "episodes": rollouts,
} | headline
(out.path / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n",
                                       encoding="utf-8")
out.commit()
print(f"outputs: {args.out}/ (metrics.json, policy/: LeRobot's pretrained_model)")
