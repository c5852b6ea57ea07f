"""gen_demos: real LeRobot datasets from real expert rollouts, written
all-or-nothing."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from helpers import REPO_ROOT, leftovers

from curriculum.common import outputs

SCRIPT = REPO_ROOT / "curriculum" / "common" / "envs" / "pusht" / "gen_demos.py"
EPISODES, SEED = 3, 40


def load_frames(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from curriculum.common import demos

    dataset = LeRobotDataset(demos.REPO_ID, root=root, video_backend="pyav")
    # one read, not a row-by-row np.stack
    columns = dataset.hf_dataset.with_format("numpy")[:]
    return dataset, columns


def replay_observations(seed):
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert

    env, expert = PushTEnv(), ScriptedExpert()
    obs, done = env.reset(seed=seed), False
    while not done:
        yield obs
        obs, _, done, _ = env.step(expert.act(obs))


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    from curriculum.common.envs.pusht import gen_demos

    out = tmp_path_factory.mktemp("demos") / "pusht-demos"
    gen_demos.main(
        [
            "--episodes",
            str(EPISODES),
            "--seed",
            str(SEED),
            "--out",
            str(out),
            "--no-video",
        ]
    )
    return out


def test_dataset_loads_with_lerobot_and_declares_features(dataset_dir):
    from curriculum.common.envs.pusht import PushTEnv

    dataset, columns = load_frames(dataset_dir)
    assert dataset.meta.fps == PushTEnv.CONTROL_HZ
    assert dataset.meta.info.codebase_version == "v3.0"
    assert dataset.meta.total_episodes == EPISODES
    for key, width, names in (
        ("observation.state", 2, PushTEnv.STATE_LAYOUT),
        ("observation.environment_state", 8, PushTEnv.ENV_STATE_LAYOUT),
        ("action", 2, PushTEnv.ACT_LAYOUT),
    ):
        assert (
            columns[key].shape[1:] == (width,) and columns[key].dtype == np.float32
        ), key
        # named in info.json
        assert dataset.meta.features[key]["names"] == list(names), key
    assert "observation.image" not in dataset.meta.features


def test_frames_match_a_fresh_replay_of_the_same_seeds(dataset_dir):
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert, gen_demos

    _, columns = load_frames(dataset_dir)
    env, expert = PushTEnv(), ScriptedExpert()
    for episode in range(EPISODES):
        rows = columns["episode_index"] == episode
        frames, success = gen_demos.rollout(env, expert, SEED + episode, video=False)
        assert success
        replayed = np.stack(
            [env_obs for env_obs in replay_observations(SEED + episode)]
        )
        joined = np.concatenate(
            [
                columns["observation.state"][rows],
                columns["observation.environment_state"][rows],
            ],
            axis=1,
        )
        # the two features are the env's obs
        np.testing.assert_array_equal(joined, replayed)
        np.testing.assert_array_equal(
            columns["action"][rows], np.stack([f["action"] for f in frames])
        )
        np.testing.assert_array_equal(
            columns["frame_index"][rows], np.arange(len(frames))
        )


def test_same_seed_writes_identical_data(dataset_dir, tmp_path):
    from curriculum.common.envs.pusht import gen_demos

    again = tmp_path / "again"
    gen_demos.main(
        [
            "--episodes",
            str(EPISODES),
            "--seed",
            str(SEED),
            "--out",
            str(again),
            "--no-video",
        ]
    )
    parquet = sorted(
        p.relative_to(dataset_dir) for p in (dataset_dir / "data").rglob("*.parquet")
    )
    assert parquet
    for relative in parquet:
        assert (again / relative).read_bytes() == (
            dataset_dir / relative
        ).read_bytes(), relative


def everything_in(folder):
    """Every path under FOLDER, .git and empty folders included (helpers.snapshot skips
    both), with its bytes, None for a folder: a victim must keep all of it."""
    return {
        str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None
        for p in sorted(folder.rglob("*"))
    }


def not_our_dataset(tmp_path, what):
    """A folder --force must never replace, and the cwd to run from."""
    from curriculum.common.envs.pusht import gen_demos

    folder = tmp_path / "victim"
    if what == "git repository":
        subprocess.run(["git", "init", "-q", str(folder)], check=True)
        (folder / "work.txt").write_text("precious")
    elif what == "notes":
        folder.mkdir()
        (folder / "keep.txt").write_text("precious")
    elif what == "a LeRobot dataset we did not write":
        gen_demos.main(
            ["--episodes", "1", "--seed", "3", "--out", str(folder), "--no-video"]
        )
        (folder / outputs.MARKER).unlink()
    elif what == "another kind of our outputs":
        folder.mkdir()
        outputs.write_marker(folder, "bc-run")
        (folder / "metrics.json").write_text("{}")
    return folder


@pytest.mark.parametrize(
    "what",
    [
        "git repository",
        "notes",
        "a LeRobot dataset we did not write",
        "another kind of our outputs",
    ],
)
@pytest.mark.parametrize("force", [False, True])
def test_force_never_replaces_a_folder_that_is_not_our_dataset(
    tmp_path, capsys, what, force
):
    from curriculum.common.envs.pusht import gen_demos

    folder = not_our_dataset(tmp_path, what)
    before = everything_in(folder)
    with pytest.raises(SystemExit) as exit_info:
        gen_demos.main(
            ["--episodes", "1", "--out", str(folder), "--no-video"]
            + ["--force"] * force
        )
    assert exit_info.value.code == 2
    [line] = capsys.readouterr().err.strip().splitlines()[-1:]
    assert f"{folder} holds" in line and "refusing to replace it" in line
    assert everything_in(folder) == before and leftovers(tmp_path) == []


def test_force_refuses_the_current_directory(tmp_path, capsys, monkeypatch):
    from curriculum.common.envs.pusht import gen_demos

    (tmp_path / "notes.txt").write_text("precious")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit):
        gen_demos.main(["--episodes", "1", "--out", ".", "--no-video", "--force"])
    assert "refusing to replace it" in capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["notes.txt"]


def test_a_dataset_of_ours_needs_force_and_force_replaces_it_whole(tmp_path, capsys):
    from curriculum.common.envs.pusht import gen_demos

    out = tmp_path / "demos"
    gen_demos.main(["--episodes", "1", "--seed", "3", "--out", str(out), "--no-video"])
    assert (
        outputs.is_ours(out, gen_demos.KIND) and (out / "meta" / "info.json").is_file()
    )
    with pytest.raises(SystemExit):
        gen_demos.main(
            ["--episodes", "1", "--seed", "4", "--out", str(out), "--no-video"]
        )
    assert "pass --force" in capsys.readouterr().err
    (out / "extra.txt").write_text("part of the old dataset")
    gen_demos.main(
        ["--episodes", "1", "--seed", "4", "--out", str(out), "--no-video", "--force"]
    )
    assert not (out / "extra.txt").exists() and outputs.is_ours(out, gen_demos.KIND)
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("where", ["/proc/zero2robot-demos", "under a file"])
def test_an_out_that_cannot_be_written_is_one_line(tmp_path, where):
    if where == "under a file":
        (tmp_path / "a-file").write_text("x")
        where = str(tmp_path / "a-file" / "demos")
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--episodes", "1", "--out", where, "--no-video"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
    )
    assert result.returncode != 0 and "Traceback" not in result.stderr
    [line] = result.stderr.strip().splitlines()
    assert line.startswith("gen_demos: error: cannot write to --out") and where in line


def test_a_killed_runs_staging_folder_is_removed_by_the_next_run_and_no_other(tmp_path):
    from curriculum.common.envs.pusht import gen_demos

    out = tmp_path / "demos"
    ours, theirs = (
        tmp_path / ".demos.partial-killed",
        tmp_path / ".demos.partial-someone-elses",
    )
    ours.mkdir()
    # what a run's staging folder holds from its start
    outputs.write_marker(ours, gen_demos.KIND)
    (ours / "dataset").mkdir()
    theirs.mkdir()
    (theirs / "notes.txt").write_text("not ours")
    gen_demos.main(["--episodes", "1", "--seed", "3", "--out", str(out), "--no-video"])
    assert not ours.exists() and (theirs / "notes.txt").is_file()


@pytest.mark.parametrize(
    "bad_flags",
    [
        ["--episodes", "0"],
        ["--episodes", "2", "--seed", "-1"],
        ["--episodes", "2", "--seed", str(2**63)],
    ],
)
def test_bad_flags_exit_with_a_usage_error(tmp_path, bad_flags):
    from curriculum.common.envs.pusht import gen_demos

    with pytest.raises(SystemExit) as exit_info:
        gen_demos.main(bad_flags + ["--out", str(tmp_path / "x"), "--no-video"])
    assert exit_info.value.code == 2
    assert not (tmp_path / "x").exists()


# Both signals reach one handler (outputs.StagedOutput installs it for each): the edit
# loop sends SIGINT, `make test` both. Each run is a fresh gen_demos (seconds of
# imports).
@pytest.mark.parametrize(
    "signum", [signal.SIGINT, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)]
)
def test_interrupted_run_leaves_no_dataset_and_no_staging_folder(tmp_path, signum):
    out = tmp_path / "demos"
    process = subprocess.Popen(
        [
            sys.executable,
            str(SCRIPT),
            "--episodes",
            "100000",
            "--out",
            str(out),
            "--no-video",
        ],
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # Wait until the run is really writing episodes into its staging folder, then
    # interrupt it.
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".demos.partial-*/*/meta/info.json")):
        assert process.poll() is None and time.monotonic() < deadline, (
            process.communicate()
        )
        time.sleep(0.1)
    time.sleep(1.5)  # a few episodes in
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode != 0
    assert "interrupted; nothing written" in stderr
    assert not out.exists() and leftovers(tmp_path) == []


def test_video_stream_holds_rendered_frames(tmp_path):
    from curriculum.common.envs.pusht import PushTEnv, gen_demos

    env = PushTEnv(render_size=32)
    env.reset(seed=0)
    try:
        env.render()
    except Exception as error:
        pytest.skip(f"no offscreen GL backend for mujoco.Renderer: {error}")
    out = tmp_path / "with-video"
    gen_demos.main(
        ["--episodes", "1", "--seed", "0", "--out", str(out), "--image-size", "32"]
    )
    dataset, columns = load_frames(out)
    assert dataset.meta.features["observation.image"]["dtype"] == "video"
    assert list((out / "videos").rglob("*.mp4"))
    first = dataset[0]["observation.image"]  # decoded from the mp4 by pyav
    assert tuple(first.shape) == (3, 32, 32) and float(first.std()) > 0.01
