"""gen_demos: real LeRobot datasets from real expert rollouts, written all-or-nothing."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert, gen_demos

REPO_ROOT = Path(__file__).resolve().parents[1]
SCRIPT = REPO_ROOT / "curriculum" / "common" / "envs" / "pusht" / "gen_demos.py"
EPISODES, SEED = 3, 40


def load_frames(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(gen_demos.REPO_ID, root=root, video_backend="pyav")
    columns = dataset.hf_dataset.with_format("numpy")[:]  # one read, not a row-by-row np.stack
    return dataset, columns


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if ".partial-" in p.name)


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos") / "pusht-demos"
    gen_demos.main(["--episodes", str(EPISODES), "--seed", str(SEED), "--out", str(out), "--no-video"])
    return out


def test_dataset_loads_with_lerobot_and_declares_features(dataset_dir):
    dataset, columns = load_frames(dataset_dir)
    assert dataset.meta.fps == PushTEnv.CONTROL_HZ
    assert dataset.meta.info.codebase_version == "v3.0"
    assert dataset.meta.total_episodes == EPISODES
    assert columns["observation.state"].shape[1:] == (10,) and columns["observation.state"].dtype == np.float32
    assert columns["action"].shape[1:] == (2,) and columns["action"].dtype == np.float32
    assert "observation.image" not in dataset.meta.features


def test_frames_match_a_fresh_replay_of_the_same_seeds(dataset_dir):
    _, columns = load_frames(dataset_dir)
    env, expert = PushTEnv(), ScriptedExpert()
    for episode in range(EPISODES):
        rows = columns["episode_index"] == episode
        frames, success = gen_demos.rollout(env, expert, SEED + episode, video=False)
        assert success
        np.testing.assert_array_equal(columns["observation.state"][rows],
                                      np.stack([f["observation.state"] for f in frames]))
        np.testing.assert_array_equal(columns["action"][rows], np.stack([f["action"] for f in frames]))
        np.testing.assert_array_equal(columns["frame_index"][rows], np.arange(len(frames)))


def test_same_seed_writes_identical_data(dataset_dir, tmp_path):
    again = tmp_path / "again"
    gen_demos.main(["--episodes", str(EPISODES), "--seed", str(SEED), "--out", str(again), "--no-video"])
    parquet = sorted(p.relative_to(dataset_dir) for p in (dataset_dir / "data").rglob("*.parquet"))
    assert parquet
    for relative in parquet:
        assert (again / relative).read_bytes() == (dataset_dir / relative).read_bytes(), relative


def test_refuses_a_non_empty_out_without_force(tmp_path, capsys):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    with pytest.raises(SystemExit) as exit_info:
        gen_demos.main(["--episodes", "1", "--out", str(out), "--no-video"])
    assert exit_info.value.code == 2
    assert "not empty; pass --force" in capsys.readouterr().err
    assert sorted(os.listdir(out)) == ["keep.txt"] and (out / "keep.txt").read_text() == "precious"


def test_force_replaces_the_dataset_and_leaves_no_staging_folder(tmp_path):
    out = tmp_path / "demos"
    out.mkdir()
    (out / "old.txt").write_text("old dataset")
    gen_demos.main(["--episodes", "1", "--seed", "3", "--out", str(out), "--no-video", "--force"])
    assert not (out / "old.txt").exists() and (out / "meta" / "info.json").is_file()
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("bad_flags", [["--episodes", "0"], ["--episodes", "2", "--seed", "-1"]])
def test_bad_flags_exit_with_a_usage_error(tmp_path, bad_flags):
    with pytest.raises(SystemExit) as exit_info:
        gen_demos.main(bad_flags + ["--out", str(tmp_path / "x"), "--no-video"])
    assert exit_info.value.code == 2
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_leaves_no_dataset_and_no_staging_folder(tmp_path, signum):
    out = tmp_path / "demos"
    process = subprocess.Popen([sys.executable, str(SCRIPT), "--episodes", "100000", "--out", str(out), "--no-video"],
                               cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Wait until the run is really writing episodes into its staging folder, then interrupt it.
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".demos.partial-*/dataset/meta/info.json")):
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.1)
    time.sleep(1.5)  # a few episodes in
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode != 0
    assert "interrupted; nothing written" in stderr
    assert not out.exists() and leftovers(tmp_path) == []


def test_video_stream_holds_rendered_frames(tmp_path):
    env = PushTEnv(render_size=32)
    env.reset(seed=0)
    try:
        env.render()
    except Exception as error:
        pytest.skip(f"no offscreen GL backend for mujoco.Renderer: {error}")
    out = tmp_path / "with-video"
    gen_demos.main(["--episodes", "1", "--seed", "0", "--out", str(out), "--image-size", "32"])
    dataset, columns = load_frames(out)
    assert dataset.meta.features["observation.image"]["dtype"] == "video"
    assert list((out / "videos").rglob("*.mp4"))
    first = dataset[0]["observation.image"]  # decoded from the mp4 by pyav
    assert tuple(first.shape) == (3, 32, 32) and float(first.std()) > 0.01
