"""Paired comparisons (tools/paired.py), in the claim language and as a {result}
format."""

import json
import math
from fractions import Fraction

import numpy as np
import pytest

from tools import claims, paired, results


def episodes(successes, first_seed=10_000):
    return [
        {"seed": first_seed + k, "success": bool(s)} for k, s in enumerate(successes)
    ]


def test_counts_pair_starts_by_seed_not_by_position():
    a = episodes([1, 1, 0, 0])
    b = list(reversed(episodes([1, 0, 1, 0])))  # same starts, another order
    assert paired.paired_counts(a, b) == (1, 1, 1, 1)


def test_remembered_counts_belong_to_the_very_lists_they_were_counted_on():
    a, b = episodes([1, 1, 0, 0]), episodes([1, 0, 1, 0])
    assert paired.paired_counts(a, b) == (1, 1, 1, 1)
    assert paired.paired_counts(a, b) == (1, 1, 1, 1)  # remembered
    assert paired.paired_counts(b, a) == (1, 1, 1, 1)
    # an equal but other list, and a list whose id is reused once the first is gone
    assert paired.paired_counts(a, episodes([0, 0, 0, 0])) == (0, 2, 0, 2)
    for _ in range(300):  # more lists than the memory holds: it forgets, never lies
        other = episodes([1, 1, 1, 1])
        assert paired.paired_counts(other, a) == (2, 2, 0, 0)
    # a refused pair is never remembered as counted
    with pytest.raises(paired.PairingError, match="twice"):
        paired.paired_counts(a, a + a)


@pytest.mark.parametrize(
    "b, problem",
    [
        (episodes([1, 0, 1], first_seed=20_000), "different starts"),
        (episodes([1, 0]), "different starts"),
        (episodes([1, 0, 1]) + episodes([1]), "twice"),
        ([{"seed": 10_000, "success": 1}], "true/false success"),
        ([], "non-empty list"),
    ],
)
def test_runs_that_cannot_be_paired_are_refused(b, problem):
    with pytest.raises(paired.PairingError, match=problem):
        paired.paired_counts(episodes([1, 0, 1]), b)


@pytest.mark.parametrize(
    "only_a, only_b", [(0, 0), (1, 9), (9, 1), (5, 5), (0, 12), (30, 41)]
)
def test_mcnemar_is_the_exact_binomial_tail(only_a, only_b):
    n, k = only_a + only_b, min(only_a, only_b)
    tail = (
        sum(Fraction(math.comb(n, i), 2**n) for i in range(k + 1))
        if n
        else Fraction(1, 2)
    )
    assert paired.mcnemar_p(only_a, only_b) == pytest.approx(min(1.0, float(2 * tail)))


def test_mcnemar_reads_only_the_discordant_starts():
    # 1 vs 9 discordant: 2 * (1 + 9) / 2**10, whatever the concordant starts are.
    assert paired.mcnemar_p(1, 9) == pytest.approx(22 / 1024)
    assert paired.mcnemar_p(200, 200) == 1.0


def test_difference_interval_covers_the_true_difference_about_95_percent_of_the_time():
    # Two correlated policies on 500 starts, true rates 0.60 and 0.52: simulated.
    rng = np.random.default_rng(0)
    probabilities = np.array([0.45, 0.15, 0.07, 0.33])  # both, only A, only B, neither
    truth = probabilities[1] - probabilities[2]
    covered = 0
    trials = 2000
    for counts in rng.multinomial(500, probabilities, size=trials):
        low, high = paired.difference_interval(*counts.tolist())
        covered += low <= truth <= high
    assert 0.93 <= covered / trials <= 0.97


def test_difference_interval_is_symmetric_and_contains_the_estimate():
    low, high = paired.difference_interval(40, 10, 10, 40)
    assert low == pytest.approx(-high) and low < 0 < high
    low, high = paired.difference_interval(300, 60, 20, 120)
    assert low < 40 / 500 < high and -1 <= low and high <= 1
    # More starts, same shares: a narrower interval.
    wide = paired.difference_interval(30, 6, 2, 12)
    assert high - low < wide[1] - wide[0]


