"""evaluation.py: the stall rule, the per-episode record and its summary, on known
motion."""

import numpy as np
import pytest

# evaluation imports PushTEnv, so MuJoCo, which collecting the tests must not: each test
# imports what it uses


def top_step() -> float:
    """The metres a top-speed step covers."""
    from curriculum.common.envs.pusht import PushTEnv

    return PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ


def positions(*moves_per_episode):
    """float[T + 1, N, 2]: each episode moving along x by the given step lengths."""
    moves = np.array(moves_per_episode, dtype=np.float64).T  # (T, N)
    x = np.vstack([np.zeros(moves.shape[1]), np.cumsum(moves, axis=0)])
    return np.stack([x, np.zeros_like(x)], axis=2)


def test_a_stall_is_a_step_under_the_threshold_before_the_episode_ended():
    from curriculum.common.evaluation import STALL_FRACTION, stall_share, stalled

    step = top_step()
    slow, fast = 0.5 * STALL_FRACTION * step, 2 * STALL_FRACTION * step
    xy = positions([slow, fast, slow, 0.0], [fast, fast, fast, fast])
    mask = stalled(xy, steps=[3, 4])
    # episode 0 took 3 steps: its 4th row is the frozen end state and never a stall
    assert mask[:, 0].tolist() == [True, False, True, False]
    assert not mask[:, 1].any()
    assert stall_share(xy, [3, 4]).tolist() == pytest.approx([2 / 3, 0.0])


def test_the_threshold_is_a_tenth_of_a_top_speed_step():
    from curriculum.common.evaluation import STALL_FRACTION, stalled

    step = top_step()
    just_under, just_over = 0.999 * STALL_FRACTION, 1.001 * STALL_FRACTION
    xy = positions([just_under * step], [just_over * step])
    assert stalled(xy, [1, 1]).tolist() == [[True, False]]


def test_episode_records_round_and_name_every_field_and_summary_averages_them():
    from curriculum.common.evaluation import episode_records, summary

    step = top_step()
    xy = positions([0.0, 0.0], [step, step])
    info = {
        "success": np.array([False, True]),
        "pos_err": np.array([0.1234567891, 0.0]),
        "coverage": np.array([0.5, 0.987654321]),
    }
    records = episode_records(
        [10_000, 10_001],
        np.array([0.2, 0.3]),
        xy,
        np.array([-1.5, -0.25]),
        info,
        np.array([2, 2]),
    )
    assert records[0] == {
        "seed": 10_000,
        "start_distance": 0.2,
        "success": False,
        "steps": 2,
        "final_pos_err": 0.123457,
        "final_coverage": 0.5,
        "episode_return": -1.5,
        "stall_share": 1.0,
    }
    assert records[1]["stall_share"] == 0.0 and records[1]["final_coverage"] == 0.987654
    assert summary(records) == {
        "successes": 1,
        "success_rate": 0.5,
        "mean_episode_return": -0.875,
        "mean_final_coverage": 0.743827,
        "mean_stall_share": 0.5,
    }


def test_held_out_seeds_are_fixed_and_bounded():
    from curriculum.common.evaluation import held_out_seeds

    assert held_out_seeds(3) == [10_000, 10_001, 10_002]
    for bad in (0, 501):
        with pytest.raises(ValueError, match="between 1 and 500"):
            held_out_seeds(bad)
