"""regression.py (chapter 1.3's regression arms): bc.py and chunking.py run unchanged,
their exported policies regraded by chunks.receding_rollout, and refused when the two
gradings disagree."""

import subprocess
import sys

import pytest
from helpers import REPO_ROOT, leftovers, metrics
from helpers import run_script as run

REGRESSION = "curriculum/phase1_imitation/ch1.3_diffusion/regression.py"


@pytest.mark.slow
@pytest.mark.parametrize("program", ["bc", "chunking"])
def test_the_regraded_episodes_are_the_programs_own_plus_the_shared_figures(
    tmp_path, program
):
    out = tmp_path / program
    proc = run(REGRESSION, "--program", program, "--smoke", "--out", out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    m, own = metrics(out), metrics(out / "run")
    assert m["program"] == program and m["data"] == "smoke"
    assert len(m["episodes"]) == own["eval_episodes"] == len(own["episodes"])
    for regraded, first in zip(m["episodes"], own["episodes"], strict=True):
        assert {key: regraded[key] for key in first} == first
        assert {"max_coverage", "winding_turns", "no_progress_share"} <= set(regraded)
    assert m["n_action_steps"] == own.get("n_action_steps", 1)
    assert sum(side["episodes"] for side in m["sides"].values()) == len(m["episodes"])
    assert m["successes"] == own["successes"]


# regression.py with one start graded otherwise than the program graded it
DISAGREEING = """
import importlib.util, sys
spec = importlib.util.spec_from_file_location("regression", sys.argv[1])
module = importlib.util.module_from_spec(spec)
spec.loader.exec_module(module)
real = module.receding_rollout


def off_by_one(*args):
    records, trace, plans = real(*args)
    records[1]["success"] = not records[1]["success"]
    return records, trace, plans


module.receding_rollout = off_by_one
module.main(sys.argv[2:])
"""


@pytest.mark.slow
def test_a_regrading_that_disagrees_saves_nothing(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            DISAGREEING,
            REGRESSION,
            "--program",
            "bc",
            "--smoke",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1] == (
        "error: the exported policy's rollouts disagree with bc.py's at starts "
        "[10001]; nothing saved"
    )
    assert not out.exists() and leftovers(tmp_path) == []


def test_a_missing_demo_folder_is_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "run"
    proc = run(REGRESSION, "--program", "bc", "--data", tmp_path / "none", "--out", out)
    assert proc.returncode != 0
    assert proc.stderr.strip().splitlines() == [
        f"error: --data {tmp_path / 'none'}: no such folder"
    ]
    assert not out.exists()


def test_an_unknown_program_is_refused_by_argparse(tmp_path):
    proc = run(REGRESSION, "--program", "act", "--out", tmp_path / "run")
    assert proc.returncode == 2 and "invalid choice: 'act'" in proc.stderr
    assert leftovers(tmp_path) == [] and not (tmp_path / "run").exists()
