"""PushTBatch: N episodes stepped together are PushTEnv's episodes, bit for bit."""

import numpy as np
import pytest

# Seeds far from every range the chapters use (demos 0.., evaluation 10_000.., expert
# 100_000..).
SEEDS = list(range(7_000_000, 7_000_012))


def _sequential(seed, policy):
    """One PushTEnv episode: its actions, and after each step obs, reward, done and
    info."""
    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert

    env, expert = PushTEnv(), ScriptedExpert()
    obs, done, steps = env.reset(seed=seed), False, []
    expert.reset()
    rng = np.random.default_rng(seed)
    while not done:
        action = expert.act(obs) if policy == "expert" else rng.uniform(-1.2, 1.2, 2)
        obs, reward, done, info = env.step(action)
        steps.append((np.asarray(action, dtype=np.float64), obs, reward, done, info))
    return steps


@pytest.fixture(scope="module")
def episodes():
    # The expert ends most episodes early (success); random pushing runs to MAX_STEPS.
    return {
        s: _sequential(s, "expert" if i % 3 else "random") for i, s in enumerate(SEEDS)
    }


def test_every_episode_equals_pushtenv_bit_for_bit(episodes):
    from curriculum.common.envs.pusht import PushTBatch, PushTEnv

    batch = PushTBatch(threads=2)
    first = batch.reset(SEEDS)
    for row, seed in enumerate(SEEDS):
        np.testing.assert_array_equal(first[row], PushTEnv().reset(seed=seed))
    longest = max(len(steps) for steps in episodes.values())
    assert any(len(s) < PushTEnv.MAX_STEPS for s in episodes.values())  # some succeed
    assert longest == PushTEnv.MAX_STEPS  # and some run out of time
    returns = np.zeros(len(SEEDS))
    for t in range(longest):
        # Rows of finished episodes get NaN: they must be ignored, not stepped.
        actions = np.full((len(SEEDS), 2), np.nan)
        for row, seed in enumerate(SEEDS):
            if t < len(episodes[seed]):
                actions[row] = episodes[seed][t][0]
        obs, reward, done, info = batch.step(actions)
        returns += reward
        for row, seed in enumerate(SEEDS):
            steps = episodes[seed]
            _, want_obs, want_reward, want_done, want_info = steps[
                min(t, len(steps) - 1)
            ]
            assert obs[row].tobytes() == want_obs.tobytes(), (seed, t)
            assert bool(done[row]) == (t >= len(steps) - 1), (seed, t)
            for key, value in want_info.items():
                # == on floats: bit for bit
                assert info[key][row] == value, (seed, t, key)
            if t < len(steps):
                assert reward[row] == want_reward
            else:
                assert reward[row] == 0.0  # a finished episode pays nothing more
    assert done.all()
    for row, seed in enumerate(SEEDS):
        # a running sum, as an evaluation loop adds (not sum()'s compensated one)
        total = 0.0
        for step in episodes[seed]:
            total += step[2]
        assert returns[row] == total
    with pytest.raises(RuntimeError, match="every episode is over"):
        batch.step(np.zeros((len(SEEDS), 2)))
    batch.close()


def test_one_thread_and_two_give_the_same_episodes():
    from curriculum.common.envs.pusht import PushTBatch

    runs = []
    for threads in (1, 2):
        batch = PushTBatch(threads=threads)
        batch.reset(SEEDS)
        rng = np.random.default_rng(5)
        trace = []
        for _ in range(30):
            obs, *_ = batch.step(rng.uniform(-1, 1, (len(SEEDS), 2)))
            trace.append(obs)
        runs.append(np.array(trace))
        batch.close()
    assert runs[0].tobytes() == runs[1].tobytes()


def test_batched_coverage_is_the_scalar_coverage_bit_for_bit():
    from curriculum.common.envs.pusht.batch import coverage_batch
    from curriculum.common.envs.pusht.pusht_env import coverage

    rng = np.random.default_rng(123)
    # Mostly near the target (where the T's overlap and the clipper works), some exact
    # hits.
    poses = np.concatenate(
        [
            rng.normal(0, 0.05, (3000, 3)) * (1, 1, 20),
            rng.uniform(-0.3, 0.3, (500, 3)) * (1, 1, 10),
            [
                [0.0, 0.0, 0.0],
                [0.01, 0.0, 0.0],
                [0.0, 0.0, np.pi],
                [0.0, 0.0, np.pi / 2],
            ],
        ]
    )
    batched = coverage_batch(poses)
    scalar = np.array([coverage(tuple(p)) for p in poses.tolist()])
    assert (batched > 0).sum() > 2000  # the test exercises real overlaps
    assert batched.tobytes() == scalar.tobytes()


def test_bad_actions_are_refused_naming_the_seed():
    from curriculum.common.envs.pusht import PushTBatch

    batch = PushTBatch(threads=1)
    batch.reset([5_000_001, 5_000_002])
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        batch.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="seed 5000002"):
        batch.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(RuntimeError, match="reset"):
        PushTBatch(threads=1).step(np.zeros((1, 2)))
