"""The demo set as a reference run: `make demos`'s generator and flags, timed and
summarized.

    python curriculum/common/envs/pusht/demo_set.py --episodes 500 --seed 0 --out DIR

Writes the dataset to DIR/pusht-demos exactly as `make demos` writes outputs/pusht-demos
(gen_demos.py, the same flags, no video), then DIR/metrics.json: what it holds
(episodes, frames, the shortest and longest demo), the same bytes on every run. Declared
as chapter 1.1's run `demos`, so `tools results --tier` records what `make demos` costs
a reader.
"""

import time

import numpy as np

from curriculum.common.demos import load_demos
from curriculum.common.envs.pusht import gen_demos
from curriculum.common.envs.pusht.measuring import metrics_parser, write_metrics


def main(argv=None) -> int:
    parser = metrics_parser("demo_set.py", __doc__)
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    data = args.out / "pusht-demos"
    started = time.perf_counter()
    flags = ["--episodes", str(args.episodes), "--seed", str(args.seed)]
    if gen_demos.main([*flags, "--out", str(data), "--no-video"]) != 0:
        return 1
    seconds = time.perf_counter() - started
    episodes = load_demos(data)["episode_index"]
    lengths = np.unique(episodes, return_counts=True)[1]
    # no wall clock: it differs from run to run; --tier puts it in wallclock.csv
    metrics = {
        "episodes": int(len(lengths)),
        "frames": int(len(episodes)),
        "seed": args.seed,
        "shortest_episode": int(lengths.min()),
        "longest_episode": int(lengths.max()),
        "median_episode": float(np.median(lengths)),
    }
    return write_metrics(
        args.out,
        metrics,
        f"demo set: {metrics['episodes']} episodes, {metrics['frames']} frames in "
        f"{seconds:.1f} s",
    )


if __name__ == "__main__":
    raise SystemExit(main())
