"""What every chapter's rerun recording of an evaluation shares.

A recording keeps a bounded sample of the evaluation (`recorded_episodes`): the first 10
episodes, then up to 10 later failures. `log_episodes` lays them end to end on the
`sim_time` timeline, one PushTEnv.MAX_STEPS slot each, so the viewer plays them as one
film: per step the action sent and the block's position error, per episode its success
and return. Training curves live on the `step` timeline, which this leaves alone.
"""

from curriculum.common.envs.pusht import PushTEnv


def recorded_episodes(rollouts: list) -> list[int]:
    """The indices of the episodes a recording shows, in its order."""
    failures = [n for n, r in enumerate(rollouts) if not r["success"] and n >= 10]
    return list(range(min(10, len(rollouts)))) + failures[:10]


def log_episodes(rr, rollouts, trace, recorded, per_step=None) -> None:
    """Log the `recorded` episodes of a batched rollout to the open recording `rr`.

    trace: the rollout's per-step lists (`action` float[N, 2], `pos_err` float[N]);
    per_step(t, n), when given, logs what a chapter adds at step t of episode n.
    """
    rr.reset_time()  # eval entities live on sim_time only, not at the last train step
    for slot, n in enumerate(recorded):
        for t in range(rollouts[n]["steps"]):
            rr.set_time(
                "sim_time",
                duration=(slot * PushTEnv.MAX_STEPS + t + 1) / PushTEnv.CONTROL_HZ,
            )
            rr.log("policy/action", rr.Scalars(trace["action"][t][n].astype(float)))
            rr.log("eval/pos_err", rr.Scalars([trace["pos_err"][t][n]]))
            if per_step is not None:
                per_step(t, n)
        rr.log("eval/success", rr.Scalars([float(rollouts[n]["success"])]))
        rr.log("eval/episode_return", rr.Scalars([rollouts[n]["episode_return"]]))
