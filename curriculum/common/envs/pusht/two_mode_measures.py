"""Measure the two-mode expert: each mode's success, and how much its demos disagree.

    python curriculum/common/envs/pusht/two_mode_measures.py --out OUT

Two measurements into OUT/metrics.json, both from rollouts (identical on every rerun):

- ``modes.ccw`` and ``modes.cw``: each mode alone on the first --eval_starts held-out
  starts (evaluation.held_out_seeds), and ``differing_starts``: on how many of those
  starts the two modes took different actions at some step (a start without a detour is
  played the same way by both).
- ``disagreement``: the demos `gen_two_mode_demos.py --episodes E --seed S` writes,
  played again here in memory with the same functions (so no dataset is read, and the
  figures are those of that dataset). Observations are scaled to [-1, 1] by the demos'
  min and max, as the policies see them. For each frame, its nearest frame of the other
  mode and its nearest frame of the same mode from another episode; over the frames
  whose two neighbours both lie within --radius, the mean distance between the frame's
  action and each neighbour's (actions lie in the unit disk, so distances in [0, 2]),
  and the share of those pairs whose actions point more than 90 degrees apart. A
  cross-mode figure well above the within-mode one is disagreement the observation does
  not explain: the same state, two demonstrated answers.
"""

import sys

import numpy as np

from curriculum.common.envs.pusht import gen_demos
from curriculum.common.envs.pusht.gen_two_mode_demos import episode_modes
from curriculum.common.envs.pusht.measuring import metrics_parser, write_metrics
from curriculum.common.envs.pusht.pusht_env import PushTEnv
from curriculum.common.envs.pusht.two_mode_expert import MODES, TwoModeExpert
from curriculum.common.evaluation import held_out_seeds


def play(env, expert, seed):
    """One episode: obs float64[T, 10], actions float32[T, 2], success."""
    frames, success = gen_demos.rollout(env, expert, seed, False)
    obs = np.array(
        [
            np.concatenate([f["observation.state"], f["observation.environment_state"]])
            for f in frames
        ]
    )
    return obs, np.array([f["action"] for f in frames]), success


def each_mode(seeds) -> dict:
    env, runs = PushTEnv(), {}
    for mode, name in enumerate(MODES):
        runs[name] = [play(env, TwoModeExpert(mode), seed) for seed in seeds]
    differing = sum(
        len(a[1]) != len(b[1]) or not np.array_equal(a[1], b[1])
        for a, b in zip(runs[MODES[0]], runs[MODES[1]], strict=True)
    )
    result = {"differing_starts": differing, "eval_episodes": len(seeds)}
    for name, episodes in runs.items():
        successes = sum(success for _, _, success in episodes)
        result[name] = {
            "eval_episodes": len(seeds),
            "successes": successes,
            "success_rate": round(successes / len(seeds), 6),
            "failed_seeds": [
                s for s, e in zip(seeds, episodes, strict=True) if not e[2]
            ],
            "mean_steps": round(float(np.mean([len(e[1]) for e in episodes])), 6),
        }
    return result


def nearest(queries, pool, exclude=None, block=1024):
    """For each query row, the index of its nearest pool row (Euclidean) and the
    distance; rows where `exclude[q, p]` (a function of index arrays) are skipped."""
    index = np.empty(len(queries), dtype=np.int64)
    distance = np.empty(len(queries))
    pool_sq = (pool**2).sum(axis=1)
    for start in range(0, len(queries), block):
        rows = np.arange(start, min(start + block, len(queries)))
        d2 = (queries[rows] ** 2).sum(axis=1)[:, None] + pool_sq[None, :]
        d2 -= 2.0 * queries[rows] @ pool.T
        if exclude is not None:
            d2[exclude(rows)] = np.inf
        index[rows] = np.argmin(d2, axis=1)
        distance[rows] = np.sqrt(np.maximum(d2[np.arange(len(rows)), index[rows]], 0))
    return index, distance


