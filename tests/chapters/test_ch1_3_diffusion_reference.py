"""diffusion_reference.py (chapter 1.3's LeRobot diffusion reference), run as a learner
runs it.

The smoke runs are real: gen_demos makes 6 demos, `lerobot-train
--policy.type=diffusion` trains a few CPU steps offline, and the saved policy is rolled
out through LeRobot's own pre- and post-processors by chunks.receding_rollout on the
first held-out starts, graded as every chapter 1.3 arm is. Bad input is refused in one
line before any training, and leaves nothing behind.
"""

import json
import subprocess
import sys

import pytest
from helpers import REPO_ROOT

SCRIPT = "curriculum/phase1_imitation/ch1.3_diffusion/diffusion_reference.py"
# a committed chapter 1.3 arm: the episodes and the graded summary every arm reports
ARM = REPO_ROOT / "results" / "ch1.3-diffusion" / "bc" / "metrics.json"
OWN_KEYS = {
    "policy",
    "lerobot_version",
    "parameters",
    "logged_loss",
    "samples_seen",
    "steps",
    "batch_size",
    "lr",
    "down_dims",
    "horizon",
    "chunk_size",
    "n_action_steps",
    "num_inference_steps",
    "denoising_steps",
    "num_workers",
    "seed",
    "eval_episodes",
    "device",
    "smoke",
    "data",
}


def diffusion_reference(*args, timeout=900):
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
    base = tmp_path_factory.mktemp("diffusion")
    runs = {}
    for name in ("first", "second"):
        result = diffusion_reference("--smoke", "--out", base / name)
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
        runs[name] = (base / name, result)
    return runs


@pytest.mark.slow
def test_smoke_trains_lerobot_diffusion_and_writes_the_arms_schema(smoke_runs):
    from curriculum.common.chunks import graded
    from curriculum.common.evaluation import held_out_seeds

    out, result = smoke_runs["first"]
    metrics = json.loads((out / "metrics.json").read_text())
    arm = json.loads(ARM.read_text())
    assert OWN_KEYS <= set(metrics)
    assert "train_seconds" not in metrics  # timing is stdout only
    assert metrics["policy"] == "lerobot diffusion" and metrics["smoke"] is True
    assert metrics["steps"] == 4 and metrics["samples_seen"] == 4 * 8
    assert metrics["parameters"] > 0 and len(metrics["logged_loss"]) == 4
    assert [e["seed"] for e in metrics["episodes"]] == held_out_seeds(5)
    for episode in metrics["episodes"]:  # the other arms' per-episode schema
        assert set(episode) == set(arm["episodes"][0])
        assert 1 <= episode["steps"] <= 200 and 0 <= episode["stall_share"] <= 1
    # the summary is chunks.graded's, as for every arm
    summary = graded(metrics["episodes"])
    assert set(summary) == set(graded(arm["episodes"])) and set(summary) <= set(arm)
    assert {key: metrics[key] for key in summary} == summary
    assert metrics["successes"] == sum(e["success"] for e in metrics["episodes"])
    # the saved policy is LeRobot's own, with its processors; the trainer's scratch is
    # gone
    policy = out / "policy"
    config = json.loads((policy / "config.json").read_text())
    assert config["type"] == "diffusion" and config["n_obs_steps"] == 1
    assert config["horizon"] == 8 and config["n_action_steps"] == 4
    assert config["noise_scheduler_type"] == "DDIM"
    assert config["num_inference_steps"] == 10
    assert (policy / "model.safetensors").is_file()
    assert not (out / "train").exists()
    assert "train: 4 steps in" in result.stdout and "eval: " in result.stdout


@pytest.mark.slow
def test_every_input_is_normalized_the_scene_too(smoke_runs):
    out, _ = smoke_runs["first"]
    preprocessor = json.loads((out / "policy" / "policy_preprocessor.json").read_text())
    (normalizer,) = [
        step["config"]
        for step in preprocessor["steps"]
        if step["registry_name"] == "normalizer_processor"
    ]
    features = normalizer["features"]
    assert features["observation.environment_state"]["type"] == "ENV"
    assert features["observation.state"]["type"] == "STATE"
    for kind in ("ENV", "STATE", "ACTION"):
        assert normalizer["norm_map"][kind] == "MIN_MAX"


@pytest.mark.slow
def test_two_smoke_runs_write_byte_identical_metrics(smoke_runs):
    first, second = (
        smoke_runs[name][0] / "metrics.json" for name in ("first", "second")
    )
    assert first.read_bytes() == second.read_bytes()


@pytest.mark.slow  # a fresh diffusion_reference.py run (torch, LeRobot: seconds)
def test_missing_dataset_is_one_line_and_leaves_nothing(tmp_path):
    result = diffusion_reference(
        "--data", tmp_path / "nowhere", "--out", tmp_path / "run"
    )
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no dataset at"), (
        result.stderr
    )
    assert [p.name for p in tmp_path.iterdir()] == []  # no run, no staging folder


@pytest.mark.slow  # a fresh diffusion_reference.py run
def test_dataset_without_the_features_is_one_line(tmp_path):
    data = tmp_path / "demos"
    (data / "meta").mkdir(parents=True)
    features = {
        "observation.state": {"dtype": "float32", "shape": [10], "names": None},
        "action": {"dtype": "float32", "shape": [2], "names": None},
    }
    (data / "meta" / "info.json").write_text(json.dumps({"features": features}))
    result = diffusion_reference("--data", data, "--out", tmp_path / "run")
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "feature 'observation.state' has shape (10,)" in lines[0]
    assert not (tmp_path / "run").exists()


BAD_FLAGS = [
    (["--eval_episodes", "501"], "argument --eval_episodes: at most 500"),
    (["--eval_episodes", "0"], "argument --eval_episodes: must be > 0"),
    (
        ["--horizon", "8", "--n_action_steps", "9"],
        "argument --n_action_steps: at most --horizon (8)",
    ),
    (
        ["--horizon", "6"],
        "argument --horizon: must be a multiple of 2**len(--down_dims) = 4",
    ),
    (
        ["--horizon", "8", "--down_dims", "32", "64", "128", "256"],
        "argument --horizon: must be a multiple of 2**len(--down_dims) = 16",
    ),
    (["--steps", "0"], "argument --steps: must be > 0"),
    (["--seed", "-1"], "argument --seed: must be in [0, 2**32)"),
    (["--seed", str(2**32)], "argument --seed: must be in [0, 2**32)"),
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
    """{flags: (exit status, stderr, out)}: diffusion_reference.py run with each of
    BAD_FLAGS."""
    base = tmp_path_factory.mktemp("flags")
    # --data names no dataset: a flag the script wrongly accepted fails in a second at
    # the data, instead of training in this interpreter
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
    assert not out.exists() and not out.parent.exists()


@pytest.mark.slow  # a fresh diffusion_reference.py run
def test_out_that_is_not_ours_is_refused_and_kept(tmp_path):
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "mine.txt").write_text("keep me")
    result = diffusion_reference("--smoke", "--out", notes)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "refusing to replace it" in lines[0], result.stderr
    assert (notes / "mine.txt").read_text() == "keep me"
