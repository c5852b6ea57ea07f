"""Our demos train LeRobot's own policies: `lerobot-train` runs Diffusion Policy on
them.

The real client, offline: a tiny gen_demos set, a few CPU steps of `lerobot-train` with
the Hub and wandb off, then the saved policy is loaded back and asked for an action on a
PushTEnv observation. A small network (not the published config) keeps it to seconds.
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # trains LeRobot's Diffusion Policy for real

LEROBOT_TRAIN = Path(sys.executable).with_name("lerobot-train")


def test_lerobot_trains_diffusion_policy_on_our_demos_and_it_acts_in_pusht_env(
    tmp_path,
):
    import torch
    from lerobot.policies.diffusion.modeling_diffusion import DiffusionPolicy
    from lerobot.policies.factory import make_pre_post_processors

    from curriculum.common.envs.pusht import PushTEnv, gen_demos

    started = time.perf_counter()
    demos, out = tmp_path / "demos", tmp_path / "train"
    gen_demos.main(
        ["--episodes", "3", "--seed", "0", "--out", str(demos), "--no-video"]
    )
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
    command = [
        str(LEROBOT_TRAIN),
        "--dataset.repo_id=local/pusht-demos",
        f"--dataset.root={demos}",
        "--policy.type=diffusion",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--policy.down_dims=[32,64]",
        "--policy.diffusion_step_embed_dim=32",
        "--policy.num_inference_steps=2",
        "--wandb.enable=false",
        "--num_workers=0",
        "--steps=2",
        "--batch_size=2",
        "--save_freq=2",
        "--log_freq=1",
        f"--output_dir={out}",
    ]
    result = subprocess.run(
        command, env=env, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]

    saved = out / "checkpoints" / "last" / "pretrained_model"
    policy = DiffusionPolicy.from_pretrained(saved)
    assert set(policy.config.input_features) == {
        "observation.state",
        "observation.environment_state",
    }
    preprocess, postprocess = make_pre_post_processors(
        policy.config, pretrained_path=saved
    )
    pusht = PushTEnv()
    state, scene = PushTEnv.split_obs(pusht.reset(seed=10_000))
    batch = preprocess(
        {
            "observation.state": torch.from_numpy(state.copy())[None],
            "observation.environment_state": torch.from_numpy(scene.copy())[None],
        }
    )
    action = postprocess(policy.select_action(batch))
    assert tuple(action.shape) == (1, PushTEnv.ACT_DIM) and torch.isfinite(action).all()
    pusht.step(action[0].numpy().astype(np.float32))  # an action the env accepts
    print(f"lerobot-train diffusion test: {time.perf_counter() - started:.1f} s")
