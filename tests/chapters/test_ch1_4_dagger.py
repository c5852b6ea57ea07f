"""dagger.py (chapter 1.4), run as a learner runs it: `python .../dagger.py --smoke`.

The smoke runs are real (demos, training, labelled rollouts, evaluation, export); the
session starts them together and the tests share them. Iteration 0 must be chapter 1.1's
bc.py, bit for bit; the labels must be what the scripted expert does along the stored
episodes, replayed here with an expert of the test's own; the label count must be what
the dataset holds.
"""

import json
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from helpers import REPO_ROOT, metrics
from helpers import run_script as run

from curriculum.common import outputs

pytestmark = pytest.mark.slow  # each smoke run trains, rolls out and exports for real

DAGGER = "curriculum/phase1_imitation/ch1.4_dagger/dagger.py"
BC = "curriculum/phase1_imitation/ch1.1_bc/bc.py"
SMOKE_RUNS = {  # name -> (script, extra flags)
    "default": (DAGGER, []),
    "default_again": (DAGGER, []),
    "bc": (BC, ["--no-rerun"]),
    # the equal-label baseline: one iteration, the labels spent on more demos
    "more_demos": (DAGGER, ["--iterations", "1", "--extra_demo_labels", "300"]),
    "beta0": (DAGGER, ["--beta_decay", "0"]),
}


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """name -> (completed process, out folder), two at a time (two cores)."""
    base = tmp_path_factory.mktemp("dagger-smoke")

    def one(item):
        name, (script, flags) = item
        out = base / name
        return name, (run(script, "--smoke", *flags, "--out", out), out)

    with ThreadPoolExecutor(2) as pool:
        done = dict(pool.map(one, SMOKE_RUNS.items()))
    for name, (proc, _) in done.items():
        assert proc.returncode == 0, f"{name}: {proc.stderr[-2000:]}"
    return done


def dataset(out):
    with np.load(out / "dataset.npz") as stored:
        return {key: stored[key] for key in stored.files}


def test_two_smoke_runs_write_byte_identical_metrics(smoke):
    texts = {
        (smoke[n][1] / "metrics.json").read_bytes()
        for n in ("default", "default_again")
    }
    assert len(texts) == 1


def test_iteration_0_is_chapter_1_1s_bc_bit_for_bit(smoke):
    dagger, bc = metrics(smoke["default"][1]), metrics(smoke["bc"][1])
    first = dagger["iterations_run"][0]
    assert first["loss_curve"] == bc["loss_curve"]
    assert dagger["also"]["it0"]["episodes"] == bc["episodes"]
    assert first["beta"] == 1.0 and first["collected"] is None


def test_the_label_count_is_what_the_dataset_holds(smoke):
    for name in ("default", "more_demos", "beta0"):
        m, data = metrics(smoke[name][1]), dataset(smoke[name][1])
        assert m["labels"] == len(data["obs"]) == len(data["action"])
        demos = int((data["seed"] == -1).sum())  # the --data demos: no seed kept
        for entry in m["iterations_run"]:
            i = entry["iteration"]
            assert entry["labels"] == int((data["added"] <= i).sum())
            extra = m["extra_demo_labels"]
            assert entry["labels"] == demos + extra + i * m["labels_per_iteration"]
            assert entry["train_frames"] == int(
                ((data["added"] <= i) & ~data["val"]).sum()
            )
        assert m["labels"] == m["iterations_run"][-1]["labels"]


def test_the_beta_schedule_and_the_starts(smoke):
    m, data = metrics(smoke["default"][1]), dataset(smoke["default"][1])
    assert [e["beta"] for e in m["iterations_run"]] == [1.0, 0.5]
    collected = m["iterations_run"][1]["collected"]
    assert collected["first_seed"] == 50_000
    seeds = np.unique(data["seed"][data["added"] == 1])
    assert seeds.tolist() == list(range(50_000, 50_000 + collected["starts"]))
    # beta 0: the expert never drives, it only labels
    beta0 = metrics(smoke["beta0"][1])["iterations_run"][1]
    assert beta0["beta"] == 0.0 and beta0["collected"]["expert_steps"] == 0
    assert 0 < collected["expert_steps"] < m["labels_per_iteration"]


def replay_expert(observations):
    """A fresh scripted expert shown the episode's states in order: its actions."""
    from curriculum.common.envs.pusht import ScriptedExpert

    expert = ScriptedExpert()
    return np.stack([expert.act(o) for o in observations])


@pytest.mark.parametrize(
    "name, added", [("default", 1), ("beta0", 1), ("more_demos", 0)]
)
def test_the_labels_are_what_the_expert_does_along_each_episode(smoke, name, added):
    from curriculum.common.envs.pusht import PushTEnv

    data = dataset(smoke[name][1])
    rows = (data["added"] == added) & (data["seed"] >= 0)
    seeds = np.unique(data["seed"][rows])
    assert len(seeds) >= 1
    env = PushTEnv()
    for start in seeds[:3]:
        episode = np.flatnonzero(rows & (data["seed"] == start))
        assert np.all(np.diff(episode) == 1)  # stored in step order, together
        states = data["obs"][episode]
        # the first state is the start itself, straight from the environment
        np.testing.assert_array_equal(states[0], env.reset(seed=int(start)))
        np.testing.assert_array_equal(data["action"][episode], replay_expert(states))


