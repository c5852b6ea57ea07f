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


# Results read from JSON are never mutated, and a claim's checks pair the same lists
# hundreds of times (depends_on moves one value at a time): remember by identity,
# holding each list so that its id cannot be reused while it is remembered.
_REMEMBERED: dict = {}


def _remember(key: tuple, held: tuple, compute):
    hit = _REMEMBERED.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0], held, strict=True)):
        return hit[1]
    value = compute()
    if len(_REMEMBERED) > 256:  # bounded: the moved lists of depends_on come and go
        _REMEMBERED.clear()
    _REMEMBERED[key] = (held, value)
    return value


def paired_counts(a_episodes, b_episodes) -> tuple[int, int, int, int]:
    """(both solved, only A, only B, neither), remembered for the very same two
    lists."""
    return _remember(
        ("counts", id(a_episodes), id(b_episodes)),
        (a_episodes, b_episodes),
        lambda: _paired_counts(a_episodes, b_episodes),
    )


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
    """{seed: success} of one run's episodes (callers only read it)."""
    return _remember(
        ("by seed", id(episodes)), (episodes,), lambda: _seed_table(episodes, which)
    )


def _seed_table(episodes, which: str) -> dict:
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


# Over training seeds. Two seeds of one configuration can differ by more than a paired
# test's interval on 500 starts: that test separates two trained networks, not two
# configurations. A claim about a configuration therefore takes the training seed as
# its unit: per seed s, the paired difference d_s = rate(A_s) - rate(B_s) on the same
# starts; their mean, and a Student t interval over the seeds. Each d_s already carries
# its start-to-start noise, so the spread of the d_s holds both kinds of chance. (A
# bootstrap over 3 seeds has 10 distinct resamples and undercovers; the t interval is
# wide at 3 seeds, honestly.) Quantiles hand-written: scipy is not in the pinned stack.
MIN_SEEDS = 3
_T975 = {2: 4.302653, 3: 3.182446, 4: 2.776445, 5: 2.570582, 6: 2.446912,
         7: 2.364624, 8: 2.306004, 9: 2.262157, 10: 2.228139}  # fmt: skip


def seed_differences(a_runs, b_runs) -> list[float]:
    """Per training seed, rate(A) - rate(B) on paired starts: A's and B's runs matched
    by position (the i-th run of each arm shares its --seed)."""
    if not all(
        isinstance(arm, list) and all(isinstance(run, list) for run in arm)
        for arm in (a_runs, b_runs)
    ):
        raise PairingError("a comparison over seeds takes two lists of runs")
    if len(a_runs) != len(b_runs):
        raise PairingError(
            f"the arms have {len(a_runs)} and {len(b_runs)} seeds; each seed needs"
            " its run in both"
        )
    if len(a_runs) < MIN_SEEDS:
        raise PairingError(
            f"{len(a_runs)} seed(s) per arm: a comparison of configurations needs at"
            f" least {MIN_SEEDS} training seeds per arm"
        )
    differences = []
    for a, b in zip(a_runs, b_runs, strict=True):
        both, only_a, only_b, neither = paired_counts(a, b)
        differences.append((only_a - only_b) / (both + only_a + only_b + neither))
    return differences


def seed_interval(differences: list[float]) -> tuple[float, float, float]:
    """(mean, low, high): the mean of per-seed differences and its 95 % t interval."""
    n = len(differences)
    mean = sum(differences) / n
    sd = math.sqrt(sum((d - mean) ** 2 for d in differences) / (n - 1))
    half = _t975(n - 1) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def _t975(df: int) -> float:
    # the table to 10 degrees of freedom; past it the Cornish-Fisher expansion, within
    # 2e-3 of the exact quantile at 11 and closer after
    if df in _T975:
        return _T975[df]
    z = 1.959964
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def render_seeds(a_runs, b_runs) -> str:
    """`-0.4 points (95% interval over 3 seeds -6.1 to +5.3; per seed +2.2, -3.0,
    -0.4)`: the mean per-seed paired difference, A minus B."""
    differences = seed_differences(a_runs, b_runs)
    mean, low, high = seed_interval(differences)
    per_seed = ", ".join(f"{100 * d:+.1f}" for d in differences)
    return (
        f"{100 * mean:+.1f} points (95% interval over {len(differences)} seeds"
        f" {100 * low:+.1f} to {100 * high:+.1f}; per seed {per_seed})"
    )


def _seed_bound(index: int):
    def bound(a_runs, b_runs) -> float:
        return seed_interval(seed_differences(a_runs, b_runs))[index]

    return bound


# The claim language's functions over seeds: each takes two `{RUN+RUN+RUN/episodes}`
# groups, the arms' runs in --seed order.
SEED_FUNCTIONS = {
    "seeds_mean": _seed_bound(0),
    "seeds_low": _seed_bound(1),
    "seeds_high": _seed_bound(2),
}
