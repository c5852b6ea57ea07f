"""recording: which episodes a rerun recording of an evaluation shows."""


def recorded_episodes(successes: list[bool]) -> list[int]:
    """recording.recorded_episodes of rollouts with these successes (imported here: the
    module imports PushTEnv, so MuJoCo, which collecting the tests must not)."""
    from curriculum.common.recording import recorded_episodes

    return recorded_episodes([{"success": s} for s in successes])


def test_the_first_ten_then_up_to_ten_later_failures_in_order():
    # 30 episodes: every third one from 10 on fails (10, 13, ..., 28: 7 failures)
    runs = [not (n >= 10 and n % 3 == 1) for n in range(30)]
    assert recorded_episodes(runs) == [*range(10), 10, 13, 16, 19, 22, 25, 28]


def test_later_failures_are_capped_at_ten_and_early_ones_count_once():
    runs = [False] * 40
    assert recorded_episodes(runs) == [*range(10), *range(10, 20)]


def test_fewer_than_ten_episodes_are_all_shown():
    assert recorded_episodes([True, False, True]) == [0, 1, 2]
