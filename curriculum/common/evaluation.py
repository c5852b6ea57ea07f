"""What every chapter's evaluation shares: the held-out starts and the stall measure.

HELD-OUT STARTS. Every run of every chapter is graded on the same starts: episode k uses
``PushTEnv.reset(seed=EVAL_SEED_BASE + k)``, k < EVAL_STARTS. Demos use reset seeds from
0 (``gen_demos --seed 0``: episode i is seed i, far below 10_000), so no evaluation
start was ever trained on, and because the starts do not move with a run's training
seed, two runs are compared start by start (a paired comparison) rather than as two
samples.

STALLS. A stall is a control step, before the episode ends, in which the pusher moves
less than STALL_FRACTION of the distance it covers in one step at top speed (MAX_SPEED /
CONTROL_HZ = 4 cm), so under 4 mm in 0.1 s. The scripted expert never moves that slowly:
on the first 100 held-out starts, none of its 6,012 steps covered less than 20 % of a
top-speed step, and its slowest 1 % ran at about a third of top speed. A stall is the
policy's own hesitation, not a pause it copied. ``stall_share`` is an episode's share of
such steps.
"""

import numpy as np

from curriculum.common.envs.pusht import PushTEnv

EVAL_SEED_BASE = 10_000
EVAL_STARTS = 500
STALL_FRACTION = 0.10


def held_out_seeds(episodes: int) -> list[int]:
    """The reset seeds of the first `episodes` held-out starts; ValueError past the
    set."""
    if not 1 <= episodes <= EVAL_STARTS:
        raise ValueError(
            f"--eval_episodes must be between 1 and {EVAL_STARTS} (the fixed held-out"
            " starts, reset seeds"
            f" {EVAL_SEED_BASE}..{EVAL_SEED_BASE + EVAL_STARTS - 1}), got {episodes}"
        )
    return list(range(EVAL_SEED_BASE, EVAL_SEED_BASE + episodes))


def stalled(pusher_xy: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """bool[T, N]: whether the pusher stalled in control step t of episode n.

    pusher_xy: float[T + 1, N, 2], the pusher's position before the first step and after
    every step of a batch; steps: int[N], the control steps episode n took (its rows
    past that are the frozen end state and are never stalls).
    """
    moved = np.linalg.norm(
        np.diff(np.asarray(pusher_xy, dtype=np.float64), axis=0), axis=2
    )
    threshold = STALL_FRACTION * PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ
    counted = np.arange(len(moved))[:, None] < np.asarray(steps)[None, :]
    return (moved < threshold) & counted


def stall_share(pusher_xy: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """float64[N]: each episode's share of control steps in which the pusher stalled."""
    return stalled(pusher_xy, steps).sum(axis=0) / np.maximum(np.asarray(steps), 1)


def episode_records(seeds, start_distance, pusher_xy, returns, info, steps) -> list:
    """One dict per episode of a batched rollout, as every chapter's metrics.json keeps
    it.

    seeds: the reset seeds; start_distance: float[N], block to target at reset;
    pusher_xy: float[T + 1, N, 2] (see `stalled`); returns: float[N]; info: the last
    step's info (success, pos_err, coverage, each [N]); steps: int[N]. Floats are
    rounded to 6 decimals so a rerun on another machine differs only where the physics
    does.
    """
    stalls = stall_share(pusher_xy, steps)
    return [
        {
            "seed": seed,
            "start_distance": round(float(start_distance[n]), 6),
            "success": bool(info["success"][n]),
            "steps": int(steps[n]),
            "final_pos_err": round(float(info["pos_err"][n]), 6),
            "final_coverage": round(float(info["coverage"][n]), 6),
            "episode_return": round(float(returns[n]), 6),
            "stall_share": round(float(stalls[n]), 6),
        }
        for n, seed in enumerate(seeds)
    ]


def summary(episodes: list) -> dict:
    """The headline of a list of `episode_records`: successes, success rate and
    means."""
    means = {
        f"mean_{key}": round(float(np.mean([e[key] for e in episodes])), 6)
        for key in ("episode_return", "final_coverage", "stall_share")
    }
    successes = sum(e["success"] for e in episodes)
    return means | {
        "successes": successes,
        "success_rate": round(successes / len(episodes), 6),
    }
