"""Measure the scripted expert's success over a range of reset seeds; write metrics.json
to --out.

    python curriculum/common/envs/pusht/evaluate_expert.py --seeds 100000:100500 --out OUT

Demonstrations use reset seeds 0.. (gen_demos --seed 0), so 100000.. are starts the
demos never saw; every chapter grades its policies on the fixed held-out starts
10000..10499 (curriculum/common/evaluation.py), so `--seeds 10000:10500` runs the expert
on exactly those starts, start by start, and a comparison with any policy is paired.

metrics.json holds only what the rollouts determine (identical on every rerun): one
entry per episode and the aggregates. It is a reference run of chapter 1.1 (`make
results`), so `python -m tools results` writes its provenance; this script writes no
provenance of its own.
"""

import argparse
import sys

import numpy as np

from curriculum.common.envs.pusht.measuring import metrics_parser, write_metrics
from curriculum.common.envs.pusht.pusht_env import PushTEnv
from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert
from curriculum.common.evaluation import stall_share


def seed_range(text):
    try:
        start, stop = (int(part) for part in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected START:STOP (e.g. 100000:100500), got {text!r}"
        ) from None
    if not 0 <= start < stop:
        raise argparse.ArgumentTypeError(f"expected 0 <= START < STOP, got {text!r}")
    return range(start, stop)


def evaluate(seeds):
    env, expert = PushTEnv(), ScriptedExpert()
    episodes, final_pos_err, final_yaw_err = [], [], []
    for seed in seeds:
        obs, done, steps = env.reset(seed=seed), False, 0
        expert.reset()
        pusher_xy = [obs[:2]]
        while not done:
            obs, _, done, info = env.step(expert.act(obs))
            pusher_xy.append(obs[:2])
            steps += 1
        stalls = stall_share(np.array(pusher_xy)[:, None], np.array([steps]))[0]
        episodes.append(
            {
                "seed": seed,
                "success": bool(info["success"]),
                "final_pos_err": round(info["pos_err"], 6),
                "final_coverage": round(info["coverage"], 6),
                "steps": steps,
                "stall_share": round(float(stalls), 6),
            }
        )
        final_pos_err.append(info["pos_err"])  # the medians are of the unrounded errors
        final_yaw_err.append(info["yaw_err"])
    lengths = np.array([e["steps"] for e in episodes])
    successes = sum(e["success"] for e in episodes)
    return {
        "seeds": f"{seeds.start}:{seeds.stop}",
        "eval_episodes": len(seeds),
        "successes": successes,
        "success_rate": round(successes / len(seeds), 6),
        "failed_seeds": [e["seed"] for e in episodes if not e["success"]],
        "episode_length_median": float(np.median(lengths)),
        "episode_length_p95": round(float(np.percentile(lengths, 95)), 3),
        "episode_length_max": int(lengths.max()),
        "total_frames": int(lengths.sum()),
        "final_pos_err_median_m": round(float(np.median(final_pos_err)), 6),
        "final_yaw_err_median_rad": round(float(np.median(final_yaw_err)), 6),
        "final_coverage_mean": round(
            float(np.mean([e["final_coverage"] for e in episodes])), 6
        ),
        "mean_stall_share": round(
            float(np.mean([e["stall_share"] for e in episodes])), 6
        ),
        "pos_tol_m": PushTEnv.POS_TOL,
        "yaw_tol_rad": PushTEnv.YAW_TOL,
        "max_steps": PushTEnv.MAX_STEPS,
        "episodes": episodes,  # per start: its reset seed and how it ended
    }


def main(argv=None):
    parser = metrics_parser("evaluate_expert", __doc__)
    parser.add_argument(
        "--seeds",
        type=seed_range,
        default=seed_range("100000:100500"),
        help="reset seeds START:STOP (STOP excluded)",
    )
    args = parser.parse_args(argv)
    metrics = evaluate(args.seeds)
    return write_metrics(
        args.out,
        metrics,
        f"expert: {metrics['successes']}/{metrics['eval_episodes']} succeeded "
        f"(success rate {metrics['success_rate']:.3f}), median "
        f"{metrics['episode_length_median']:.0f} steps, "
        f"p95 {metrics['episode_length_p95']:.0f}",
    )


if __name__ == "__main__":
    sys.exit(main())
