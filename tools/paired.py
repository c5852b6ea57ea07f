"""Paired comparisons: two policies graded on the same starts, compared start by start.

Every chapter grades its runs on one fixed set of held-out starts, so two runs are not
two independent samples: the same start, two policies. Most starts are solved by both or
by neither, and only the discordant ones (solved by one run and not the other) carry
evidence about which is better. Two tools read them:

- the exact McNemar test: under "the runs are equally good", each discordant start is a
  fair coin, so the two-sided p-value is a binomial tail (exact; no normal
  approximation);
- an interval for the difference in success rates, Newcombe's hybrid score interval for
  paired proportions (method 10 in Newcombe 1998, Statistics in Medicine 17:2635): the
  two rates' Wilson intervals, joined with the correlation between the runs.

Hand-written (two short formulas) rather than adding scipy or statsmodels to the pinned
stack; tests/tools/test_paired.py checks the test against the exact binomial tail and
the interval's coverage in simulation.
"""

import math

from tools.rates import wilson_interval


class PairingError(ValueError):
    """Two runs whose episodes cannot be paired start by start; the message says why."""


# (a, b, counts) of the latest call: a claim's checks pair the same lists
_LAST: list = []


def paired_counts(a_episodes, b_episodes) -> tuple[int, int, int, int]:
    """(both solved, only A, only B, neither), remembered for the very same two
    lists."""
    if _LAST and _LAST[0] is a_episodes and _LAST[1] is b_episodes:
        return _LAST[2]
    counts = _paired_counts(a_episodes, b_episodes)
    _LAST[:] = [a_episodes, b_episodes, counts]
    return counts


def _paired_counts(a_episodes, b_episodes) -> tuple[int, int, int, int]:
    """(both solved, only A, only B, neither) over the starts of two runs, matched by
    seed.

    Each argument is a run's ``episodes`` list (dicts with ``seed`` and ``success``).
    The runs must hold the same starts: a comparison on different starts is not paired.
    """
    a, b = _by_seed(a_episodes, "first"), _by_seed(b_episodes, "second")
    if set(a) != set(b):
        only = sorted(set(a) ^ set(b))
        raise PairingError(
            f"the runs were graded on different starts ({len(a)} and {len(b)} episodes;"
            f" seed {only[0]} is in one only), so they cannot be compared start by"
            " start"
        )
    counts = [0, 0, 0, 0]
    for seed, solved in a.items():
        counts[(0 if solved else 2) + (0 if b[seed] else 1)] += 1
    both, only_a, only_b, neither = counts
    return both, only_a, only_b, neither


def _by_seed(episodes, which: str) -> dict:
    if not isinstance(episodes, list) or not episodes:
        raise PairingError(f"the {which} run's episodes must be a non-empty list")
    table = {}
    for episode in episodes:
        if not (
            isinstance(episode, dict)
            and isinstance(episode.get("seed"), int)
            and isinstance(episode.get("success"), bool)
        ):
            raise PairingError(
                f"an episode of the {which} run lacks an integer seed or a true/false"
                " success"
            )
        if episode["seed"] in table:
            raise PairingError(f"the {which} run holds start {episode['seed']} twice")
        table[episode["seed"]] = episode["success"]
    return table


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar p-value from the two discordant counts (1.0 when
    none)."""
    n, k = only_a + only_b, min(only_a, only_b)
    if n == 0:
        return 1.0
    # P(X <= k) for X ~ Binomial(n, 1/2), doubled; summed in log space for large n.
    tail = sum(math.exp(_log_choose(n, i) - n * math.log(2)) for i in range(k + 1))
    return min(1.0, 2.0 * tail)


def _log_choose(n: int, k: int) -> float:
    return math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1)


def difference_interval(
    both: int, only_a: int, only_b: int, neither: int, z: float = 1.959964
):
    """(low, high): 95 % interval for rate(A) - rate(B) on paired starts (Newcombe
    10)."""
    n = both + only_a + only_b + neither
    if n == 0:
        raise PairingError("no paired starts")
    p1, p2 = (both + only_a) / n, (both + only_b) / n
    l1, u1 = wilson_interval(both + only_a, n, z)
    l2, u2 = wilson_interval(both + only_b, n, z)
    margins = (
        (both + only_a) * (only_b + neither) * (both + only_b) * (only_a + neither)
    )
    phi = (both * neither - only_a * only_b) / math.sqrt(margins) if margins else 0.0
    difference = p1 - p2
    below = (p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2
    above = (u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2
    low = max(-1.0, difference - math.sqrt(max(0.0, below)))
    high = min(1.0, difference + math.sqrt(max(0.0, above)))
    return low, high


def render(a_episodes, b_episodes) -> str:
    """`+6.2 points (95% CI +2.1 to +10.3; discordant starts 71 vs 40, exact McNemar p =
    0.004)`: A's success rate minus B's, and the starts only A, or only B, solved."""
    both, only_a, only_b, neither = paired_counts(a_episodes, b_episodes)
    n = both + only_a + only_b + neither
    low, high = difference_interval(both, only_a, only_b, neither)
    p = mcnemar_p(only_a, only_b)
    return (
        f"{100 * (only_a - only_b) / n:+.1f} points (95% CI {100 * low:+.1f} to "
        f"{100 * high:+.1f}; discordant starts {only_a} vs {only_b}, exact McNemar "
        f"p = {p:.2g})"
    )


def _interval_bound(index: int):
    def bound(a_episodes, b_episodes) -> float:
        return difference_interval(*paired_counts(a_episodes, b_episodes))[index]

    return bound


# The claim language's paired functions: each takes two runs' `{RUN/episodes}`.
CLAIM_FUNCTIONS = {
    "mcnemar_p": lambda a, b: mcnemar_p(*paired_counts(a, b)[1:3]),
    "paired_low": _interval_bound(0),  # rate(A) - rate(B), lower 95 % bound
    "paired_high": _interval_bound(1),
    # the starts only one run solved
    "discordant": lambda a, b: sum(paired_counts(a, b)[1:3]),
}
