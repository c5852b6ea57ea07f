"""ScriptedExpert: solves PushT from the observation alone; doing nothing never does."""

import json

import numpy as np
import pytest

# Held-out seeds (demos use 0..499): a fixed set the expert must solve.
FIXED_SEEDS = range(100_000, 100_012)


def run_episode(env, policy, seed):
    obs = env.reset(seed=seed)
    done, steps, info = False, 0, {}
    while not done:
        obs, _, done, info = env.step(policy(obs))
        steps += 1
    return info, steps


@pytest.mark.parametrize("seed", FIXED_SEEDS)
def test_expert_solves_fixed_seed(seed):
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert

    env, expert = PushTEnv(), ScriptedExpert()
    expert.reset()
    info, steps = run_episode(env, expert.act, seed)
    assert info["success"], (
        f"seed {seed}: pos_err {info['pos_err']:.3f} m, yaw_err"
        f" {info['yaw_err']:.2f} rad"
    )
    assert steps < PushTEnv.MAX_STEPS


@pytest.mark.parametrize("seed", range(4))
def test_do_nothing_never_succeeds(seed):
    from curriculum.common.envs.pusht import PushTEnv

    info, steps = run_episode(
        PushTEnv(), lambda obs: np.zeros(2, dtype=np.float32), seed
    )
    assert not info["success"] and steps == PushTEnv.MAX_STEPS


def test_expert_actions_are_valid_float32_in_range():
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert

    env, expert = PushTEnv(), ScriptedExpert()
    obs = env.reset(seed=7)
    for _ in range(40):
        action = expert.act(obs)
        assert action.dtype == np.float32 and action.shape == (2,)
        assert np.all(np.abs(action) <= 1.0) and np.all(np.isfinite(action))
        obs, _, done, _ = env.step(action)
        if done:
            break


def test_expert_depends_only_on_observation_and_its_phase():
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert

    env = PushTEnv()
    obs = env.reset(seed=9)
    first, second = ScriptedExpert(), ScriptedExpert()
    for _ in range(30):
        action = first.act(obs)
        np.testing.assert_array_equal(action, second.act(obs.copy()))
        obs = env.step(action)[0]


def test_reset_returns_the_expert_to_its_approach_phase():
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert

    env, expert = PushTEnv(), ScriptedExpert()
    obs = env.reset(seed=9)
    for _ in range(60):
        obs = env.step(expert.act(obs))[0]
        if expert.pushing:
            break
    assert expert.pushing, (
        "the expert should have reached its push phase within 60 steps"
    )
    expert.reset()
    assert not expert.pushing


def test_evaluate_expert_writes_per_episode_metrics_and_no_provenance_of_its_own(
    tmp_path,
):
    from curriculum.common.envs.pusht import PushTEnv, evaluate_expert

    evaluate_expert.main(["--seeds", "100000:100003", "--out", str(tmp_path)])
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert (
        metrics["eval_episodes"] == 3
        and metrics["successes"] == 3
        and metrics["success_rate"] == 1.0
    )
    assert (
        metrics["pos_tol_m"] == PushTEnv.POS_TOL
        and metrics["yaw_tol_rad"] == PushTEnv.YAW_TOL
    )
    assert [e["seed"] for e in metrics["episodes"]] == [100000, 100001, 100002]
    assert {
        "seed",
        "success",
        "final_pos_err",
        "final_coverage",
        "steps",
        "stall_share",
    } == set(metrics["episodes"][0])
    # `tools results` writes provenance
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]


def test_evaluate_expert_rejects_a_bad_seed_range(tmp_path):
    from curriculum.common.envs.pusht import evaluate_expert

    with pytest.raises(SystemExit) as exit_info:
        evaluate_expert.main(["--seeds", "10:5", "--out", str(tmp_path / "x")])
    assert exit_info.value.code == 2 and not (tmp_path / "x").exists()
