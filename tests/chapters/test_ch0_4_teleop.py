"""habits.py (chapter 0.4), run as a learner runs it, and its simulated operator's
habits.

The smoke runs are real (demos recorded through the habit, bc.py trained on them, the
policy regraded on the held-out starts); the habits are checked on real PushTEnv
episodes against what each declares it does to the expert's commands.
"""

import json
import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from helpers import REPO_ROOT, metrics
from helpers import run_script as run

HABITS = "curriculum/phase0_foundations/ch0.4_teleop/habits.py"


def operator_class():
    """habits.py's Operator, from its own region (the script runs on import)."""
    from curriculum.common.envs.pusht import ScriptedExpert  # MuJoCo: not at collection

    text = (REPO_ROOT / HABITS).read_text()
    start = re.search(r"^# %% habits\.py#operator\b.*\n", text, re.M).end()
    end = text.find("\n# %% ", start)
    namespace = {"np": np, "ScriptedExpert": ScriptedExpert}
    exec(text[start:end], namespace)
    return namespace["Operator"]


def episode(habit, strength, seed=0, draws=0):
    """(what the expert wanted, what the operator sent, whether it was pushing) per
    step of one episode from reset seed `seed`."""
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert

    operator = operator_class()(habit, strength, np.random.default_rng(draws))
    env, done, rows = PushTEnv(), False, []
    obs = env.reset(seed=seed)
    operator.reset()
    while not done:
        shadow = ScriptedExpert()  # what the expert wants now, from its current phase
        shadow.pushing = operator.expert.pushing
        wanted = shadow.act(obs)
        sent = operator.act(obs)
        rows.append((wanted, sent, operator.expert.pushing))
        obs, _, done, _ = env.step(sent)
    wanted, sent, pushing = map(np.array, zip(*rows, strict=True))
    return wanted, sent, pushing


def test_no_habit_sends_the_expert_s_commands():
    wanted, sent, _ = episode("none", 0.0)
    np.testing.assert_array_equal(wanted, sent)


def test_pause_holds_still_for_strength_steps_each_time_a_push_begins():
    wanted, sent, pushing = episode("pause", 3)
    begins = np.flatnonzero(pushing & ~np.concatenate([[False], pushing[:-1]]))
    assert len(begins) >= 1
    for step in begins:
        np.testing.assert_array_equal(sent[step : step + 3], 0.0)
    moving = np.ones(len(sent), dtype=bool)
    for step in begins:
        moving[step : step + 3] = False
    np.testing.assert_array_equal(sent[moving], wanted[moving])


def test_lag_carries_strength_of_the_last_command():
    wanted, sent, _ = episode("lag", 0.5)
    previous = np.vstack([np.zeros((1, 2)), sent[:-1]])
    expected = np.clip(0.5 * previous + 0.5 * wanted, -1, 1)
    np.testing.assert_allclose(sent, expected, atol=1e-6)


def test_hold_updates_only_every_strength_steps():
    wanted, sent, _ = episode("hold", 2)
    np.testing.assert_array_equal(sent[0::2], wanted[0::2])
    np.testing.assert_array_equal(sent[1::2], sent[0::2][: len(sent[1::2])])


def test_noise_is_drawn_from_the_demo_seed_and_differs_from_the_expert():
    wanted, sent, _ = episode("noise", 0.2, draws=0)
    _, again, _ = episode("noise", 0.2, draws=0)
    _, other, _ = episode("noise", 0.2, draws=1)
    np.testing.assert_array_equal(sent, again)
    assert not np.array_equal(sent[: len(other)], other[: len(sent)])
    spread = np.std((sent - wanted)[np.abs(sent).max(axis=1) < 1])
    assert 0.1 < spread < 0.3  # clipping at the unit box trims the draws only there


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """Two identical smoke runs and one with a habit, two at a time (two cores)."""
    base = tmp_path_factory.mktemp("habits-smoke")
    runs = {"a": [], "b": [], "pause": ["--habit", "pause", "--strength", "8"]}

    def one(item):
        name, flags = item
        return name, run(HABITS, "--smoke", *flags, "--out", base / name)

    with ThreadPoolExecutor(2) as pool:
        done = dict(pool.map(one, runs.items()))
    for name, proc in done.items():
        assert proc.returncode == 0, f"{name}: {proc.stderr[-2000:]}"
    return base


@pytest.mark.slow
def test_two_smoke_runs_write_byte_identical_metrics(smoke):
    assert (smoke / "a" / "metrics.json").read_bytes() == (
        smoke / "b" / "metrics.json"
    ).read_bytes()


@pytest.mark.slow
def test_the_regraded_episodes_are_bc_py_s_own_with_gym_pusht_s_figures(smoke):
    from curriculum.common.evaluation import EVAL_SEED_BASE

    ours, bc = metrics(smoke / "pause"), metrics(smoke / "pause" / "bc")
    assert [e["seed"] for e in ours["episodes"]] == list(
        range(EVAL_SEED_BASE, EVAL_SEED_BASE + 5)
    )
    for mine, theirs in zip(ours["episodes"], bc["episodes"], strict=True):
        assert {key: mine[key] for key in theirs} == theirs
        assert mine["final_coverage"] <= mine["max_coverage"] <= 1.0
    best = np.array([e["max_coverage"] for e in ours["episodes"]])
    assert ours["gym_pusht_score"] == pytest.approx(
        np.minimum(best / 0.95, 1).mean(), abs=1e-6
    )
    assert ours["gym_pusht_successes"] == int((best >= 0.95).sum())
    assert ours["session"]["demos"] == 4 and ours["habit"] == "pause"
    # the pausing operator's own demos stall, the clean expert's do not
    assert ours["session"]["mean_stall_share"] > 0.1
    assert metrics(smoke / "a")["session"]["mean_stall_share"] < 0.01
    stalls = ours["stall_split"]
    assert stalls["solved"]["episodes"] + stalls["failed"]["episodes"] == 5


@pytest.mark.slow
def test_the_run_keeps_its_demos_as_a_lerobot_dataset_bc_py_read(smoke):
    info = json.loads((smoke / "a" / "demos" / "meta" / "info.json").read_text())
    assert info["total_episodes"] == 4
    assert info["total_frames"] == metrics(smoke / "a")["session"]["frames"]


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--habit", "pause", "--strength", "0"], "must be in [1, 50], got 0.0"),
        (["--habit", "pause", "--strength", "2.5"], "counts steps: a whole number"),
        (["--habit", "noise", "--strength", "nan"], "must be in [0.001, 1.0], got nan"),
        (["--habit", "lag", "--strength", "1"], "must be in [0.001, 0.99], got 1.0"),
        (["--habit", "hold", "--strength", "11"], "must be in [2, 10], got 11.0"),
        (["--strength", "0.3"], "--strength means nothing for --habit none"),
        (["--habit", "tremor"], "invalid choice: 'tremor'"),
        (["--demos", "0"], "must be > 0, got 0"),
        (["--eval_episodes", "501"], "must be at most 500"),
    ],
)
def test_bad_flags_are_one_line_and_write_nothing(tmp_path, flags, message):
    proc = run(HABITS, *flags, "--out", tmp_path / "run")
    assert proc.returncode == 2
    assert message in proc.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "run").exists()


def test_the_habit_table_in_the_help_names_every_habit():
    proc = run(HABITS, "--help")
    assert proc.returncode == 0
    for habit in ("none", "pause", "noise", "lag", "hold"):
        assert f"{habit}:" in proc.stdout
