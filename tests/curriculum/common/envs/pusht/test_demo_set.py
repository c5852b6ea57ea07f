"""demo_set.py: `make demos` as a reference run, a dataset plus a metrics.json that
agrees."""

import json
import subprocess
import sys

import numpy as np
from helpers import REPO_ROOT

SCRIPT = "curriculum/common/envs/pusht/demo_set.py"


def run(*args):
    return subprocess.run(
        [sys.executable, SCRIPT, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )


def test_it_writes_the_dataset_and_metrics_that_describe_it(tmp_path):
    from curriculum.common.demos import load_demos

    done = run("--episodes", "3", "--seed", "1", "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr[-2000:]
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    episodes = load_demos(tmp_path / "out" / "pusht-demos")["episode_index"]
    lengths = np.unique(episodes, return_counts=True)[1]
    assert (metrics["episodes"], metrics["frames"], metrics["seed"]) == (
        len(lengths),
        len(episodes),
        1,
    )
    assert (metrics["shortest_episode"], metrics["longest_episode"]) == (
        lengths.min(),
        lengths.max(),
    )
    assert 1 <= metrics["episodes"] <= 3 and "seconds" not in metrics  # no wall clock


def test_a_folder_holding_a_dataset_is_refused_in_one_line_and_kept(tmp_path):
    out = tmp_path / "out"
    assert run("--episodes", "2", "--out", out).returncode == 0
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    done = run("--episodes", "2", "--out", out)
    assert done.returncode != 0
    last = done.stderr.strip().splitlines()[-1]
    assert "error: --out" in last and "already holds a dataset" in last
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
