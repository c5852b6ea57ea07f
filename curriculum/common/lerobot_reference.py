"""LeRobot's own policies as reference runs: trained by LeRobot's own entry point,
graded by the book's rollout.

Chapter 1.2's ACT (act_reference.py) and chapter 1.3's DiffusionPolicy
(diffusion_reference.py) are both "LeRobot's policy at this machine's budget, on our
demos and starts". Each run does the same three things, kept here once. (ACT uses it;
diffusion_reference.py still carries its own copy of the same steps, since moving it
here makes its committed run stale: it moves with that run's next regeneration, with
``planner(..., obs_axis=True)``.)

- `train`: ``lerobot-train`` as a subprocess of this Python, offline (a local dataset
  root, no Hub, no wandb), its logged losses echoed and collected, a diverged loss or a
  failed trainer ending the run with one line, and the saved policy moved into the
  run's staging folder (the optimizer state is dropped);
- `load`: the saved policy and its pre- and post-processors, as ``lerobot-eval`` loads
  them, refused if a weight is not finite;
- `planner`: a ``plan(obs)`` for ``chunks.receding_rollout``: our observation split as
  a gym PushT gives it (agent_pos, environment_state), LeRobot's preprocessor,
  ``predict_action_chunk``, LeRobot's postprocessor. Every normalized input is checked
  finite and below 1e3, since a feature with zero spread (the fixed target pose) is
  divided by LeRobot's eps.
"""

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

from curriculum.common.demos import REPO_ID
from curriculum.common.envs.pusht.pusht_env import PushTEnv

LOG_LINE = re.compile(r"step:\S+ .*\bloss:(\S+)")
INPUTS = ("observation.state", "observation.environment_state")


def train(
    policy_flags,
    *,
    data: Path,
    out: Path,
    steps,
    batch_size,
    seed,
    device,
    num_workers=0,
):
    """Train with lerobot-train into OUT/train; return (seconds, logged losses, the
    saved policy's folder, moved to OUT/policy). POLICY_FLAGS: its --policy.* flags
    beyond the type's device and Hub settings. Exits with one line (nothing saved)
    if the loss stops being finite or the trainer fails."""
    train_dir = out / "train"
    log_every = max(1, steps // 50)
    command = [
        sys.executable,
        "-m",
        "lerobot.scripts.lerobot_train",  # lerobot-train, here
        f"--dataset.repo_id={REPO_ID}",
        f"--dataset.root={Path(data).absolute()}",
        "--dataset.video_backend=pyav",  # torchcodec wants a system FFmpeg we lack
        f"--policy.device={device}",
        "--policy.push_to_hub=false",
        *policy_flags,
        "--wandb.enable=false",
        f"--num_workers={num_workers}",
        f"--seed={seed}",
        f"--steps={steps}",
        f"--batch_size={batch_size}",
        f"--log_freq={log_every}",
        f"--save_freq={steps}",
        f"--output_dir={train_dir}",
    ]
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "HF_DATASETS_OFFLINE": "1",
        "WANDB_MODE": "disabled",
    }
    if device == "cpu":
        env["OMP_NUM_THREADS"] = "1"  # lerobot-train leaves torch's threads to OpenMP
    print("train: " + " ".join(["lerobot-train", *command[3:]]), flush=True)
    started, losses, tail = time.perf_counter(), [], deque(maxlen=30)
    trainer = subprocess.Popen(
        command,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        bufsize=1,
    )
    try:
        for line in trainer.stdout:  # tqdm's \r updates come as lines: keep the logs
            tail.append(line.rstrip())
            found = LOG_LINE.search(line)
            if found:
                print("  " + line[found.start() :].rstrip(), flush=True)
                losses.append(float(found[1]))
                if not math.isfinite(losses[-1]):  # diverged: the rest is noise
                    trainer.terminate()
                    sys.exit(
                        f"error: lerobot-train's loss became {found[1]} by step "
                        f"{len(losses) * log_every} (try a smaller --lr); "
                        "nothing saved"
                    )
        trainer.wait()
    finally:
        if trainer.poll() is None:  # we were interrupted: the trainer goes with us
            trainer.terminate()
            trainer.wait()
    seconds = time.perf_counter() - started
    saved = train_dir / "checkpoints" / "last" / "pretrained_model"
    if trainer.returncode != 0 or not (saved / "model.safetensors").is_file():
        print("\n".join(tail), file=sys.stderr)
        sys.exit(
            f"error: lerobot-train failed (exit {trainer.returncode}; its last "
            "lines are above); nothing saved"
        )
    print(
        f"train: {steps} steps in {seconds:.1f} s, lerobot-train's start-up included"
        f" ({seconds / steps:.2f} s/step overall)",
        flush=True,
    )
    policy_dir = out / "policy"
    shutil.move(saved, policy_dir)  # the policy and its processors
    shutil.rmtree(train_dir)
    return seconds, losses, policy_dir


def load(policy_dir: Path, device):
    """(policy, preprocessor, postprocessor, parameters) as lerobot-eval loads them,
    the policy in eval mode with empty queues. Exits with one line if a weight is not
    finite."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors

    config = PreTrainedConfig.from_pretrained(policy_dir)
    config.device = device
    policy = get_policy_class(config.type).from_pretrained(policy_dir, config=config)
    policy.eval()
    policy.reset()  # empty queues: predict_action_chunk takes the batch as given
    if not all(torch.isfinite(p).all() for p in policy.parameters()):
        sys.exit(
            "error: the trained policy holds NaN or infinite weights (try a "
            "smaller --lr); nothing saved"
        )
    preprocessor, postprocessor = make_pre_post_processors(
        policy.config,
        pretrained_path=policy_dir,
        preprocessor_overrides={"device_processor": {"device": device}},
    )
    parameters = sum(p.numel() for p in policy.parameters())
    return policy, preprocessor, postprocessor, parameters


def planner(policy, preprocessor, postprocessor, obs_axis=False):
    """plan(obs float32[N, 10]) -> raw chunks float32[N, K, 2] for receding_rollout;
    plan.largest holds the largest normalized input seen. OBS_AXIS: give the inputs an
    observation-steps axis of length 1 (diffusion's n_obs_steps = 1); ACT's have none.
    ValueError if a normalized input is not finite or above 1e3."""
    from lerobot.envs.utils import preprocess_observation

    def plan(obs):
        state, scene = PushTEnv.split_obs(obs)  # what lerobot-eval gets from gym PushT
        batch = preprocess_observation(
            {
                "agent_pos": np.ascontiguousarray(state),
                "environment_state": np.ascontiguousarray(scene),
            }
        )
        batch["task"] = [""] * len(obs)
        batch = preprocessor(batch)
        inputs = {
            key: batch[key][:, None] if obs_axis else batch[key] for key in INPUTS
        }
        seen = max(float(v.abs().max()) for v in inputs.values())  # NaN propagates
        if not seen <= 1e3:
            raise ValueError(f"a normalized observation reached {seen}")
        plan.largest = max(plan.largest, seen)
        with torch.inference_mode():
            chunk = postprocessor(policy.predict_action_chunk(inputs))
        return chunk.to("cpu").numpy()

    plan.largest = 0.0
    return plan
