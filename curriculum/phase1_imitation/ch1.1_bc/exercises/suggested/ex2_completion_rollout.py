# Generated from chapters/phase1_imitation/ch1.1_bc.md by `python -m tools tangle`; edit the chapter, or edit here and run `python -m tools stitch curriculum/phase1_imitation/ch1.1_bc/exercises/suggested/ex2_completion_rollout.py`.
# %% ex2.py#doc sha256:d0e96d8520
"""Exercise 2, chapter 1.1: write the episode loop that bc.py's evaluation stands on.

rollout() below has its signature and docstring; the body is yours. Run as a script,
this file plays the scripted expert through your rollout() on a batch of starts, and
it should solve nearly every one; the check compares your loop with the chapter's,
episode by episode. From the repo root, with the venv active:

    EX=curriculum/phase1_imitation/ch1.1_bc/exercises/suggested
    python $EX/ex2_completion_rollout.py
    pytest $EX/checks.py -k ex2
"""

import argparse

import numpy as np

from curriculum.common.envs.pusht import PushTBatch, PushTEnv, ScriptedExpert
from curriculum.common.evaluation import episode_records, held_out_seeds  # noqa: F401


# %% ex2.py#rollout sha256:24a3ec4bc6
def rollout(act, envs, seeds):
    """Play one episode from each start seed, all at once, until every one is done.

    act(obs) maps observations float32[N, 10] to actions float32[N, 2]: call it once a
    control step for the whole batch. envs is a PushTBatch: envs.reset(seeds) returns
    obs[N, 10]; envs.step(actions) returns (obs, reward, done, info), each with one row
    per episode (info: a dict of arrays). An episode that is done stays put, and its
    reward is 0 from then on. Add up each episode's rewards. Return (episodes, trace):

    trace: {"pusher_xy": [obs[:, :2] before the first step and after each],
            "action": [the actions of each step], "pos_err": [info["pos_err"] of each]}
    episodes: episode_records(seeds, start_distance, pusher_xy, returns, info, steps),
        one dict per seed as bc.py's metrics.json keeps them, from: start_distance =
        PushTEnv.block_target_distance(first observation); pusher_xy = the trace's,
        stacked to [T + 1, N, 2]; returns = the summed rewards [N]; info = the last
        step's; steps = envs.steps after the loop.
    """
    raise NotImplementedError("exercise 2: the episode loop is yours to write")


# %% ex2.py#main sha256:3b0eac2f38
def experts_act(n: int):
    """`act` for n episodes: a scripted expert each (its phase is all it remembers)."""
    experts = [ScriptedExpert() for _ in range(n)]
    return lambda obs: np.stack([e.act(o) for e, o in zip(experts, obs, strict=True)])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=20, help="held-out starts")
    args = parser.parse_args()
    seeds = held_out_seeds(args.episodes)  # the starts bc.py is graded on, in order
    episodes, _ = rollout(experts_act(len(seeds)), PushTBatch(), seeds)
    for result in episodes:
        print(f"seed {result['seed']}: success {result['success']!s:<5} "
              f"return {result['episode_return']:9.3f}")
    solved = sum(r["success"] for r in episodes)
    print(f"scripted expert through your rollout(): {solved}/{len(seeds)} solved "
          f"(an episode ends on success or after {PushTEnv.MAX_STEPS} steps)")


if __name__ == "__main__":  # checks.py imports rollout() without running this
    main()
