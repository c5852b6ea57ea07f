"""Open a local PushT demo dataset (LeRobot v3.0) offline, or stop with one line saying
why.

    columns = load_demos(Path("outputs/pusht-demos"))
    columns["observation.state"], columns["observation.environment_state"]
    columns["action"], columns["episode_index"]

The features follow LeRobot's conventions (``observation.state`` is the robot's own
state, ``observation.environment_state`` the scene's), in ``PushTEnv``'s layouts. A
local dataset never reaches for the network: importing this module sets
``HF_HUB_OFFLINE=1`` before huggingface_hub reads it, so a dataset missing a file fails
here instead of asking the Hub for it. The cheap checks (info.json, feature shapes) run
before LeRobot, whose import costs seconds.
"""

import os

# read by huggingface_hub on import: set before lerobot
os.environ["HF_HUB_OFFLINE"] = "1"

import json  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from curriculum.common import outputs  # noqa: E402
from curriculum.common.envs.pusht.pusht_env import PushTEnv  # noqa: E402

REPO_ID = "local/pusht-demos"
FEATURES = {  # name -> (width, names): the one description of the demos' columns
    "observation.state": (len(PushTEnv.STATE_LAYOUT), list(PushTEnv.STATE_LAYOUT)),
    "observation.environment_state": (
        len(PushTEnv.ENV_STATE_LAYOUT),
        list(PushTEnv.ENV_STATE_LAYOUT),
    ),
    "action": (PushTEnv.ACT_DIM, list(PushTEnv.ACT_LAYOUT)),
}
MAKE_SOME = (
    "make one with `make demos` or `python curriculum/common/envs/pusht/"
    "gen_demos.py --episodes 500 --out {root} --no-video`"
)


def fail(message: str):
    raise SystemExit(f"error: {message}")


def check_info(root: Path) -> dict:
    """The dataset's features from meta/info.json, after checking they are PushT's."""
    info_file = root / "meta" / "info.json"
    if not info_file.is_file():
        fail(f"no dataset at {root} (no meta/info.json); {MAKE_SOME.format(root=root)}")
    try:
        features = json.loads(info_file.read_text(encoding="utf-8"))["features"]
        shapes = {
            key: tuple(features.get(key, {}).get("shape", ())) for key in FEATURES
        }
    except (
        OSError,
        UnicodeDecodeError,
        ValueError,
        KeyError,
        TypeError,
        AttributeError,
    ) as err:
        fail(f"{info_file} is not a LeRobot info.json ({type(err).__name__}: {err})")
    for key, (width, _) in FEATURES.items():
        if shapes[key] != (width,):
            fail(
                f"{info_file}: feature {key!r} has shape {shapes[key] or 'missing'},"
                f" but PushT demos need ({width},) (an older 10-d observation.state?"
                f" regenerate them: {MAKE_SOME.format(root=root)})"
            )
    return features


def load_demos(root: Path) -> dict[str, np.ndarray]:
    """Every frame's columns as arrays: the three FEATURES plus ``episode_index``.

    Refused in one line: a dataset inside the output folder this run replaces (the swap
    would delete it), and one holding a NaN or infinity (named by episode and feature).
    """
    root = Path(root)
    outputs.refuse_input_inside_output(root, "--data")
    check_info(root)
    import datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    # our one line says it instead
    datasets.logging.set_verbosity(datasets.logging.CRITICAL)
    datasets.disable_progress_bars()
    try:
        dataset = LeRobotDataset(REPO_ID, root=root, video_backend="pyav")
        # `[:]` reads each column as one array; row by row is far slower.
        frames = dataset.hf_dataset.with_format("numpy")[:]
        columns = {key: np.asarray(frames[key], dtype=np.float32) for key in FEATURES}
        columns["episode_index"] = np.asarray(frames["episode_index"])
    except Exception as err:  # pyarrow, datasets and lerobot each raise their own types
        # datasets wraps the real reason (a bad parquet file, say)
        err = err.__cause__ or err
        first = str(err).strip().splitlines()[0] if str(err).strip() else ""
        fail(
            f"{root} is a damaged LeRobot dataset ({type(err).__name__}:"
            f" {first[:200]}); regenerate it with gen_demos.py --force"
        )
    check_finite(root, columns)
    return columns


def check_finite(root: Path, columns: dict[str, np.ndarray]) -> None:
    """Stop with one line naming the first episode and feature holding a NaN or infinity
    (after the float32 conversion, so a value too large for float32 counts as infinite).
    """
    for key in FEATURES:
        bad = np.flatnonzero(~np.isfinite(columns[key]).all(axis=1))
        if len(bad):
            frame = int(bad[0])
            episode = int(columns["episode_index"][frame])
            first = int(np.flatnonzero(columns["episode_index"] == episode)[0])
            fail(
                f"{root}: episode {episode}, feature {key!r}, frame {frame - first}"
                f" holds {columns[key][frame].tolist()} (not finite; {len(bad)} such"
                " frame(s) in all); the data is damaged: regenerate or fix it"
            )
