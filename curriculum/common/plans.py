"""What a policy's plans did, for the chapters whose policies plan ahead (1.2 on).

A plan is a chunk of K future actions, float32[N, K, 2], one per episode. A rollout
that plans keeps its plans in ``trace["plan"]`` as (step, plans) pairs and the pusher's
path in ``trace["pusher_xy"]`` (one (N, 2) array per step), as chapter 1.2's rollout
does.
"""

import numpy as np

from curriculum.common.envs.pusht import PushTEnv
from curriculum.common.evaluation import stalled


def speeds_at_stalls(trace, rollouts) -> dict:
    """At each stall that began with a plan: the speed each of the plan's K entries
    asked for, as a share of top speed (clipped as the env clips), averaged over those
    stalls.

    ``rollouts`` are the episode records: their ``steps`` end each episode's stalls.
    Returns {"plans": how many stalls began with a plan, "speed": K shares, or None}.
    """
    stalls = stalled(np.stack(trace["pusher_xy"]), [r["steps"] for r in rollouts])
    speeds = [
        np.linalg.norm(np.clip(chunk, -1, 1), axis=2)[stalls[t]]
        for t, chunk in trace["plan"]
    ]
    at_stalls = np.concatenate(speeds)
    mean = (
        [round(float(v), 4) for v in at_stalls.mean(axis=0)] if len(at_stalls) else None
    )
    return {"plans": len(at_stalls), "speed": mean}


def plan_drawer(rr, trace):
    """A ``per_step`` hook for recording.log_episodes: at each step that planned,
    episode n's plan drawn where it would take the pusher (each action a velocity held
    for one control step)."""
    reach, plans = PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ, dict(trace["plan"])

    def draw(t, n):
        if t in plans:
            here = trace["pusher_xy"][t][n]
            path = here + reach * np.cumsum(np.clip(plans[t][n], -1, 1), axis=0)
            rr.log("eval/plan", rr.LineStrips2D([np.vstack([here, path])]))

    return draw
