"""What an episode did besides succeed: gym-pusht's score, and hesitation that is not a
stall.

Written for the next regeneration of the book's results, which wires these into
`evaluation.episode_records` (so every run records them); until then no run imports this
module, and its tests hold what it computes.

GYM-PUSHT'S FIGURES. gym-pusht, and the Diffusion Policy and LeRobot results reported on
it, call an episode solved when the block covers at least SUCCESS_COVERAGE (95 %) of the
target T at some step, and score an episode by its best coverage over the episode,
clipped: ``min(max coverage / 0.95, 1)``. The book's own success (``PushTEnv``: position
within 2 cm and yaw within 0.2 rad) ends an episode at coverages as low as about 0.6, so
the two disagree; a run reports both, and neither is comparable to published numbers
(another simulator, horizon and action space, scripted demos, no best checkpoint).

HESITATION. A stall (`evaluation.stalled`) is a step in which the pusher barely moves. A
policy can hesitate while moving too: pushing nothing, or going back and forth. Per
episode: ``no_progress_share``, the share of steps in which the pusher moves (not a
stall) and the block does not (under BLOCK_STILL_M); ``reversal_share``, the share of
moving steps whose direction turns by more than 90 degrees from the step before;
``pusher_path_m`` and ``pusher_net_m``, the pusher's path length and the distance
between where it started and ended. The stall share splits by outcome as well
(`stall_split`): nearly all stalls fall in failed episodes, so a mean over all episodes
mostly counts failures.
"""

import numpy as np

from curriculum.common.evaluation import stalled

SUCCESS_COVERAGE = 0.95  # gym-pusht's success_threshold
# A block that moves under 1 mm in a 0.1 s step is not being pushed: the expert pushes
# it at centimetres a step, and contact noise moves a resting block by far less.
BLOCK_STILL_M = 0.001


def _counted(steps: np.ndarray, rows: int) -> np.ndarray:
    """bool[rows, N]: whether row t is one of episode n's own control steps."""
    return np.arange(rows)[:, None] < np.asarray(steps)[None, :]


def _step_lengths(xy: np.ndarray) -> np.ndarray:
    """float64[T, N]: how far each point moved in each control step."""
    return np.linalg.norm(np.diff(np.asarray(xy, dtype=np.float64), axis=0), axis=2)


def max_coverage(coverage: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """float64[N]: each episode's best coverage after any of its steps.

    coverage: float[T, N], ``info["coverage"]`` after each control step of a batch (rows
    past an episode's end repeat its end state, and are not read).
    """
    coverage = np.asarray(coverage, dtype=np.float64)
    counted = _counted(steps, len(coverage))
    return np.where(counted, coverage, -np.inf).max(axis=0, initial=0.0)


def gym_pusht_reward(best_coverage: np.ndarray) -> np.ndarray:
    """float64[N]: gym-pusht's episode score, min(max coverage / 0.95, 1)."""
    return np.minimum(
        np.asarray(best_coverage, dtype=np.float64) / SUCCESS_COVERAGE, 1.0
    )


def hesitation(pusher_xy: np.ndarray, block_xy: np.ndarray, steps: np.ndarray) -> dict:
    """Per episode (float64[N] each): no_progress_share, reversal_share, pusher_path_m
    and pusher_net_m (see the module docstring).

    pusher_xy, block_xy: float[T + 1, N, 2], positions before the first step and after
    every step; steps: int[N].
    """
    steps = np.asarray(steps)
    pusher, block = _step_lengths(pusher_xy), _step_lengths(block_xy)
    counted = _counted(steps, len(pusher))
    moving = ~stalled(pusher_xy, steps) & counted  # the one stall rule
    pushing_nothing = moving & (block < BLOCK_STILL_M)
    moves = np.diff(np.asarray(pusher_xy, dtype=np.float64), axis=0)  # (T, N, 2)
    turned = np.einsum("tnk,tnk->tn", moves[1:], moves[:-1]) < 0  # over 90 degrees
    both_moving = moving[1:] & moving[:-1]
    reversals = (turned & both_moving).sum(axis=0)
    xy = np.asarray(pusher_xy, dtype=np.float64)
    end = xy[np.minimum(steps, len(xy) - 1), np.arange(len(steps))]
    return {
        "no_progress_share": pushing_nothing.sum(axis=0) / np.maximum(steps, 1),
        "reversal_share": reversals / np.maximum(both_moving.sum(axis=0), 1),
        "pusher_path_m": np.where(counted, pusher, 0.0).sum(axis=0),
        "pusher_net_m": np.linalg.norm(end - xy[0], axis=1),
    }


def stall_split(episodes: list) -> dict:
    """The stall share of solved and of failed episodes, each as the mean of per-episode
    shares and pooled over their steps (None where no episode is in the group).

    episodes: records with ``success``, ``steps`` and ``stall_share``.
    """
    split = {}
    for outcome, solved in (("solved", True), ("failed", False)):
        group = [e for e in episodes if bool(e["success"]) == solved]
        steps = sum(e["steps"] for e in group)
        stalls = sum(e["stall_share"] * e["steps"] for e in group)
        split[outcome] = {
            "episodes": len(group),
            "mean_stall_share": (
                round(float(np.mean([e["stall_share"] for e in group])), 6)
                if group
                else None
            ),
            "pooled_stall_share": round(stalls / steps, 6) if steps else None,
        }
    return split


def gym_pusht_summary(best_coverage: np.ndarray) -> dict:
    """gym-pusht's two headline figures over episodes: the share that reached 0.95
    coverage, and the mean clipped score."""
    best = np.asarray(best_coverage, dtype=np.float64)
    reached = int((best >= SUCCESS_COVERAGE).sum())
    return {
        "gym_pusht_successes": reached,
        "gym_pusht_success_rate": round(reached / len(best), 6),
        "gym_pusht_score": round(float(gym_pusht_reward(best).mean()), 6),
    }
