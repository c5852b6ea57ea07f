"""flags.py: the argparse types every chapter script shares, good values and bad."""

import argparse

import pytest

from curriculum.common.flags import finite, positive, seed


def test_positive_refuses_zero_negatives_nan_and_values_past_its_bound():
    parse = positive(int, most=8)
    assert parse("8") == 8
    for text, message in (
        ("0", "must be > 0"),
        ("-3", "must be > 0"),
        ("9", "must be at most 8"),
    ):
        with pytest.raises(argparse.ArgumentTypeError, match=message):
            parse(text)
    with pytest.raises(argparse.ArgumentTypeError, match="must be > 0"):
        positive(float)("nan")


def test_seed_takes_zero_to_just_under_2_to_the_62():
    assert seed("0") == 0 and seed(str(2**62 - 1)) == 2**62 - 1
    for text in ("-1", str(2**62)):
        with pytest.raises(
            argparse.ArgumentTypeError, match=r"must be in \[0, 2\*\*62\)"
        ):
            seed(text)
    with pytest.raises(ValueError):
        seed("1.5")  # argparse reports it as an invalid value


def test_finite_refuses_nan_and_infinities():
    assert finite("-0.5") == -0.5
    for text in ("nan", "inf", "-inf"):
        with pytest.raises(argparse.ArgumentTypeError, match="must be a finite number"):
            finite(text)