def disagreement(episodes: int, seed: int, radius: float) -> dict:
    """The nearest-neighbour action distances of the demos (see the module
    docstring)."""
    env, expert = PushTEnv(), TwoModeExpert()
    obs, actions, episode_of, mode_of = [], [], [], []
    for episode, mode in enumerate(episode_modes(_Args(episodes, seed))):
        expert.mode = mode
        o, a, success = play(env, expert, seed + episode)
        if success:  # kept as gen_two_mode_demos keeps them
            obs.append(o), actions.append(a)
            episode_of.append(np.full(len(a), episode))
            mode_of.append(np.full(len(a), mode))
    obs, actions = np.concatenate(obs), np.concatenate(actions).astype(np.float64)
    episode_of, mode_of = np.concatenate(episode_of), np.concatenate(mode_of)
    low, high = obs.min(axis=0), obs.max(axis=0)
    scaled = 2.0 * (obs - low) / np.where(high - low > 1e-6, high - low, 1.0) - 1.0
    pairs = {}
    for kind in ("cross_mode", "within_mode"):
        partner = np.empty(len(obs), dtype=np.int64)
        gap = np.empty(len(obs))
        for mode in range(len(MODES)):
            mine = np.flatnonzero(mode_of == mode)
            pool = np.flatnonzero(
                mode_of != mode if kind == "cross_mode" else mode_of == mode
            )
            exclude = None
            if kind == "within_mode":  # never a frame of the query's own episode

                def exclude(rows, mine=mine, pool=pool):
                    return episode_of[mine[rows]][:, None] == episode_of[pool][None, :]

            found, gap[mine] = nearest(scaled[mine], scaled[pool], exclude)
            partner[mine] = pool[found]
        pairs[kind] = (partner, gap)
    close = (pairs["cross_mode"][1] < radius) & (pairs["within_mode"][1] < radius)
    result = {
        "frames": len(obs),
        "radius": radius,
        "frames_compared": int(close.sum()),
        "frames_per_mode": [int((mode_of == m).sum()) for m in range(len(MODES))],
    }
    for kind, (partner, gap) in pairs.items():
        a, b = actions[close], actions[partner[close]]
        dot = (a * b).sum(axis=1)
        result[kind] = {
            "mean_action_distance": round(
                float(np.linalg.norm(a - b, axis=1).mean()), 6
            ),
            "opposed_share": round(float((dot < 0).mean()), 6),
            "mean_obs_distance": round(float(gap[close].mean()), 6),
        }
    result["distance_ratio"] = round(
        result["cross_mode"]["mean_action_distance"]
        / result["within_mode"]["mean_action_distance"],
        6,
    )
    return result


class _Args:  # what episode_modes reads of gen_two_mode_demos' arguments
    def __init__(self, episodes, seed):
        self.episodes, self.seed, self.modes = episodes, seed, "both"


def main(argv=None):
    parser = metrics_parser("two_mode_measures", __doc__)
    parser.add_argument(
        "--eval_starts",
        type=int,
        default=100,
        help="how many held-out starts each mode plays",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=500,
        help="the demos measured: gen_two_mode_demos --episodes",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="the demos measured: gen_two_mode_demos --seed",
    )
    parser.add_argument(
        "--radius",
        type=float,
        default=0.05,
        help="largest scaled observation distance of a neighbour",
    )
    args = parser.parse_args(argv)
    if args.episodes < 2 or not 0 <= args.seed < 2**62:
        parser.error("--episodes must be >= 2 and --seed in [0, 2**62)")
    if not 0 < args.radius <= 2:
        parser.error(f"--radius must be in (0, 2], got {args.radius}")
    try:
        seeds = held_out_seeds(args.eval_starts)
    except ValueError as error:
        parser.error(str(error).replace("--eval_episodes", "--eval_starts"))
    metrics = {
        "modes": each_mode(seeds),
        "disagreement": disagreement(args.episodes, args.seed, args.radius),
    }
    m, d = metrics["modes"], metrics["disagreement"]
    return write_metrics(
        args.out,
        metrics,
        f"ccw {m['ccw']['successes']}/{len(seeds)}, cw {m['cw']['successes']}/"
        f"{len(seeds)}; action distance across modes "
        f"{d['cross_mode']['mean_action_distance']:.3f}, within "
        f"{d['within_mode']['mean_action_distance']:.3f} "
        f"({d['frames_compared']} frames)",
    )


if __name__ == "__main__":
    sys.exit(main())
