"""curriculum/common/chunks.py: winding round the block, the receding-horizon rollout
every chapter 1.3 arm is graded by, and what `graded` reads off its records."""

import importlib

import numpy as np
import pytest


@pytest.fixture(scope="module")
def chunks():
    """curriculum.common.chunks, imported when a test runs: it imports mujoco, which
    collection must not."""
    return importlib.import_module("curriculum.common.chunks")


def circle(turns: float, rows: int = 101, radius: float = 0.1):
    """A pusher going `turns` times round a block at the origin (float[rows, 1, 2])."""
    angle = np.linspace(0.0, 2 * np.pi * turns, rows)
    pusher = radius * np.stack([np.cos(angle), np.sin(angle)], axis=-1)[:, None]
    return pusher, np.zeros_like(pusher)


@pytest.mark.parametrize("turns", [1.0, -0.5, 2.25, 0.0])
def test_winding_counts_signed_turns_round_the_block(chunks, turns):
    pusher, block = circle(turns)
    wound = chunks.winding_turns(pusher, block, [len(pusher) - 1])
    assert wound[0] == pytest.approx(turns, abs=1e-9)


def test_winding_stops_at_each_episodes_own_end_and_follows_a_moving_block(chunks):
    pusher, block = circle(1.0)
    both = np.concatenate([pusher, pusher], axis=1)
    wound = chunks.winding_turns(both, np.zeros_like(both), [100, 50])
    assert wound == pytest.approx([1.0, 0.5], abs=1e-9)
    # the same orbit about a block that slides: still one turn, since it is relative
    drift = np.linspace(0, 0.05, 101)[:, None, None] * np.array([1.0, 0.0])
    assert chunks.winding_turns(pusher + drift, block + drift, [100])[0] == (
        pytest.approx(1.0, abs=1e-9)
    )


def test_a_pusher_driving_straight_past_the_block_winds_under_a_side(chunks):
    pusher = np.stack([np.linspace(-0.2, 0.2, 50), np.full(50, 0.01)], -1)[:, None]
    wound = chunks.winding_turns(pusher, np.zeros_like(pusher), [49])[0]
    assert abs(wound) == pytest.approx(0.5, abs=0.05)  # passing by is half a turn...
    short = chunks.winding_turns(pusher[:20], np.zeros_like(pusher[:20]), [19])[0]
    assert abs(short) < chunks.SIDE_TURNS  # ... and heading at it, almost none


def test_the_rollout_plays_chunks_open_loop_for_n_action_steps(chunks):
    from curriculum.common.envs.pusht import PushTBatch
    from curriculum.common.evaluation import held_out_seeds

    seeds = held_out_seeds(3)
    calls = []

    def plan(obs):  # K = 4 chunks: the first action pushes, the rest hold still
        calls.append(len(obs))
        chunk = np.zeros((len(obs), 4, 2), dtype=np.float32)
        chunk[:, 0] = 0.3
        return chunk

    records, trace, plans = chunks.receding_rollout(plan, PushTBatch(), seeds, 2)
    assert plans == len(calls) == -(-len(trace["action"]) // 2)
    actions = np.stack(trace["action"])
    assert np.allclose(actions[0::2], 0.3) and np.allclose(actions[1::2], 0.0)
    for record in records:
        assert {
            "max_coverage",
            "no_progress_share",
            "reversal_share",
            "winding_turns",
            "pusher_path_m",
        } <= set(record)
        assert record["final_coverage"] <= record["max_coverage"] <= 1.0


def test_graded_counts_sides_and_solved_per_side_and_gym_pushts_figures(chunks):
    def episode(winding, success, best):
        return {
            "winding_turns": winding,
            "success": success,
            "max_coverage": best,
            "steps": 10,
            "stall_share": 0.1,
            "no_progress_share": 0.2,
            "reversal_share": 0.0,
            "final_coverage": best,
            "final_pos_err": 0.0,
            "episode_return": 0.0,
            "start_distance": 0.1,
            "seed": 1,
        }

    g = chunks.graded(
        [
            episode(0.6, True, 0.97),
            episode(-0.3, False, 0.5),
            episode(0.1, False, 0.2),
            episode(-0.25, True, 0.9),
        ]
    )
    assert g["sides"] == {
        "ccw": {"episodes": 1, "solved": 1},
        "cw": {"episodes": 2, "solved": 1},
        "neither": {"episodes": 1, "solved": 0},
    }
    assert (g["successes"], g["gym_pusht_successes"]) == (2, 1)
    assert g["gym_pusht_score"] == pytest.approx(
        np.mean(np.minimum(np.array([0.97, 0.5, 0.2, 0.9]) / 0.95, 1.0)), abs=1e-6
    )
    assert g["mean_no_progress_share"] == pytest.approx(0.2)


def test_each_demonstrator_of_the_two_mode_set_winds_its_own_way_round(chunks):
    """SIDE_TURNS is read off the demonstrators: the two-mode expert's episodes, scored
    by winding alone, land on their own mode's side and never on the other's."""
    from curriculum.common.envs.pusht import gen_demos
    from curriculum.common.envs.pusht.pusht_env import PushTEnv
    from curriculum.common.envs.pusht.two_mode_expert import MODES, TwoModeExpert
    from curriculum.common.evaluation import held_out_seeds

    env, seeds = PushTEnv(), held_out_seeds(20)
    for mode, name in enumerate(MODES):
        wound = []
        for seed in seeds:
            frames, _ = gen_demos.rollout(env, TwoModeExpert(mode), seed, False)
            pusher = np.array([f["observation.state"][:2] for f in frames])[:, None]
            block = np.array([f["observation.environment_state"][:2] for f in frames])
            wound.append(
                chunks.winding_turns(pusher, block[:, None], [len(frames) - 1])
            )
        sense = 1.0 if name == "ccw" else -1.0
        wound = sense * np.concatenate(wound)
        assert (wound > -chunks.SIDE_TURNS).all(), (name, wound.min())
        assert (wound >= chunks.SIDE_TURNS).mean() >= 0.85, (name, wound)