def test_more_demos_are_the_demos_make_demos_would_write_next(smoke):
    m, data = metrics(smoke["more_demos"][1]), dataset(smoke["more_demos"][1])
    assert m["iterations"] == 1 and len(m["iterations_run"]) == 1
    extra = data["seed"] >= 0
    assert int(extra.sum()) == 300 and data["seed"][extra].min() == 500
    assert np.all(data["added"] == 0)  # all of it is iteration 0's: demos


def test_metrics_hold_the_summary_and_the_shift_figures(smoke):
    m = metrics(smoke["default"][1])
    for key in ("successes", "success_rate", "eval_episodes", "episodes"):
        assert key in m
    assert m["episodes"] == m["also"]["it1"]["episodes"]
    assert m["successes"] == sum(e["success"] for e in m["episodes"])
    assert len(m["episodes"]) == m["eval_episodes"] == 5
    spread = m["demo_spread"]
    assert 0 < spread["p50"] <= spread["p90"] <= spread["p95"]
    for entry in m["iterations_run"]:
        assert entry["states"] == sum(
            e["steps"] for e in m["also"][f"it{entry['iteration']}"]["episodes"]
        )
        assert 0 <= entry["off_demos"] <= 1
        assert entry["distance_p50"] <= entry["distance_p90"]
        assert entry["disagreement"] >= 0 and entry["disagreement_on_demos"] >= 0
    last = m["iterations_run"][-1]
    assert m["shift"] == {key: last[key] for key in m["shift"]}
    assert {"off_demos", "distance_p50", "disagreement"} <= set(m["shift"])
    assert m["parity_delta"] < 1e-4


BAD_FLAGS = [
    (["--iterations", "0"], "argument --iterations: must be > 0"),
    (["--iterations", "-1"], "argument --iterations: must be > 0"),
    (["--labels_per_iteration", "0"], "argument --labels_per_iteration: must be > 0"),
    (["--beta_decay", "1.5"], "argument --beta_decay: must be in [0, 1]"),
    (["--beta_decay", "-0.1"], "argument --beta_decay: must be in [0, 1]"),
    (["--beta_decay", "nan"], "argument --beta_decay: must be in [0, 1]"),
    (["--extra_demo_labels", "-1"], "argument --extra_demo_labels: must be >= 0"),
    (["--eval_episodes", "501"], "argument --eval_episodes: must be at most 500"),
    (["--epochs", "0"], "argument --epochs: must be > 0"),
    (["--seed", "-1"], "argument --seed: must be in [0, 2**62)"),
]

# Runs the script as __main__ once per argv in one fresh interpreter, and writes each
# run's (exit status, stderr) as JSON: torch and MuJoCo load once, not per run. Only
# for runs the script's argparse refuses, which exit before the script does anything.
RUN_EACH = """
import contextlib, io, json, runpy, sys
script, runs, report = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
done = []
for argv in runs:
    sys.argv, err, code = [script, *argv], io.StringIO(), 0
    with contextlib.redirect_stderr(err):
        try:
            runpy.run_path(script, run_name="__main__")
        except SystemExit as stop:
            code = stop.code if isinstance(stop.code, int) else 1
    done.append([code, err.getvalue()])
with open(report, "w") as file:
    json.dump(done, file)
"""


@pytest.fixture(scope="module")
def refused(tmp_path_factory):
    """{flags: (exit status, stderr, out)}: dagger.py run with each of BAD_FLAGS."""
    base = tmp_path_factory.mktemp("flags")
    # --data names no dataset: a flag wrongly accepted fails at the data in a second
    runs = [
        [*flags, "--out", str(base / str(i) / "run"), "--data", str(base / "none")]
        for i, (flags, _) in enumerate(BAD_FLAGS)
    ]
    report = base / "report.json"
    done = subprocess.run(
        [sys.executable, "-c", RUN_EACH, DAGGER, json.dumps(runs), report],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return {
        tuple(flags): (code, stderr, base / str(i))
        for i, ((flags, _), (code, stderr)) in enumerate(
            zip(BAD_FLAGS, json.loads(report.read_text()), strict=True)
        )
    }


@pytest.mark.parametrize(("flags", "message"), BAD_FLAGS)
def test_bad_flags_are_one_error_line_and_write_nothing(refused, flags, message):
    code, stderr, folder = refused[tuple(flags)]
    assert code == 2
    errors = [line for line in stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and message in errors[0], stderr
    assert not folder.exists()


def test_an_interrupted_run_leaves_the_previous_out_as_it_was(smoke, tmp_path):
    import shutil

    out = tmp_path / "run"
    shutil.copytree(smoke["default"][1], out)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    proc = subprocess.Popen(
        [sys.executable, DAGGER, "--smoke", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO_ROOT,
    )
    for line in proc.stdout:  # iteration 0 is done: the run is deep in its work
        if line.startswith("iteration 0:"):
            break
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode != 0 and "interrupted" in stderr, stderr
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert not outputs.staging_folders(out)
