"""import_demos on hostile recordings: demo and evaluation seeds, a session longer than
an episode can be, values of the wrong JSON type, the recording inside the --out it
would replace, and an --out whose name is not UTF-8.

Each is one line naming the file and where in it, a non-zero exit, nothing written, and
the dataset already at --out (a real one, written by the importer itself) byte for byte
as it was. Every recording is a real expert rollout from its seed, so that, but for the
one thing wrong with it, it imports: today's importer would take each of them.
"""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from helpers import REPO_ROOT, snapshot

IMPORT = REPO_ROOT / "curriculum" / "common" / "envs" / "pusht" / "import_demos.py"
ENV = {**os.environ, "PYTHONPATH": str(REPO_ROOT), "TQDM_DISABLE": "1"}


def recording(seed: int, steps: int = 6, zeros: bool = False) -> dict:
    """A file as the playground's Download writes it: one episode from SEED, the
    expert's actions (or none, ZEROS) for STEPS steps or until the episode ends."""
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert, import_demos

    env, expert = PushTEnv(), ScriptedExpert()
    obs, done = env.reset(seed), False
    expert.reset()
    start, observations, actions = [*env.block_pose(), *env.pusher_xy()], [], []
    info = {"success": False, "coverage": 0.0, "pos_err": 0.1}
    while not done and len(actions) < steps:
        action = np.zeros(2) if zeros else np.clip(expert.act(obs), -1, 1)
        observations.append([float(v) for v in obs])
        actions.append([float(v) for v in action])
        obs, _, done, info = env.step(action)
    episode = {
        "seed": seed,
        "start": start,
        "observations": observations,
        "actions": actions,
        "success": bool(info["success"]),
        "final_coverage": float(info["coverage"]),
        "final_pos_err": float(info["pos_err"]),
    }
    return {
        "schema": import_demos.SCHEMA,
        "version": import_demos.VERSION,
        "control_hz": PushTEnv.CONTROL_HZ,
        "obs_layout": list(PushTEnv.OBS_LAYOUT),
        "act_layout": list(PushTEnv.ACT_LAYOUT),
        "episodes": [episode],
    }


