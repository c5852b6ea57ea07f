"""Claim conditions and Wilson intervals (tools/claims.py)."""

import math

import pytest

from tools.claims import ClaimError, evaluate, references
from tools.rates import wilson_interval

RESULTS = {
    "narrow/lost.far": 8,
    "narrow/lost.near": 2,
    "full/successes": 31,
    "full/eval_episodes": 50,
    "narrow/successes": 18,
    "full/normalize": "full",
}


def resolve(ref):
    return RESULTS[ref]


def test_wilson_interval_matches_the_closed_form_for_31_of_50():
    low, high = wilson_interval(31, 50)
    # Wilson (1927): (p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), z = 1.96
    assert (round(low, 4), round(high, 4)) == (0.4815, 0.7414)


def test_wilson_interval_stays_inside_0_and_1_at_the_extremes():
    assert wilson_interval(0, 50)[0] == 0.0 and wilson_interval(50, 50)[1] == 1.0
    assert 0 < wilson_interval(0, 50)[1] < 0.1


def test_wilson_interval_narrows_as_trials_grow():
    widths = [
        math.fsum((-wilson_interval(n // 2, n)[0], wilson_interval(n // 2, n)[1]))
        for n in (10, 50, 500)
    ]
    assert widths == sorted(widths, reverse=True)


@pytest.mark.parametrize("k, n", [(-1, 10), (11, 10), (0, 0)])
def test_wilson_interval_refuses_impossible_counts(k, n):
    with pytest.raises(ValueError, match="Wilson interval needs"):
        wilson_interval(k, n)


def test_a_true_condition_holds_and_reports_the_values_it_read():
    holds, values = evaluate("{narrow/lost.far} > 2 * {narrow/lost.near}", resolve)
    assert holds is True
    assert values == {"narrow/lost.far": 8, "narrow/lost.near": 2}


def test_a_false_condition_does_not_hold():
    assert evaluate("{narrow/lost.far} < {narrow/lost.near}", resolve)[0] is False


def test_chained_comparisons_and_boolean_operators():
    assert evaluate(
        "0 < {narrow/lost.near} < {narrow/lost.far} and not 1 > 2", resolve
    )[0]
    assert not evaluate("{narrow/lost.near} > 5 or {narrow/lost.far} > 9", resolve)[0]


def test_interval_overlap_is_available_to_conditions():
    condition = (
        "intervals_overlap({full/successes}, {full/eval_episodes}, "
        "{narrow/successes}, {full/eval_episodes})"
    )
    # 31/50 is [0.48, 0.74]; 18/50 is [0.24, 0.50]: they overlap.
    assert evaluate(condition, resolve)[0] is True
    assert not evaluate(condition.replace("{narrow/successes}", "5"), resolve)[0]


def test_references_are_listed_once_in_order():
    assert references("{a/x} + {b/y} > {a/x}") == ["a/x", "b/y"]


@pytest.mark.parametrize(
    "condition, message",
    [
        ("__import__('os').system('true')", "is not allowed"),
        ("{narrow/lost.far}.real > 1", "is not allowed"),
        ("{narrow/lost.far} +", "is not an expression"),
        ("{narrow/lost.far} + 1", "not true or false"),
        ("{full/normalize} == 1", "not a number"),
    ],
)
def test_a_condition_outside_the_language_is_refused_with_its_text(condition, message):
    with pytest.raises(ClaimError, match=message):
        evaluate(condition, resolve)


def test_an_unresolvable_reference_raises_from_the_resolver():
    with pytest.raises(KeyError):
        evaluate("{nowhere/key} > 1", resolve)
