"""grade_policy.py: the exported ONNX policy (what the playground loads) and the
scripted expert graded on the held-out starts by the shared rollout, run as a learner
runs it, on the committed policies; bad input one line and nothing written."""

import json
import subprocess
import sys

import pytest
from helpers import REPO_ROOT

SCRIPT = "curriculum/common/grade_policy.py"
BC_ONNX = "results/ch1.1-bc/default/bc_policy.onnx"
CHUNK_ONNX = "results/ch1.2-chunking/default/chunk_policy.onnx"


def grade(*args):
    return subprocess.run(
        [sys.executable, SCRIPT, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=300,
    )


@pytest.mark.parametrize(
    ("policy", "steps"), [(BC_ONNX, 1), (CHUNK_ONNX, 2)], ids=["v1", "v2"]
)
def test_an_exported_policy_is_graded_with_gym_pushts_figures(tmp_path, policy, steps):
    result = grade("--policy", policy, "--eval_episodes", "4", "--out", tmp_path / "g")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "g" / "metrics.json").read_text())
    assert metrics["n_action_steps"] == steps  # a chunk file says how it is run
    assert [e["seed"] for e in metrics["episodes"]] == [10000, 10001, 10002, 10003]
    for episode in metrics["episodes"]:
        assert 0 <= episode["final_coverage"] <= episode["max_coverage"] <= 1
    assert metrics["successes"] == sum(e["success"] for e in metrics["episodes"])
    clipped = [min(e["max_coverage"] / 0.95, 1) for e in metrics["episodes"]]
    assert metrics["gym_pusht_score"] == pytest.approx(sum(clipped) / 4, abs=1e-6)
    assert "solved" in result.stdout and "gym-pusht" in result.stdout
    split = metrics["by_outcome"]
    assert split["solved"]["episodes"] + split["failed"]["episodes"] == 4
    for group, solved in (("solved", True), ("failed", False)):
        shares = [
            e["reversal_share"] for e in metrics["episodes"] if e["success"] == solved
        ]
        mean = split[group]["mean_reversal_share"]
        expected = (
            pytest.approx(sum(shares) / len(shares), abs=1e-6) if shares else None
        )
        assert mean == expected


def test_the_expert_graded_here_is_the_expert_its_own_evaluation_measured(tmp_path):
    result = grade("--expert", "--eval_episodes", "6", "--out", tmp_path / "g")
    assert result.returncode == 0, result.stderr
    graded = json.loads((tmp_path / "g" / "metrics.json").read_text())["episodes"]
    committed = json.loads(
        (REPO_ROOT / "results/ch1.1-bc/expert-eval/metrics.json").read_text()
    )["episodes"][:6]
    for mine, theirs in zip(graded, committed, strict=True):
        assert {k: mine[k] for k in ("seed", "success", "steps")} == {
            k: theirs[k] for k in ("seed", "success", "steps")
        }


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--policy", "nowhere.onnx"], "error: --policy nowhere.onnx: no such file"),
        (["--policy", "README.md"], "error: --policy README.md: not an ONNX policy"),
        ([], "one of the arguments --policy --expert is required"),
        (["--expert", "--eval_episodes", "0"], "--eval_episodes"),
    ],
    ids=["missing", "not-onnx", "neither", "no-starts"],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, args, message):
    result = grade(*args, "--out", tmp_path / "g")
    assert result.returncode != 0
    assert message in result.stderr.strip().splitlines()[-1]
    assert list(tmp_path.iterdir()) == []  # no folder, no staging left