def run(*argv):
    return subprocess.run(
        [sys.executable, IMPORT, *map(str, argv)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env=ENV,
        timeout=300,
    )


def one_line(done) -> str:
    """The one line on stderr (argparse's usage line aside), after a non-zero exit."""
    lines = [
        line
        for line in done.stderr.strip().splitlines()
        if not line.startswith(("usage:", " "))
    ]
    assert done.returncode != 0 and len(lines) == 1, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    return lines[0]


@pytest.fixture(scope="module")
def valid():
    from curriculum.common.envs.pusht import import_demos

    return recording(import_demos.RECORD_SEEDS[0])


@pytest.fixture(scope="module")
def made(valid, tmp_path_factory):
    """A dataset the importer wrote (copy it to change it)."""
    folder = tmp_path_factory.mktemp("made")
    (folder / "demos.json").write_text(json.dumps(valid))
    done = run(folder / "demos.json", "--out", folder / "dataset")
    assert done.returncode == 0, done.stderr[-3000:]
    return folder / "dataset"


@pytest.fixture
def dataset(made, tmp_path):
    """An existing dataset at --out, which a refused import must leave as it was."""
    shutil.copytree(made, tmp_path / "dataset")
    return tmp_path / "dataset"


def refused(tmp_path, dataset, data, *, text=None) -> str:
    """Import DATA (or TEXT) over DATASET with --force: the one line; DATASET intact."""
    path = tmp_path / "session.json"
    path.write_text(text if text is not None else json.dumps(data))
    before = snapshot(dataset)
    line = one_line(run(path, "--out", dataset, "--force"))
    assert snapshot(dataset) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dataset", "session.json"]
    assert line.startswith(f"import_demos: error: {path}: episode 0: "), line
    assert line.endswith("nothing written"), line
    return line


def test_the_valid_recording_imports_over_an_existing_dataset(valid, dataset, tmp_path):
    (tmp_path / "session.json").write_text(json.dumps(valid))
    done = run(tmp_path / "session.json", "--out", dataset, "--force")
    assert done.returncode == 0, done.stderr[-3000:]
    assert "wrote 1 episodes / 6 frames" in done.stdout


@pytest.mark.parametrize(
    "seed, message",
    [
        (10_000, "seed: 10000 is a held-out evaluation start (seeds 10000..10499"),
        (10_499, "seed: 10499 is a held-out evaluation start"),
        (0, "seed: 0 is a demo seed"),
        (5, "seed: 5 is a demo seed (gen_demos draws demos from seed 0 up"),
    ],
)
def test_a_recording_on_a_demo_or_evaluation_seed_is_refused(
    dataset, tmp_path, seed, message
):
    line = refused(tmp_path, dataset, recording(seed))
    assert message in line and "30000..30049" in line, line


def test_a_session_longer_than_an_episode_can_be_is_refused(dataset, tmp_path):
    from curriculum.common.envs.pusht import PushTEnv, import_demos

    # the pusher held still: the env ends the episode after MAX_STEPS steps, and the
    # replay stopped there, so the steps past it were never compared
    data = recording(import_demos.RECORD_SEEDS[1], steps=10**6, zeros=True)
    episode = data["episodes"][0]
    assert len(episode["actions"]) == PushTEnv.MAX_STEPS
    episode["observations"] += [episode["observations"][-1]] * 430
    episode["actions"] += [[0.0, 0.0]] * 430
    line = refused(tmp_path, dataset, data)
    assert "actions: 630 steps, but an episode ends after at most 200" in line, line


@pytest.mark.parametrize(
    "key, text, message",
    [
        ("success", '"false"', 'success: "false" is not true or false'),
        ("success", "1", "success: 1 is not true or false"),
        ("success", None, "success: null is not true or false"),
        ("final_coverage", '"0.93"', 'final_coverage: "0.93" is not a finite number'),
        ("final_coverage", "NaN", "final_coverage: NaN is not a finite number in [0,"),
        ("final_coverage", "1.5", "final_coverage: 1.5 is not a finite number in [0,"),
        ("final_pos_err", "Infinity", "final_pos_err: Infinity is not a finite"),
        ("final_pos_err", "true", "final_pos_err: true is not a finite number >= 0"),
        ("seed", '"30000"', 'seed: "30000" is not a reset seed'),
    ],
)
def test_a_value_of_the_wrong_json_type_is_refused(
    valid, dataset, tmp_path, key, text, message
):
    data = json.loads(json.dumps(valid))
    if text is None:
        del data["episodes"][0][key]
        body = json.dumps(data)
    else:
        data["episodes"][0][key] = "@@"
        body = json.dumps(data).replace('"@@"', text)
    line = refused(tmp_path, dataset, data, text=body)
    assert message in line, line


@pytest.mark.parametrize("key, text", [("version", "true"), ("control_hz", "10.0")])
def test_a_header_of_the_wrong_json_type_is_refused(valid, tmp_path, key, text):
    data = json.loads(json.dumps(valid))
    data[key] = "@@"
    (tmp_path / "session.json").write_text(json.dumps(data).replace('"@@"', text))
    line = one_line(run(tmp_path / "session.json", "--out", tmp_path / "out"))
    assert f"{tmp_path / 'session.json'}: " in line and f"{text}" in line, line
    assert line.endswith("nothing written") and not (tmp_path / "out").exists()


def test_a_recording_inside_the_out_it_would_replace_is_refused_and_kept(
    valid, dataset, tmp_path
):
    inside = dataset / "my-session.json"
    inside.write_text(json.dumps(valid))
    before = snapshot(dataset)
    line = one_line(run(inside, "--out", dataset, "--force"))
    assert f"the recording {inside} lies inside --out {dataset}" in line, line
    assert "nothing written" in line
    assert snapshot(dataset) == before  # the session and the dataset, as they were


def test_an_out_whose_name_is_not_utf8_is_one_line_before_any_work(valid, tmp_path):
    (tmp_path / "session.json").write_text(json.dumps(valid))
    out = os.fsdecode(os.fsencode(tmp_path) + b"/demos-\xff")
    line = one_line(run(tmp_path / "session.json", "--out", out))
    assert f"--out {tmp_path}/demos-\\xff: the path is not UTF-8 text" in line, line
    assert "nothing written" in line
    assert sorted(os.listdir(tmp_path)) == ["session.json"]
