"""The demonstrated region: where the block's centre ever was in the expert demos.

    python curriculum/common/envs/pusht/demo_coverage.py --data outputs/pusht-demos --out DIR

Reads every frame of the demo dataset (LeRobot v3.0, as gen_demos.py writes it; the
block's x, y are in ``observation.environment_state``, PushTEnv.ENV_STATE_LAYOUT) and
writes DIR/metrics.json: the convex hull of the block centre's positions, the dashed
outline the chapter's playground draws, with the counts it rests on. A block outside
that outline is in a situation no demonstration showed.
"""

import sys
from pathlib import Path

import numpy as np

from curriculum.common.demos import load_demos
from curriculum.common.envs.pusht.measuring import metrics_parser, write_metrics
from curriculum.common.envs.pusht.pusht_env import PushTEnv


def convex_hull(points):
    """Counter-clockwise convex hull of (n, 2) points (Andrew's monotone chain), as a
    list of [x, y].

    Hand-written: twenty lines, against adding scipy or shapely to the pinned stack for
    one hull.
    """
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).tolist())))
    if len(pts) < 3:
        return [list(p) for p in pts]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(sequence):
        out = []
        for p in sequence:
            while len(out) >= 2 and cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = chain(pts), chain(reversed(pts))
    return [list(p) for p in lower[:-1] + upper[:-1]]


def block_positions(columns):
    """(frames, 2) block centre positions from the dataset's columns."""
    x = PushTEnv.ENV_STATE_LAYOUT.index("block_x")
    return np.asarray(columns["observation.environment_state"], dtype=np.float64)[
        :, x : x + 2
    ]


def main(argv=None):
    parser = metrics_parser("demo_coverage.py", __doc__)
    parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"))
    args = parser.parse_args(argv)
    columns = load_demos(args.data)  # one line and exit 1 if there is no usable dataset
    xy = block_positions(columns)
    episodes = columns["episode_index"]
    hull = convex_hull(xy)
    metrics = {
        "episodes": int(len(np.unique(episodes))),
        "frames": int(len(xy)),
        "polygon": [[round(x, 6), round(y, 6)] for x, y in hull],
        "x_range": [round(float(xy[:, 0].min()), 6), round(float(xy[:, 0].max()), 6)],
        "y_range": [round(float(xy[:, 1].min()), 6), round(float(xy[:, 1].max()), 6)],
    }
    return write_metrics(
        args.out,
        metrics,
        f"demo coverage: {metrics['frames']} frames of {metrics['episodes']} episodes; "
        f"hull of {len(hull)} corners, x {metrics['x_range']}, y {metrics['y_range']}",
    )


if __name__ == "__main__":
    sys.exit(main())