def test_claims_read_episode_lists_only_through_the_paired_functions():
    runs = {
        "a/episodes": episodes([1] * 30 + [0] * 20),
        "b/episodes": episodes([0] * 50),
    }
    holds, _ = claims.evaluate("mcnemar_p({a/episodes}, {b/episodes}) < 0.01", runs.get)
    assert holds
    holds, _ = claims.evaluate("paired_low({a/episodes}, {b/episodes}) > 0.4", runs.get)
    assert holds
    holds, _ = claims.evaluate("paired_high({b/episodes}, {a/episodes}) < 0", runs.get)
    assert holds
    for bad in (
        "{a/episodes} > 1",
        "mcnemar_p(1, 2) < 0.05",
        "mcnemar_p({a/episodes}) < 0.05",
    ):
        with pytest.raises(claims.ClaimError):
            claims.evaluate(bad, lambda ref: runs.get(ref, 0))


def test_a_pairing_problem_in_a_claim_is_a_claim_error():
    runs = {
        "a/episodes": episodes([1, 0]),
        "b/episodes": episodes([1, 0], first_seed=7),
    }
    with pytest.raises(claims.ClaimError, match="different starts"):
        claims.evaluate("mcnemar_p({a/episodes}, {b/episodes}) < 1", runs.get)


def write_run(root, run, successes):
    folder = root / "results" / "ch" / run
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text(json.dumps({"episodes": episodes(successes)}))


def test_the_paired_format_renders_difference_interval_and_p(tmp_path):
    write_run(tmp_path, "new", [1] * 35 + [0] * 15)
    write_run(tmp_path, "old", [1] * 25 + [0] * 25)
    text, stale = results.resolve(tmp_path, "ch", "new/episodes:paired(old)")
    low, high = paired.difference_interval(25, 10, 0, 15)
    assert (
        text
        == f"+20.0 points (95% CI {100 * low:+.1f} to {100 * high:+.1f}; discordant"
        f" starts 10 vs 0, exact McNemar p = {paired.mcnemar_p(10, 0):.2g})"
    )
    assert stale  # no provenance: neither run is known to be fresh
    with pytest.raises(results.MissingResult, match="does not exist"):
        results.resolve(tmp_path, "ch", "new/episodes:paired(nope)")


def test_discordant_counts_the_starts_only_one_run_solved():
    same = episodes([1, 0, 1, 1])
    runs = {
        "a/episodes": same,
        "b/episodes": list(reversed(same)),  # the same starts, listed in another order
        "c/episodes": episodes([0, 0, 1, 0]),
    }
    holds, _ = claims.evaluate("discordant({a/episodes}, {b/episodes}) == 0", runs.get)
    assert holds
    holds, values = claims.evaluate(
        "discordant({a/episodes}, {c/episodes}) == 2", runs.get
    )
    assert holds
    holds, _ = claims.evaluate("discordant({a/episodes}, {c/episodes}) == 0", runs.get)
    assert not holds


# Over training seeds: the seed is the unit of a claim about a configuration.


def arm(*rates, n=100):
    """One run per seed, each solving the first round(rate * n) of the same n starts."""
    return [episodes([1] * round(r * n) + [0] * (n - round(r * n))) for r in rates]


def test_over_seeds_the_interval_is_students_t_over_the_per_seed_differences():
    a, b = arm(0.60, 0.55, 0.70), arm(0.50, 0.58, 0.62)
    differences = paired.seed_differences(a, b)
    assert differences == pytest.approx([0.10, -0.03, 0.08])
    mean, low, high = paired.seed_interval(differences)
    sd = float(np.std(differences, ddof=1))
    assert mean == pytest.approx(0.05)
    # t(0.975, 2 degrees of freedom) = 4.302653
    assert (low, high) == pytest.approx(
        (0.05 - 4.302653 * sd / 3**0.5, 0.05 + 4.302653 * sd / 3**0.5)
    )
    assert low < 0 < high  # two seeds of three favour A, and that is not enough


