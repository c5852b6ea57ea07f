"""The reader's own loop: record demos in the page, import them into LeRobot, train
bc.py on them, and run the exported policy back in the page. Plus the importer's
bad-input table.

The browser part drives the built chapter page in headless Chromium with real keyboard
events (web/test/own_demos.mjs); the import and the training are the learner's own
commands.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import REPO_ROOT

pytestmark = pytest.mark.slow  # Chromium, the importer and a bc.py run

PAGE = "chapters/phase1_imitation/ch1.1_bc.html"
IMPORT = REPO_ROOT / "curriculum" / "common" / "envs" / "pusht" / "import_demos.py"
BC = REPO_ROOT / "curriculum" / "phase1_imitation" / "ch1.1_bc" / "bc.py"
# the learner's commands import this checkout's code
ENV = {
    **os.environ,
    "PYTHONPATH": str(REPO_ROOT),
}


def _browser(*args):
    done = subprocess.run(
        ["node", str(REPO_ROOT / "web" / "test" / "own_demos.mjs"), *map(str, args)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def recorded(site_url, tmp_path_factory):
    path = tmp_path_factory.mktemp("recorded") / "demos.json"
    report = _browser("record", f"{site_url}/{PAGE}", path)
    return {"report": report, "path": path, "data": json.loads(path.read_text())}


@pytest.fixture(scope="module")
def imported(recorded, tmp_path_factory):
    out = tmp_path_factory.mktemp("imported") / "my-demos"
    done = subprocess.run(
        [sys.executable, str(IMPORT), str(recorded["path"]), "--out", str(out)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env=ENV,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return {"out": out, "stdout": done.stdout}


@pytest.fixture(scope="module")
def trained(imported, tmp_path_factory):
    out = tmp_path_factory.mktemp("trained") / "my-bc"
    done = subprocess.run(
        [
            sys.executable,
            str(BC),
            "--data",
            str(imported["out"]),
            "--out",
            str(out),
            "--epochs",
            "2",
            "--eval_episodes",
            "1",
            "--no-rerun",
            "--device",
            "cpu",
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env=ENV,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return out / "bc_policy.onnx"


@pytest.fixture(scope="module")
def loaded(site_url, trained, tmp_path_factory):
    bad = tmp_path_factory.mktemp("bad") / "not-a-policy.onnx"
    bad.write_text("this is not an ONNX file")
    return _browser("load", f"{site_url}/{PAGE}", trained, bad)


def test_two_episodes_recorded_with_the_arrow_keys_download_as_one_file(recorded):
    from curriculum.common.envs.pusht import import_demos

    report, data = recorded["report"], recorded["data"]
    assert report["kept"] == 2 and report["downloadName"].endswith(".json")
    assert (
        data["schema"] == import_demos.SCHEMA
        and data["version"] == import_demos.VERSION
    )
    assert [e["seed"] for e in data["episodes"]] == list(import_demos.RECORD_SEEDS[:2])
    assert all(
        len(e["actions"]) == len(e["observations"]) >= 5 for e in data["episodes"]
    )
    assert report["consoleErrors"] == [] and report["offHost"] == []


def test_the_keys_drive_the_pusher_and_are_recorded_as_clipped_commands(recorded):
    right, up = recorded["report"]["episodes"]
    assert right["after"][0] > right["before"][0] + 0.05 and math.isclose(
        right["after"][1], right["before"][1]
    )
    assert up["after"][1] > up["before"][1] + 0.05 and math.isclose(
        up["after"][0], up["before"][0]
    )
    first, second = recorded["data"]["episodes"]
    assert [1, 0] in first["actions"] and [0, 1] in second["actions"]
    assert all(
        -1 <= a <= 1
        for e in recorded["data"]["episodes"]
        for action in e["actions"]
        for a in action
    )


def test_on_a_390_px_touch_screen_a_held_finger_steers_the_pusher_while_recording(
    site_url,
):
    report = _browser("touch", f"{site_url}/{PAGE}")
    touch = report["touch"]
    moved = touch["after"][0] - touch["before"][0]
    assert (
        touch["steps"] >= 5
        and abs(moved) > 0.03
        and (moved > 0) == (touch["targetX"] > touch["before"][0])
    ), touch
    assert report["consoleErrors"] == []


def test_the_import_is_a_lerobot_dataset_of_the_observations_the_reader_saw(
    recorded, imported
):
    from curriculum.common.demos import load_demos

    columns = load_demos(imported["out"])
    episodes = recorded["data"]["episodes"]
    observations = np.array(
        [o for e in episodes for o in e["observations"]], dtype=np.float32
    )
    saw = np.concatenate(
        [columns["observation.state"], columns["observation.environment_state"]], axis=1
    )
    assert np.array_equal(saw, observations)
    assert np.array_equal(
        columns["action"],
        np.array([a for e in episodes for a in e["actions"]], dtype=np.float32),
    )
    assert sorted(set(columns["episode_index"].tolist())) == [0, 1]


def test_the_import_reports_the_replay_drift_of_each_episode(imported):
    lines = [
        line for line in imported["stdout"].splitlines() if line.startswith("episode ")
    ]
    assert len(lines) == 2 and all(
        "Python's replay drifts at most" in line for line in lines
    )


def test_bc_trains_on_the_imported_demos_and_exports_onnx(trained):
    assert trained.is_file() and trained.stat().st_size > 10_000


def test_the_page_runs_the_readers_policy_and_says_so(loaded):
    assert (
        loaded["loaded"]["policy"] == "reader"
        and "Running your policy: " in loaded["loaded"]["label"]
    )
    assert math.isclose(loaded["ran"]["time"], 1.0, abs_tol=1e-9)
    assert loaded["ran"]["after"] != loaded["ran"]["before"], (
        "the reader's policy never moved the pusher"
    )


def test_a_wrong_file_gets_a_message_and_the_running_policy_keeps_running(loaded):
    assert (
        "is not a policy this page can run" in loaded["bad"]["label"]
        and loaded["bad"]["policy"] == "reader"
    )
    assert (
        loaded["back"]["policy"] == "reference"
        and "chapter's policy" in loaded["back"]["label"]
    )
    assert loaded["consoleErrors"] == []


# ---- the importer's bad input --------------------------------------------------------


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    """A valid file of two short expert episodes, as the page would write it."""
    from curriculum.common.envs.pusht import import_demos
    from curriculum.common.envs.pusht.pusht_env import PushTEnv
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert

    env, expert, episodes = PushTEnv(), ScriptedExpert(), []
    for seed in import_demos.RECORD_SEEDS[:2]:
        obs, done = env.reset(seed), False
        expert.reset()
        start, observations, actions = [*env.block_pose(), *env.pusher_xy()], [], []
        while not done and len(actions) < 8:
            action = np.clip(expert.act(obs), -1, 1)
            observations.append([float(v) for v in obs])
            actions.append([float(v) for v in action])
            obs, _, done, info = env.step(action)
        episodes.append(
            {
                "seed": seed,
                "start": start,
                "observations": observations,
                "actions": actions,
                "success": info["success"],
                "final_coverage": info["coverage"],
            }
        )
    return {
        "schema": import_demos.SCHEMA,
        "version": import_demos.VERSION,
        "control_hz": PushTEnv.CONTROL_HZ,
        "obs_layout": list(PushTEnv.OBS_LAYOUT),
        "act_layout": list(PushTEnv.ACT_LAYOUT),
        "episodes": episodes,
    }


def _set(data, path, value):
    *parents, last = path
    for key in parents:
        data = data[key]
    if value is _DELETE:
        del data[last]
    else:
        data[last] = value


_DELETE = object()
BAD = [
    (("version",), 3, "schema version 3; this importer reads versions 1, 2"),
    (("schema",), "something/else", "not a zero2robot/pusht-demos file"),
    (("episodes",), [], "episodes: the file holds no episodes"),
    (("obs_layout",), ["pusher_x"], "obs_layout is"),
    (
        ("episodes", 1, "actions", 3),
        [1.5, 0.0],
        "episode 1: actions[3]: [1.5, 0.0] is outside [-1, 1]",
    ),
    (
        ("episodes", 0, "actions", 2, 0),
        "NaN",
        "episode 0: actions[2]: NaN is not a finite number",
    ),
    (("episodes", 0, "actions", 2), [0.1], "episode 0: actions[2]: expected 2 numbers"),
    (
        ("episodes", 1, "observations", 0),
        [0.0] * 9,
        "episode 1: observations[0]: expected 10 numbers",
    ),
    (
        ("episodes", 0, "observations"),
        _DELETE,
        "episode 0: observations: expected a non-empty list",
    ),
    (("episodes", 1, "seed"), -3, "episode 1: seed: -3 is not a reset seed"),
    (
        ("episodes", 0, "start"),
        [0.0, 0.0, 0.0, 0.3, 0.3],
        "episode 0: start: it is not the start reset seed",
    ),
]


@pytest.mark.parametrize("path, value, message", BAD, ids=[b[2][:40] for b in BAD])
def test_bad_demo_files_are_one_line_naming_the_episode_and_field_and_write_nothing(
    valid, tmp_path, path, value, message
):
    data = json.loads(json.dumps(valid))
    _set(data, path, value)
    # JSON as JavaScript would never write it, but a file might hold
    text = json.dumps(data).replace('"NaN"', "NaN")
    (tmp_path / "demos.json").write_text(text)
    done = subprocess.run(
        [
            sys.executable,
            str(IMPORT),
            str(tmp_path / "demos.json"),
            "--out",
            str(tmp_path / "out"),
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env=ENV,
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1 and message in lines[0], done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "out").exists()


def test_a_file_that_is_not_json_names_its_line(tmp_path):
    (tmp_path / "demos.json").write_text('{"schema":\n  nope}')
    done = subprocess.run(
        [
            sys.executable,
            str(IMPORT),
            str(tmp_path / "demos.json"),
            "--out",
            str(tmp_path / "out"),
        ],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env=ENV,
    )
    assert (
        done.returncode != 0
        and "demos.json:2: not valid JSON" in done.stderr
        and not (tmp_path / "out").exists()
    )


def test_an_existing_out_is_refused_without_force_and_ours_is_replaced_with_it(
    valid, tmp_path
):
    (tmp_path / "demos.json").write_text(json.dumps(valid))
    command = [
        sys.executable,
        str(IMPORT),
        str(tmp_path / "demos.json"),
        "--out",
        str(tmp_path / "out"),
    ]
    first = subprocess.run(
        command, cwd=REPO_ROOT, capture_output=True, text=True, timeout=300, env=ENV
    )
    assert first.returncode == 0, first.stderr
    again = subprocess.run(
        command, cwd=REPO_ROOT, capture_output=True, text=True, timeout=300, env=ENV
    )
    assert (
        again.returncode == 2
        and "already holds a dataset; pass --force" in again.stderr
    )
    forced = subprocess.run(
        [*command, "--force"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env=ENV,
    )
    assert forced.returncode == 0, forced.stderr
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "mine.txt").write_text("keep me")
    refused = subprocess.run(
        [*command[:-1], str(notes), "--force"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        env=ENV,
    )
    assert refused.returncode == 2 and (notes / "mine.txt").read_text() == "keep me"
