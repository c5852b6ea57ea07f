"""act_reference.py (chapter 1.2's LeRobot ACT reference), run as a learner runs it.

The smoke runs are real: gen_demos makes 6 demos, `lerobot-train --policy.type=act`
trains a few CPU steps offline, and the saved policy is rolled out through LeRobot's own
pre- and post-processors on the first held-out starts. Bad input is refused in one line
before any training, and leaves nothing behind.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT

SCRIPT = "curriculum/phase1_imitation/ch1.2_chunking/act_reference.py"
EPISODE_KEYS = {
    "seed",
    "start_distance",
    "success",
    "steps",
    "final_pos_err",
    "final_coverage",
    "episode_return",
    "stall_share",
    "max_coverage",  # the shared grader's (chunks.receding_rollout) measures
    "no_progress_share",
    "reversal_share",
    "pusher_path_m",
    "pusher_net_m",
    "winding_turns",
}
TOP_KEYS = {
    "successes",
    "success_rate",
    "mean_stall_share",
    "mean_final_coverage",
    "mean_episode_return",
    "episodes",
    "steps",
    "chunk_size",
    "n_action_steps",
    "dim_model",
    "parameters",
    "gym_pusht_score",
    "gym_pusht_successes",
    "stall_split",
    "normalization_mapping",
    "samples_seen",
}


def act_reference(*args, timeout=600):
    return subprocess.run(
        [sys.executable, SCRIPT, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """Two smoke runs of seed 0 into two folders (a few lerobot-train steps each)."""
    base = tmp_path_factory.mktemp("act")
    runs = {}
    for name in ("first", "second"):
        result = act_reference("--smoke", "--out", base / name)
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
        runs[name] = (base / name, result)
    return runs


@pytest.mark.slow
def test_smoke_trains_lerobot_act_and_writes_the_chapter_schema(smoke_runs):
    from curriculum.common.evaluation import held_out_seeds

    out, result = smoke_runs["first"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert TOP_KEYS <= set(metrics)
    # timing is stdout only: metrics repeat bit for bit
    assert "train_seconds" not in metrics
    assert metrics["steps"] == 4 and metrics["smoke"] is True
    assert metrics["parameters"] > 0 and len(metrics["logged_loss"]) == 4
    assert [e["seed"] for e in metrics["episodes"]] == held_out_seeds(5)
    for episode in metrics["episodes"]:
        assert set(episode) == EPISODE_KEYS
        assert 1 <= episode["steps"] <= 200 and 0 <= episode["stall_share"] <= 1
    assert metrics["successes"] == sum(e["success"] for e in metrics["episodes"])
    assert metrics["success_rate"] == metrics["successes"] / 5
    # the saved policy is LeRobot's own, with its processors, and the trainer's scratch
    # is gone
    config = json.loads((out / "policy" / "config.json").read_text())
    assert config["type"] == "act" and config["chunk_size"] == 8
    assert config["n_action_steps"] == 4 and config["use_vae"] is True
    # the scene (ENV: 8 of the 10 inputs) is normalized like the rest
    assert config["normalization_mapping"]["ENV"] == "MEAN_STD"
    assert metrics["normalization_mapping"]["ENV"] == "MEAN_STD"
    assert metrics["samples_seen"] == 4 * 8
    assert (out / "policy" / "model.safetensors").is_file()
    assert not (out / "train").exists()
    assert "train: 4 steps in" in result.stdout and "eval: " in result.stdout


@pytest.mark.slow
def test_the_planner_normalizes_the_scene_and_refuses_an_input_out_of_range(smoke_runs):

    from curriculum.common import lerobot_reference
    from curriculum.common.envs.pusht import PushTBatch

    out, _ = smoke_runs["first"]
    plan = lerobot_reference.planner(*lerobot_reference.load(out / "policy", "cpu")[:3])
    obs = PushTBatch().reset([10000, 10001])
    assert plan(obs).shape == (2, 8, 2)
    # the fixed target pose has zero spread and normalizes to exactly 0; nothing else
    # is far from the demos' range
    assert 0 < plan.largest < 10
    far = obs.copy()
    far[:, 2] = 1e6  # a block a thousand kilometres away
    with pytest.raises(ValueError, match="a normalized observation reached"):
        plan(far)


@pytest.mark.slow
def test_two_smoke_runs_write_byte_identical_metrics(smoke_runs):
    first, second = (
        smoke_runs[name][0] / "metrics.json" for name in ("first", "second")
    )
    assert first.read_bytes() == second.read_bytes()


# each a fresh act_reference.py run (torch, LeRobot: seconds of imports); the edit loop
# keeps the refused flags below, all in one fresh interpreter
@pytest.mark.slow
def test_missing_dataset_is_one_line_and_leaves_nothing(tmp_path):
    result = act_reference("--data", tmp_path / "nowhere", "--out", tmp_path / "run")
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no dataset at"), (
        result.stderr
    )
    assert not (tmp_path / "run").exists()
    assert [p.name for p in tmp_path.iterdir()] == []  # no staging folder left either


@pytest.mark.slow  # a fresh act_reference.py run
def test_dataset_without_the_features_is_one_line(tmp_path):
    data = tmp_path / "demos"
    (data / "meta").mkdir(parents=True)
    features = {
        "observation.state": {"dtype": "float32", "shape": [10], "names": None},
        "action": {"dtype": "float32", "shape": [2], "names": None},
    }
    (data / "meta" / "info.json").write_text(json.dumps({"features": features}))
    result = act_reference("--data", data, "--out", tmp_path / "run")
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "feature 'observation.state' has shape (10,)" in lines[0]
    assert not (tmp_path / "run").exists()


BAD_FLAGS = [
    (["--eval_episodes", "501"], "argument --eval_episodes: at most 500"),
    (["--eval_episodes", "0"], "argument --eval_episodes: must be > 0"),
    (
        ["--chunk_size", "8", "--n_action_steps", "9"],
        "argument --n_action_steps: at most --chunk_size (8)",
    ),
    (["--steps", "0"], "argument --steps: must be > 0"),
    (["--dim_model", "100"], "argument --dim_model: must be a multiple of 8"),
    (["--seed", "-1"], "argument --seed: must be in [0, 2**32)"),
    (["--num_workers", "-1"], "argument --num_workers: must be >= 0"),
]

# Runs the script as __main__ once per argv in one fresh interpreter, and writes each
# run's (exit status, stderr) as JSON: the script's imports (torch, MuJoCo) load once,
# not per run. Only for runs the script's argparse refuses, which exit before the script
# does anything.
RUN_EACH = """
import contextlib, io, json, runpy, sys
script, runs, report = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
done = []
for argv in runs:
    sys.argv, err, code = [script, *argv], io.StringIO(), 0
    with contextlib.redirect_stderr(err):
        try:
            runpy.run_path(script, run_name="__main__")
        except SystemExit as stop:  # as the interpreter ends on sys.exit(ARG)
            code = stop.code if isinstance(stop.code, int | None) else 1
            if code == 1 and not isinstance(stop.code, int):
                print(stop.code, file=err)
            code = code or 0
    done.append([code, err.getvalue()])
