"""Chunks for policies that plan K actions at a time: their training targets, the
receding-horizon rollout that grades them, and how an episode went round the block.

Chapter 1.2's chunking.py builds its targets and its rollout in its own regions, where
they are the lesson; chapter 1.3's diffusion policy, and the regression policies it is
compared with, use the same ones from here (computed exactly as chunking.py computes
them), so every arm of a comparison is graded by one function.
"""

import numpy as np

from curriculum.common import episode_measures, evaluation
from curriculum.common.envs.pusht.pusht_env import PushTEnv

# An episode that winds less than this round the block, either way, took neither side.
SIDE_TURNS = 0.25


def chunk_targets(actions, episode_ids, chunk_size: int):
    """(chunks float[frames, K, 2], is_pad bool[frames, K]) for frames stored episode by
    episode.

    The target of frame t is its episode's actions t .. t+K-1. Near an episode's end
    fewer than K remain: the rest repeat its last action (so every target has K rows)
    and is_pad marks them, to be left out of the loss. Nothing comes from the next
    episode. ValueError if the frames are not stored episode by episode.
    """
    episode_ids = np.asarray(episode_ids)
    if np.any(np.diff(episode_ids) < 0):
        raise ValueError("the frames are not stored episode by episode")
    _, first_frames, lengths = np.unique(
        episode_ids, return_index=True, return_counts=True
    )
    last_frame = np.repeat(first_frames + lengths - 1, lengths)
    future = np.arange(len(actions))[:, None] + np.arange(chunk_size)[None, :]
    is_pad = future > last_frame[:, None]
    return np.asarray(actions)[np.minimum(future, last_frame[:, None])], is_pad


def winding_turns(pusher_xy, block_xy, steps) -> np.ndarray:
    """float64[N]: how far each episode's pusher went around the block, in signed turns
    (counter-clockwise positive), over the episode's own steps.

    pusher_xy, block_xy: float[T + 1, N, 2], positions before the first step and after
    every step; steps: int[N]. Each step adds the angle the block-to-pusher vector
    turned through, wrapped to (-pi, pi]. A policy that detours round the block in one
    sense winds a fraction of a turn that way; one that drives into the block winds
    little.
    """
    offset = np.asarray(pusher_xy, dtype=np.float64) - np.asarray(block_xy, np.float64)
    angle = np.arctan2(offset[..., 1], offset[..., 0])  # (T + 1, N)
    turned = np.angle(np.exp(1j * np.diff(angle, axis=0)))  # each step, wrapped
    counted = np.arange(len(turned))[:, None] < np.asarray(steps)[None, :]
    return np.where(counted, turned, 0.0).sum(axis=0) / (2 * np.pi)


def receding_rollout(plan, envs, seeds, n_action_steps: int):
    """Play one episode per start seed, all at once, with chunks from `plan`.

    plan: raw obs float32[N, 10] -> raw chunks float32[N, K, 2]; envs: a PushTBatch.
    Chapter 1.2's receding horizon: the first n_action_steps actions of each chunk run
    open loop, then it plans again (a one-action policy is K = n_action_steps = 1).
    Returns (records, trace, plans): evaluation.episode_records plus each episode's best
    coverage (gym-pusht's figures), no-progress and reversal shares, path and winding;
    the trace of pusher and block positions, actions and coverage; the plans made.
    """
    obs = envs.reset(seeds)
    start_distance = PushTEnv.block_target_distance(obs)
    returns, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    trace = {
        "pusher_xy": [obs[:, :2]],
        "block_xy": [obs[:, 2:4]],
        "action": [],
        "pos_err": [],
        "coverage": [],
    }
    t, plans = 0, 0
    while not done.all():
        if t % n_action_steps == 0:
            chunk, plans = plan(obs), plans + 1  # obs -> K actions, for every episode
        action = chunk[:, t % n_action_steps]  # open loop until the next plan
        obs, reward, done, info = envs.step(action)  # rows already done stay put
        returns += reward
        t += 1
        for key, value in (
            ("pusher_xy", obs[:, :2]),
            ("block_xy", obs[:, 2:4]),
            ("action", action),
            ("pos_err", info["pos_err"]),
            ("coverage", info["coverage"]),
        ):
            trace[key].append(value)
    pusher, block = np.stack(trace["pusher_xy"]), np.stack(trace["block_xy"])
    records = evaluation.episode_records(
        seeds, start_distance, pusher, returns, info, envs.steps
    )
    measures = episode_measures.hesitation(pusher, block, envs.steps) | {
        "max_coverage": episode_measures.max_coverage(
            np.stack(trace["coverage"]), envs.steps
        ),
        "winding_turns": winding_turns(pusher, block, envs.steps),
    }
    for n, record in enumerate(records):
        record.update(
            {key: round(float(values[n]), 6) for key, values in measures.items()}
        )
    return records, trace, plans


def graded(episodes: list) -> dict:
    """What a comparison reads off a list of `receding_rollout` records: the book's
    headline, gym-pusht's figures, stalls split by outcome, the mean hesitation shares,
    and the sides taken round the block (ccw, cw, neither: SIDE_TURNS) with how many of
    each were solved."""
    sides = {}
    for side, picked in (
        ("ccw", lambda w: w >= SIDE_TURNS),
        ("cw", lambda w: w <= -SIDE_TURNS),
        ("neither", lambda w: abs(w) < SIDE_TURNS),
    ):
        group = [e for e in episodes if picked(e["winding_turns"])]
        sides[side] = {
            "episodes": len(group),
            "solved": sum(bool(e["success"]) for e in group),
        }
    return (
        evaluation.summary(episodes)
        | {
            "stall_split": episode_measures.stall_split(episodes),
            "mean_no_progress_share": round(
                float(np.mean([e["no_progress_share"] for e in episodes])), 6
            ),
            "mean_reversal_share": round(
                float(np.mean([e["reversal_share"] for e in episodes])), 6
            ),
            "sides": sides,
        }
        | episode_measures.gym_pusht_summary([e["max_coverage"] for e in episodes])
    )
