"""Chapter 0.4's replay_session.py: a session's replay drift as a reference run's
metrics.json, and a session the import refuses refused the same way, nothing written.

The sessions are recorded by Python (tests/helpers.py's teleop_session) until the page's
own fixture lands; one of them is then edited to drift, so the figures can be seen to
move.
"""

import hashlib
import json

import pytest
from helpers import REPO_ROOT, run_script, teleop_session

SCRIPT = REPO_ROOT / "curriculum" / "phase0_foundations" / "ch0.4_teleop"
SCRIPT = SCRIPT / "replay_session.py"


@pytest.fixture(scope="module")
def session():
    from curriculum.common.envs.pusht import import_demos

    return teleop_session(import_demos.RECORD_SEEDS[:4])


def replayed(tmp_path, data) -> dict:
    (tmp_path / "session.json").write_text(json.dumps(data))
    done = run_script(
        SCRIPT, "--session", tmp_path / "session.json", "--out", tmp_path / "run"
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads((tmp_path / "run" / "metrics.json").read_text())


def test_a_session_recorded_by_python_replays_with_no_drift(session, tmp_path):
    from tools.consistency import metric_problems

    metrics = replayed(tmp_path, session)
    assert metric_problems(metrics) == []
    assert metrics["episodes"] == 4 and metrics["version"] == 2
    assert metrics["steps"] == sum(len(e["actions"]) for e in session["episodes"])
    for key in ("max", "median"):
        assert metrics[f"{key}_pusher_drift_m"] == metrics[f"{key}_block_drift_m"] == 0
    assert metrics["diverged_episodes"] == 0
    assert metrics["success_agreement_share"] == 1.0
    assert [r["seed"] for r in metrics["per_episode"]] == [30000, 30001, 30002, 30003]
    assert metrics["model_sha256"] == session["model_sha256"]


def test_drift_and_a_success_the_replay_does_not_reach_move_the_figures(
    session, tmp_path
):
    data = json.loads(json.dumps(session))
    # the block the reader saw was 2 mm off from step 3 on, in episode 2
    for observation in data["episodes"][2]["observations"][3:]:
        observation[2] += 2e-3
    data["episodes"][0]["success"] = not data["episodes"][0]["success"]
    metrics = replayed(tmp_path, data)
    assert abs(metrics["max_block_drift_m"] - 2e-3) < 1e-6
    assert metrics["median_block_drift_m"] == 0.0  # 3 of the 4 episodes do not drift
    assert metrics["max_pusher_drift_m"] == 0.0
    assert metrics["diverged_episodes"] == 1
    assert metrics["per_episode"][2]["first_step_beyond_1e-6"] == 3
    assert metrics["success_agreement_share"] == 0.75


def test_a_session_the_import_refuses_is_refused_in_one_line_nothing_written(
    session, tmp_path
):
    data = json.loads(json.dumps(session))
    data["model_sha256"] = "f" * 64
    (tmp_path / "session.json").write_text(json.dumps(data))
    done = run_script(
        SCRIPT, "--session", tmp_path / "session.json", "--out", tmp_path / "run"
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1, done.stderr[-3000:]
    assert "model_sha256: recorded on another model version" in lines[0], lines[0]
    assert lines[0].endswith("nothing written") and not (tmp_path / "run").exists()


def test_the_committed_replay_is_of_the_committed_session():
    # provenance fingerprints the script, not a file named in its flags: this does
    committed = json.loads(
        (REPO_ROOT / "results" / "ch0.4-teleop" / "replay" / "metrics.json").read_text()
    )
    fixture = (REPO_ROOT / "tests" / "fixtures" / "teleop-session.json").read_bytes()
    assert committed["session_sha256"] == hashlib.sha256(fixture).hexdigest(), (
        "tests/fixtures/teleop-session.json changed: rerun "
        "`python -m tools results --chapter ch0.4-teleop --run replay`"
    )


@pytest.mark.slow
def test_the_session_recorded_in_chromium_becomes_a_dataset_bc_py_trains_on(tmp_path):
    fixture = REPO_ROOT / "tests" / "fixtures" / "teleop-session.json"
    data, run = tmp_path / "my-demos", tmp_path / "my-bc"
    imported = run_script(
        "curriculum/common/envs/pusht/import_demos.py", fixture, "--out", data
    )
    assert imported.returncode == 0, imported.stderr[-2000:]
    session = json.loads(fixture.read_text())
    info = json.loads((data / "meta" / "info.json").read_text())
    assert info["total_episodes"] == len(session["episodes"])
    assert info["total_frames"] == sum(len(e["actions"]) for e in session["episodes"])
    trained = run_script(
        "curriculum/phase1_imitation/ch1.1_bc/bc.py",
        "--data",
        data,
        "--out",
        run,
        "--epochs",
        "2",
        "--eval_episodes",
        "2",
        "--device",
        "cpu",
        "--no-rerun",
    )
    assert trained.returncode == 0, trained.stderr[-2000:]
    assert (
        run / "bc_policy.onnx"
    ).is_file()  # what the page's "Run your own policy" loads
    assert json.loads((run / "metrics.json").read_text())["eval_episodes"] == 2
