"""A success rate's uncertainty: the Wilson score interval of k successes in n trials.

The one home of the interval every page shows next to a single run's rate (`wilson(N)`
values, claims' `wilson_low` / `wilson_high`, plots' error bars); tools/paired.py joins
two of them into Newcombe's interval for two runs on the same starts.
"""

import math


def wilson_interval(
    successes: float, trials: float, z: float = 1.959964
) -> tuple[float, float]:
    """The Wilson score interval (95 % by default) of a success rate from independent
    trials."""
    if trials <= 0 or not 0 <= successes <= trials:
        raise ValueError(
            "a Wilson interval needs 0 <= successes <= trials and trials > 0, "
            f"got {successes}/{trials}"
        )
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = (
        z
        * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials))
        / denominator
    )
    # At 0 or n successes the bound is exactly 0 or 1; rounding would leave 1e-16 off
    # it.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high
