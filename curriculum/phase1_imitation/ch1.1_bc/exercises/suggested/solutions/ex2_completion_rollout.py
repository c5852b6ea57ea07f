# Generated from chapters/phase1_imitation/ch1.1_bc.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/solutions/ex2_completion_rollout.py`.
# %% ex2.py#doc sha256:b686aceaca
"""Exercise 2, chapter 1.1: write the episode loop that bc.py's evaluation stands on.

rollout() below has its signature and docstring; the body is yours. Run as a script,
this file plays the scripted expert through your rollout(), which should solve nearly
every start; the check compares your loop with the chapter's, episode by episode.
From the repo root, in curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/:

    python .../ex2_completion_rollout.py
    pytest .../checks.py -k ex2
"""

import argparse
import sys
from pathlib import Path

# The repo root is the nearest folder above this file with curriculum/ in it (solutions/
# sits one level deeper than the exercise); a copy elsewhere runs from the repo root.
ABOVE = Path(__file__).resolve().parents
ROOT = next((p for p in ABOVE if (p / "curriculum").is_dir()), Path.cwd())
sys.path.insert(0, str(ROOT))
from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert  # noqa: E402


# %% bc.py#rollout sha256:e67139065e
def rollout(act, env, reset_seed):
    """Play one episode from `env.reset(seed=reset_seed)` until done; `act` acts.

    `act` maps an observation float32[10] to an action float32[2]. The result says
    where the episode began and how it ended, plus a per-step `trace` for the
    recording. Nothing is logged here: the same act and seed always give the same dict.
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
            "success": bool(info["success"]),
            "final_pos_err": round(info["pos_err"], 6),
            "final_coverage": round(info["coverage"], 6),
            "episode_return": round(episode_return, 6), "trace": trace}


# %% ex2.py#main sha256:c5085e7297
def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=10, help="episodes to play")
    parser.add_argument("--seed", type=int, default=0,
                        help="episode k: reset seed 10_000 + seed + k, as in bc.py")
    args = parser.parse_args()
    env, solved = PushTEnv(), 0
    for episode in range(args.episodes):
        expert = ScriptedExpert()  # fresh per episode: its phase is all it remembers
        result = rollout(expert.act, env, reset_seed=10_000 + args.seed + episode)
        solved += result["success"]
        print(f"seed {result['seed']}: success {result['success']!s:<5} "
              f"return {result['episode_return']:9.3f}")
    print(f"scripted expert through your rollout(): {solved}/{args.episodes} solved")


if __name__ == "__main__":
    main()