def test_the_t_quantile_past_the_table_is_within_its_stated_error():
    exact = {11: 2.200985, 15: 2.131450, 20: 2.085963, 30: 2.042272, 120: 1.979930}
    for df, quantile in exact.items():
        assert abs(paired._t975(df) - quantile) < 2.1e-3


@pytest.mark.parametrize(
    "a, b, problem",
    [
        (arm(0.5, 0.6), arm(0.5, 0.6), "at least 3 training seeds"),
        (arm(0.5, 0.6, 0.7), arm(0.5, 0.6), "3 and 2 seeds"),
        (arm(0.5, 0.6, 0.7)[0], arm(0.5, 0.6, 0.7), "two lists of runs"),
    ],
)
def test_a_comparison_over_too_few_or_unmatched_seeds_is_refused(a, b, problem):
    with pytest.raises(paired.PairingError, match=problem):
        paired.seed_differences(a, b)


def test_claims_over_seeds_take_two_groups_and_depend_on_every_run():
    values = {
        "a+b+c/episodes": arm(0.7, 0.72, 0.69),
        "d+e+f/episodes": arm(0.5, 0.52, 0.5),
    }
    condition = "seeds_low({a+b+c/episodes}, {d+e+f/episodes}) > 0.1"
    holds, _ = claims.evaluate(condition, values.get)
    assert holds
    assert claims.depends_on(condition, values) == list(values)
    with pytest.raises(claims.ClaimError, match="at least 3 training seeds"):
        claims.evaluate(
            "seeds_mean({a+b/episodes}, {d+e/episodes}) > 0",
            {"a+b/episodes": arm(0.7, 0.7), "d+e/episodes": arm(0.5, 0.5)}.get,
        )


def test_an_interval_over_seeds_that_spans_zero_can_still_fail():
    """No single seed moved alone takes zero out of a wide interval over three seeds,
    but every seed moved together does: the claim depends on both groups."""
    values = {
        "a+b+c/episodes": arm(0.62, 0.58, 0.52),
        "d+e+f/episodes": arm(0.6, 0.6, 0.6),
    }
    condition = (
        "seeds_low({a+b+c/episodes}, {d+e+f/episodes}) < 0"
        " < seeds_high({a+b+c/episodes}, {d+e+f/episodes})"
    )
    assert claims.evaluate(condition, values.get)[0]
    assert claims.depends_on(condition, values) == list(values)


def test_the_seeds_format_renders_mean_interval_and_each_seed(tmp_path):
    for run, rate in {
        "n0": 0.6,
        "n1": 0.55,
        "n2": 0.7,
        "o0": 0.5,
        "o1": 0.58,
        "o2": 0.62,
    }.items():
        write_run(
            tmp_path, run, [1] * round(100 * rate) + [0] * (100 - round(100 * rate))
        )
    text, stale = results.resolve(tmp_path, "ch", "n0+n1+n2/episodes:paired(o0+o1+o2)")
    mean, low, high = paired.seed_interval([0.10, -0.03, 0.08])
    assert text == (
        f"+5.0 points (95% interval over 3 seeds {100 * low:+.1f} to {100 * high:+.1f};"
        " per seed +10.0, -3.0, +8.0)"
    )
    assert stale
    with pytest.raises(results.MissingResult, match="at least 3 training seeds"):
        results.resolve(tmp_path, "ch", "n0+n1/episodes:paired(o0+o1)")
    with pytest.raises(results.MissingResult, match="does not exist"):
        results.resolve(tmp_path, "ch", "n0+n1+n2/episodes:paired(o0+o1+nope)")


