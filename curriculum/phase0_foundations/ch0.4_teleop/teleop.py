# Generated from chapters/phase0_foundations/ch0.4_teleop.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase0_foundations/ch0.4_teleop/teleop.py`.
# %% teleop.py#setup sha256:d732635754
"""Chapter 0.4, Teleoperation: the scripted expert on the book's fixed held-out starts.

A starting point made by `python -m tools new-chapter`: replace each region with the
chapter's own program, keeping the flags at the top and one --seed for every draw.

    python curriculum/phase0_foundations/ch0.4_teleop/teleop.py --smoke
"""

import argparse
import json
from pathlib import Path

import numpy as np

from curriculum.common.envs.pusht import PushTBatch, PushTEnv
from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert
from curriculum.common.evaluation import (
    EVAL_STARTS,
    episode_records,
    held_out_seeds,
    summary,
)
from curriculum.common.flags import positive, seed
from curriculum.common.outputs import StagedOutput
from curriculum.common.seeding import set_seed

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--out", type=Path, default=Path("outputs/ch0.4-teleop"),
                    help="this run's folder: new, empty or an earlier run's")
parser.add_argument("--seed", type=seed, default=0, help="for every random draw below")
parser.add_argument("--eval_episodes", type=positive(int, most=EVAL_STARTS),
                    default=EVAL_STARTS, help="how many of the fixed held-out starts")
parser.add_argument("--smoke", action="store_true", help="5 starts: for CI")
args = parser.parse_args()
if args.smoke:
    args.eval_episodes = 5
rng = set_seed(args.seed)  # the one Generator every draw comes from
out = StagedOutput(args.out, kind="ch0.4-teleop-run", program="teleop.py")


# %% teleop.py#rollout sha256:7ecb6d9ce0
def rollout(act, envs, seeds):
    """One episode per start seed, all at once; one record per episode."""
    obs = envs.reset(seeds)
    start_distance = PushTEnv.block_target_distance(obs)
    returns, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    pusher_xy = [obs[:, :2]]
    while not done.all():
        obs, reward, done, info = envs.step(act(obs))
        returns += reward
        pusher_xy.append(obs[:, :2])
    return episode_records(seeds, start_distance, np.stack(pusher_xy), returns, info,
                           envs.steps)


# %% teleop.py#main sha256:37202a11c9
seeds = held_out_seeds(args.eval_episodes)
experts = [ScriptedExpert() for _ in seeds]  # each keeps its own episode's phase
for expert in experts:
    expert.reset()


def act(obs):  # one expert per episode: obs[N, 10] in, actions[N, 2] out
    return np.stack([e.act(o) for e, o in zip(experts, obs, strict=True)])


episodes = rollout(act, PushTBatch(), seeds)
metrics = {"seed": args.seed, "smoke": args.smoke, "eval_episodes": args.eval_episodes,
           "episodes": episodes} | summary(episodes)
metrics_text = json.dumps(metrics, indent=2, sort_keys=True) + "\n"
(out.path / "metrics.json").write_text(metrics_text, encoding="utf-8")
out.commit()  # --out now holds this run, all of it
print(f"{metrics['successes']}/{args.eval_episodes} starts solved: {args.out}")
