"""episode_measures.py: gym-pusht's figures and the hesitation measures, on known motion
and on the scripted expert's real episodes."""

import numpy as np
import pytest

# the module imports PushTEnv (MuJoCo), which collecting the tests must not


def track(*moves_per_episode, axis=0):
    """float[T + 1, N, 2]: each episode moving along AXIS by the given signed steps."""
    moves = np.array(moves_per_episode, dtype=np.float64).T  # (T, N)
    x = np.vstack([np.zeros(moves.shape[1]), np.cumsum(moves, axis=0)])
    other = np.zeros_like(x)
    return np.stack([x, other] if axis == 0 else [other, x], axis=2)


def test_max_coverage_reads_only_the_episodes_own_steps():
    from curriculum.common.episode_measures import max_coverage

    coverage = np.array([[0.2, 0.5], [0.9, 0.4], [0.99, 0.3]])  # (T=3, N=2)
    # episode 0 ended after 2 steps: the 0.99 row is not its own
    assert max_coverage(coverage, np.array([2, 3])).tolist() == [0.9, 0.5]


def test_gym_pusht_reward_is_max_coverage_over_095_clipped_at_one():
    from curriculum.common.episode_measures import gym_pusht_reward, gym_pusht_summary

    best = np.array([0.0, 0.475, 0.95, 1.0])
    assert gym_pusht_reward(best).tolist() == [0.0, 0.5, 1.0, 1.0]
    summary = gym_pusht_summary(best)
    assert summary["gym_pusht_successes"] == 2
    assert summary["gym_pusht_success_rate"] == 0.5
    assert summary["gym_pusht_score"] == pytest.approx(0.625)
    # just under the threshold is not a success
    assert gym_pusht_summary(np.array([0.949999]))["gym_pusht_successes"] == 0


def test_pushing_nothing_and_going_back_and_forth_are_counted_apart_from_stalls():
    from curriculum.common.episode_measures import BLOCK_STILL_M, hesitation

    fast = 0.03  # m a step, far above the 4 mm stall line
    pusher = track([fast, fast, fast, fast], [fast, -fast, fast, -fast], [0.0] * 4)
    # episode 0 pushes the block the first two steps; 1 and 2 never touch it
    block = track([0.02, 0.02, 0.0, 0.0], [0.0] * 4, [0.0] * 4)
    measures = hesitation(pusher, block, np.array([4, 4, 4]))
    assert measures["no_progress_share"].tolist() == [0.5, 1.0, 0.0]  # a stall is not
    assert measures["reversal_share"].tolist() == [0.0, 1.0, 0.0]
    assert measures["pusher_path_m"] == pytest.approx([0.12, 0.12, 0.0])
    assert measures["pusher_net_m"] == pytest.approx([0.12, 0.0, 0.0])
    # a block creeping just under the line is still; at the line it moved
    creeping = track([BLOCK_STILL_M * 0.9] * 4, [BLOCK_STILL_M] * 4, [0.0] * 4)
    shares = hesitation(pusher, creeping, np.array([4, 4, 4]))["no_progress_share"]
    assert shares.tolist() == [1.0, 0.0, 0.0]


def test_rows_past_an_episodes_end_are_not_counted():
    from curriculum.common.episode_measures import hesitation

    pusher = track([0.03, 0.03, -0.03, 0.03])
    block = track([0.0] * 4)
    measures = hesitation(pusher, block, np.array([2]))  # ended after 2 steps
    assert measures["no_progress_share"].tolist() == [1.0]
    assert measures["reversal_share"].tolist() == [0.0]  # the reversal came after
    assert measures["pusher_path_m"] == pytest.approx([0.06])
    assert measures["pusher_net_m"] == pytest.approx([0.06])


def test_stall_split_means_and_pools_each_outcome():
    from curriculum.common.episode_measures import stall_split

    episodes = [
        {"success": True, "steps": 10, "stall_share": 0.0},
        {"success": False, "steps": 200, "stall_share": 0.5},
        {"success": False, "steps": 100, "stall_share": 0.1},
    ]
    split = stall_split(episodes)
    assert split["solved"] == {
        "episodes": 1,
        "mean_stall_share": 0.0,
        "pooled_stall_share": 0.0,
    }
    assert split["failed"]["mean_stall_share"] == pytest.approx(0.3)
    assert split["failed"]["pooled_stall_share"] == pytest.approx(110 / 300)
    assert stall_split(episodes[:1])["failed"] == {
        "episodes": 0,
        "mean_stall_share": None,
        "pooled_stall_share": None,
    }


def test_the_scripted_experts_episodes_on_the_real_env():
    """Real MuJoCo, the real expert: its best coverage is at least its final one, its
    score follows, and the expert, which never stalls, pushes in most of its steps."""
    from curriculum.common.envs.pusht import PushTBatch, PushTEnv
    from curriculum.common.envs.pusht.scripted_expert import ScriptedExpert
    from curriculum.common.episode_measures import (
        gym_pusht_summary,
        hesitation,
        max_coverage,
    )

    seeds = list(range(10_000, 10_008))
    envs, experts = PushTBatch(threads=1), [ScriptedExpert() for _ in seeds]
    obs = envs.reset(seeds)
    done = np.zeros(len(seeds), dtype=bool)
    pusher, block, coverage = [obs[:, :2]], [obs[:, 2:4]], []
    while not done.all():
        action = np.stack([e.act(o) for e, o in zip(experts, obs, strict=True)])
        obs, _, done, info = envs.step(action.astype(np.float32))
        pusher.append(obs[:, :2])
        block.append(obs[:, 2:4])
        coverage.append(info["coverage"])
    steps = envs.steps
    best = max_coverage(np.stack(coverage), steps)
    assert np.all(best >= info["coverage"]) and np.all(best <= 1.0)
    summary = gym_pusht_summary(best)
    assert 0.0 <= summary["gym_pusht_score"] <= 1.0
    measures = hesitation(np.stack(pusher), np.stack(block), steps)
    assert np.all(measures["pusher_net_m"] <= measures["pusher_path_m"] + 1e-9)
    assert np.all(measures["no_progress_share"] < 1.0)
    assert PushTEnv.MAX_STEPS >= steps.max()