def test_over_seeds_either_arm_may_be_other_evaluations_of_the_same_networks(tmp_path):
    """`A@n1+B@n1+C@n1/episodes:paired(A+B+C)`: each run's also.n1 against its own
    headline; and an OTHER arm of RUN@NAME reads those evaluations' episodes. Before,
    the @ was read as part of a folder name and the reference did not resolve."""
    rates = {"a": (0.6, 0.5), "b": (0.55, 0.58), "c": (0.7, 0.62)}
    for run, (rate, other) in rates.items():
        folder = tmp_path / "results" / "ch" / run
        folder.mkdir(parents=True)
        head = [1] * round(100 * rate) + [0] * (100 - round(100 * rate))
        also = [1] * round(100 * other) + [0] * (100 - round(100 * other))
        (folder / "metrics.json").write_text(
            json.dumps(
                {
                    "episodes": episodes(head),
                    "also": {"n1": {"episodes": episodes(also)}},
                }
            )
        )
    mean, low, high = paired.seed_interval([0.10, -0.03, 0.08])
    expected = (
        f"+5.0 points (95% interval over 3 seeds {100 * low:+.1f} to {100 * high:+.1f};"
        " per seed +10.0, -3.0, +8.0)"
    )
    text, _ = results.resolve(tmp_path, "ch", "a+b+c/episodes:paired(a@n1+b@n1+c@n1)")
    assert text == expected
    text, _ = results.resolve(tmp_path, "ch", "a@n1+b@n1+c@n1/episodes:paired(a+b+c)")
    assert text.startswith("-5.0 points")
    with pytest.raises(results.MissingResult, match="has no key 'also.n2.episodes'"):
        results.resolve(tmp_path, "ch", "a+b+c/episodes:paired(a@n2+b@n2+c@n2)")


def test_a_claim_over_run_at_name_seeds_is_as_fresh_as_its_runs(tmp_path):
    """A claim reading `A@n1+B@n1+C@n1` is stale only if A, B or C is: RUN@NAME is
    RUN's evaluation, with RUN's provenance (it was marked stale whatever the runs)."""
    from tools import provenance

    for run, rate in {"a": 0.6, "b": 0.55, "c": 0.7}.items():
        folder = tmp_path / "results" / "ch" / run
        folder.mkdir(parents=True)
        head = [1] * round(100 * rate) + [0] * (100 - round(100 * rate))
        (folder / "metrics.json").write_text(
            json.dumps(
                {
                    "episodes": episodes(head),
                    "also": {"n1": {"episodes": episodes(head)}},
                }
            )
        )
    condition = "seeds_mean({a@n1+b@n1+c@n1/episodes}, {a+b+c/episodes}) == 0"
    cache = {("ch", run): False for run in "abc"}  # each run fresh
    holds, _, stale = results.claim_holds(tmp_path, "ch", condition, cache)
    assert holds and not stale
    cache[("ch", "b")] = True  # one run stale: the claim is
    assert results.claim_holds(tmp_path, "ch", condition, cache)[2]
    assert provenance.stale(tmp_path, "ch", "a")  # without the cache: no provenance


def test_one_check_judges_each_claim_once_and_a_refused_one_stays_refused(
    tmp_path, monkeypatch
):
    """claim_holds remembers a condition's verdict in the check's cache (the page, the
    notebook and the claim check all ask), and its error too; without a cache it
    judges again."""
    for run, solved in {"a": 60, "b": 40}.items():
        folder = tmp_path / "results" / "ch" / run
        folder.mkdir(parents=True)
        outcomes = [1] * solved + [0] * (100 - solved)
        (folder / "metrics.json").write_text(
            json.dumps({"episodes": episodes(outcomes)})
        )
    judged = []
    real = claims.depends_on
    monkeypatch.setattr(
        claims, "depends_on", lambda *a, **k: judged.append(1) or real(*a, **k)
    )
    condition = "paired_low({a/episodes}, {b/episodes}) > 0"
    cache = {("ch", "a"): False, ("ch", "b"): False}
    first = results.claim_holds(tmp_path, "ch", condition, cache)
    assert first[0] and results.claim_holds(tmp_path, "ch", condition, cache) == first
    assert len(judged) == 1
    results.claim_holds(tmp_path, "ch", condition)  # no cache: judged again
    assert len(judged) == 2
    for _ in range(2):  # a reference that does not resolve, every time it is asked
        with pytest.raises(results.MissingResult, match="does not exist"):
            results.claim_holds(tmp_path, "ch", "{c/successes} > 1", cache)