with open(report, "w") as file:
    json.dump(done, file)
"""


@pytest.fixture(scope="module")
def refused(tmp_path_factory):
    """{flags: (exit status, stderr, out)}: act_reference.py run with each of
    BAD_FLAGS."""
    base = tmp_path_factory.mktemp("flags")
    # --data names no dataset: a flag the script wrongly accepted fails in a second at
    # the data, instead of training in this interpreter (the flags are refused before
    # it)
    runs = [
        [*flags, "--out", str(base / str(i) / "run"), "--data", str(base / "none")]
        for i, (flags, _) in enumerate(BAD_FLAGS)
    ]
    report = base / "report.json"
    done = subprocess.run(
        [sys.executable, "-c", RUN_EACH, SCRIPT, json.dumps(runs), report],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return {
        tuple(flags): (code, stderr, base / str(i) / "run")
        for i, ((flags, _), (code, stderr)) in enumerate(
            zip(BAD_FLAGS, json.loads(report.read_text()), strict=True)
        )
    }


@pytest.mark.parametrize(("flags", "message"), BAD_FLAGS)
def test_bad_flags_are_one_error_line(refused, flags, message):
    code, stderr, out = refused[tuple(flags)]
    assert code == 2
    errors = [line for line in stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and message in errors[0], stderr
    assert not out.exists()


@pytest.mark.slow  # a fresh act_reference.py run
def test_out_that_is_not_ours_is_refused_and_kept(tmp_path):
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "mine.txt").write_text("keep me")
    result = act_reference("--smoke", "--out", notes)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "refusing to replace it" in lines[0], result.stderr
    assert (notes / "mine.txt").read_text() == "keep me"


def lerobot_trainers(marker: str) -> list[int]:
    """Pids of live lerobot-train processes whose command line holds ``marker``."""
    found = []
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            line = (proc / "cmdline").read_bytes().decode(errors="replace")
            zombie = "zombie" in (proc / "status").read_text().lower()
        except OSError:
            continue  # gone meanwhile
        if "lerobot_train" in line and marker in line and not zombie:
            found.append(int(proc.name))
    return found


@pytest.mark.slow
def test_sigterm_mid_training_stops_the_trainer_and_leaves_nothing(tmp_path):
    from curriculum.common.envs.pusht import gen_demos

    demos = tmp_path / "demos"
    gen_demos.main(
        ["--episodes", "3", "--seed", "0", "--out", str(demos), "--no-video"]
    )
    out = tmp_path / "run"
    run = subprocess.Popen(
        [
            sys.executable,
            SCRIPT,
            "--data",
            demos,
            "--out",
            out,
            "--steps",
            "2000",
            "--batch_size",
            "4",
            "--dim_model",
            "32",
            "--dim_feedforward",
            "64",
            "--device",
            "cpu",
        ],
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    for line in run.stdout:  # its first loss line: lerobot-train is running
        if line.lstrip().startswith("step:"):
            break
    assert lerobot_trainers(str(demos)), "no lerobot-train process while training"
    run.terminate()
    _, stderr = run.communicate(timeout=60)
    assert run.returncode != 0 and "interrupted" in stderr, stderr
    assert [p.name for p in tmp_path.iterdir()] == ["demos"]  # no run, no staging left
    assert lerobot_trainers(str(demos)) == []  # the trainer went with it


@pytest.mark.slow
def test_a_diverging_loss_stops_the_run_in_one_line_and_saves_nothing(tmp_path):
    result = act_reference("--smoke", "--lr", "1e30", "--out", tmp_path / "run")
    assert result.returncode == 1
    last = result.stderr.strip().splitlines()[-1]  # above it: gen_demos' progress bar
    assert re.fullmatch(
        r"error: lerobot-train's loss became nan by step \d+ .*nothing saved", last
    )
    assert [p.name for p in tmp_path.iterdir()] == []
