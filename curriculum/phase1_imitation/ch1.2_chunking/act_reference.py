"""Reference run for chapter 1.2: LeRobot's own ACT on our demos, graded on our starts.

Not tangled from the chapter (like curriculum/common/envs/pusht/evaluate_expert.py): it
trains with LeRobot's own training entry, ``lerobot-train --policy.type=act``, offline,
then loads the saved policy with its processors as ``lerobot-eval`` does and rolls it out
on the fixed held-out starts with ``chunks.receding_rollout``, the rollout that grades
every chunk policy of the book: each plan is LeRobot's preprocessor, ACT's
``predict_action_chunk`` and its postprocessor, and its first n_action_steps actions run
(what ACT's action queue does). curriculum/common/lerobot_reference.py holds the train,
load and plan steps. metrics.json has the book's per-episode schema and chunks.graded's
summary (gym-pusht's figures included), so every comparison is paired start by start.

Every input is normalized, the scene too: LeRobot's ACT leaves ENV features
(observation.environment_state, 8 of our 10 inputs) raw by default, so
``normalization_mapping`` adds ENV as MEAN_STD (NORMALIZATION). The target pose is
constant in our demos (std 0): the env's target equals the stats' mean bit for bit, so
those inputs are exactly 0; the planner refuses a normalized input that is not finite or
is above 1e3.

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
import sys
import time
from pathlib import Path

import numpy as np
import torch

from curriculum.common import lerobot_reference
from curriculum.common.chunks import graded, receding_rollout
from curriculum.common.demos import load_demos  # sets HF_HUB_OFFLINE
from curriculum.common.device import banner, detect_device
from curriculum.common.envs.pusht import PushTBatch, gen_demos
from curriculum.common.evaluation import EVAL_STARTS, held_out_seeds
from curriculum.common.flags import positive
from curriculum.common.outputs import StagedOutput

NORMALIZATION = ('{"VISUAL": "MEAN_STD", "STATE": "MEAN_STD", "ENV": "MEAN_STD", '
                 '"ACTION": "MEAN_STD"}')  # LeRobot's ACT default plus ENV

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
train_seconds, logged_loss, policy_dir = lerobot_reference.train(
    ["--policy.type=act", f"--policy.normalization_mapping={NORMALIZATION}",
     f"--policy.dim_model={args.dim_model}", f"--policy.dim_feedforward={args.dim_feedforward}",
     f"--policy.chunk_size={args.chunk_size}", f"--policy.n_action_steps={args.n_action_steps}",
     f"--policy.use_vae={str(args.vae).lower()}", f"--policy.optimizer_lr={args.lr}"],
    data=args.data, out=out.path, steps=args.steps, batch_size=args.batch_size,
    seed=args.seed, device=args.device, num_workers=args.num_workers)


# ---- evaluate: LeRobot's processors around predict_action_chunk, the book's rollout -------
policy, preprocessor, postprocessor, parameters = lerobot_reference.load(policy_dir,
                                                                          args.device)
plan = lerobot_reference.planner(policy, preprocessor, postprocessor)
eval_started = time.perf_counter()
try:  # ACT's queue: a chunk, its first n_action_steps run, then the next; so is ours
    episodes, _, plans = receding_rollout(plan, PushTBatch(),
                                          held_out_seeds(args.eval_episodes),
                                          args.n_action_steps)
except ValueError as error:  # a NaN action or input names its start; nothing is saved
    sys.exit(f"error: {error}; nothing saved")
headline = graded(episodes)
print(f"eval: {headline['successes']}/{args.eval_episodes} held-out starts solved in "
      f"{time.perf_counter() - eval_started:.1f} s ({plans} plans; gym-pusht "
      f"{headline['gym_pusht_successes']} at 95 %, score {headline['gym_pusht_score']:.3f}),"
      f" mean stall share {headline['mean_stall_share']:.3f}; largest normalized input "
      f"{plan.largest:.3f}")

import lerobot  # noqa: E402

flags = ("steps", "batch_size", "lr", "dim_model", "dim_feedforward", "chunk_size",
         "n_action_steps", "vae", "seed", "eval_episodes", "smoke")
metrics = {name: getattr(args, name) for name in flags} | {
    "policy": "lerobot act", "lerobot_version": lerobot.__version__,
    "normalization_mapping": json.loads(NORMALIZATION), "parameters": parameters,
    "logged_loss": logged_loss,
    "samples_seen": args.steps * args.batch_size, "episodes": episodes,
} | headline
(out.path / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n",
                                       encoding="utf-8")
out.commit()
print(f"outputs: {args.out}/ (metrics.json, policy/: LeRobot's pretrained_model)")
