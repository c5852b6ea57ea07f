"""plans.py: what the plans asked for at the steps where the pusher stalled."""

import numpy as np
import pytest


def trace_of(moves, plans):
    """A one-episode trace: the pusher moves by `moves` along x (metres per step), and
    `plans` maps a step to its chunk float[K, 2]."""
    x = np.concatenate([[0.0], np.cumsum(moves)])
    pusher_xy = [np.array([[v, 0.0]]) for v in x]
    return {
        "pusher_xy": pusher_xy,
        "plan": [(t, np.asarray(c, dtype=np.float32)[None]) for t, c in plans.items()],
    }


def test_speeds_are_averaged_over_the_stalls_that_began_with_a_plan():
    from curriculum.common.envs.pusht import PushTEnv
    from curriculum.common.plans import speeds_at_stalls

    step = PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ
    # steps 0 and 2 stall, step 1 and 3 move; plans at 0, 1 and 2
    trace = trace_of(
        [0.0, step, 0.0, step],
        {
            0: [[0.0, 0.0], [0.6, 0.8]],  # asks for nothing, then top speed
            1: [[1.0, 0.0], [1.0, 0.0]],  # a moving step: not counted
            2: [[0.3, 0.4], [2.0, 0.0]],
        },
    )  # 0.5, then clipped to 1
    got = speeds_at_stalls(trace, [{"steps": 4}])
    assert got["plans"] == 2
    assert got["speed"] == pytest.approx([0.25, 1.0], abs=1e-4)


def test_no_stall_that_began_with_a_plan_gives_none():
    from curriculum.common.envs.pusht import PushTEnv
    from curriculum.common.plans import speeds_at_stalls

    step = PushTEnv.MAX_SPEED / PushTEnv.CONTROL_HZ
    trace = trace_of([step, 0.0], {0: [[1.0, 0.0]]})  # the stall at step 1 had no plan
    assert speeds_at_stalls(trace, [{"steps": 2}]) == {"plans": 0, "speed": None}
