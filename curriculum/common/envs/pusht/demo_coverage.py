"""The demonstrated region: where the block's centre ever was in the expert demos.

    python curriculum/common/envs/pusht/demo_coverage.py --data outputs/pusht-demos --out DIR

Reads every frame of the demo dataset (LeRobot v3.0, as gen_demos.py writes it) and writes
DIR/metrics.json: the convex hull of the block centre's positions (the dashed outline the
chapter's playground draws), with the counts it rests on. A block outside that outline is in
a situation no demonstration showed. Both dataset layouts are read: the block's x, y are
``observation.environment_state[0:2]`` when the dataset has that feature, otherwise
``observation.state[2:4]`` (PushTEnv.OBS_LAYOUT).
"""

import argparse
import json
import os
import sys
from pathlib import Path

if __name__ == "__main__" and __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[4]))  # run as a loose script from the repo root

import numpy as np  # noqa: E402

from curriculum.common.envs.pusht.pusht_env import PushTEnv  # noqa: E402

REPO_ID = "local/pusht-demos"


def convex_hull(points):
    """Counter-clockwise convex hull of (n, 2) points (Andrew's monotone chain), as a list of [x, y].

    Hand-written: twenty lines, against adding scipy or shapely to the pinned stack for one hull."""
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


def block_positions(columns, features):
    """(frames, 2) block centre positions from the dataset's columns, in either layout."""
    if "observation.environment_state" in features:
        return np.asarray(columns["observation.environment_state"], dtype=np.float64)[:, 0:2]
    state = np.asarray(columns["observation.state"], dtype=np.float64)
    x = PushTEnv.OBS_LAYOUT.index("block_x")
    return state[:, x:x + 2]


def main(argv=None):
    parser = argparse.ArgumentParser(prog="demo_coverage.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=Path("outputs/pusht-demos"), help="the demo dataset")
    parser.add_argument("--out", type=Path, required=True, help="folder for metrics.json")
    args = parser.parse_args(argv)
    info_file = args.data / "meta" / "info.json"
    if not info_file.is_file():
        sys.exit(f"error: no dataset at {args.data} (no meta/info.json); make one with `make demos`")
    try:
        features = json.loads(info_file.read_text(encoding="utf-8"))["features"]
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        sys.exit(f"error: {info_file} is not a LeRobot info.json ({type(err).__name__}: {err})")

    # The slow import (about 6 s), after the cheap checks.
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(REPO_ID, root=args.data, video_backend="pyav")
    columns = dataset.hf_dataset.with_format("numpy")[:]
    xy = block_positions(columns, features)
    episodes = np.asarray(columns["episode_index"])
    hull = convex_hull(xy)
    metrics = {
        "episodes": int(len(np.unique(episodes))),
        "frames": int(len(xy)),
        "polygon": [[round(x, 6), round(y, 6)] for x, y in hull],
        "x_range": [round(float(xy[:, 0].min()), 6), round(float(xy[:, 0].max()), 6)],
        "y_range": [round(float(xy[:, 1].min()), 6), round(float(xy[:, 1].max()), 6)],
    }
    args.out.mkdir(parents=True, exist_ok=True)
    tmp = args.out / ".metrics.json.tmp"
    tmp.write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, args.out / "metrics.json")  # never a half-written file
    print(f"demo coverage: {metrics['frames']} frames of {metrics['episodes']} episodes; hull of "
          f"{len(hull)} corners, x {metrics['x_range']}, y {metrics['y_range']}; wrote {args.out}/metrics.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
