"""flags: the argparse types the chapter scripts share, through a real parser."""

import pytest

from curriculum.common import flags


def parse(kind, text, capsys):
    """TEXT parsed by an argparse parser whose --x has type KIND: (value, error line)."""
    import argparse

    parser = argparse.ArgumentParser(prog="t")
    parser.add_argument("--x", type=kind)
    try:
        return parser.parse_args(["--x", text]).x, None
    except SystemExit as stop:
        assert stop.code == 2
        return None, capsys.readouterr().err.strip().splitlines()[-1]


@pytest.mark.parametrize(
    "kind, text, value",
    [
        (flags.positive(int), "3", 3),
        (flags.positive(float), "1e-9", 1e-9),
        (flags.positive(int, most=8), "8", 8),
        (flags.seed, "0", 0),
        (flags.seed, str(2**62 - 1), 2**62 - 1),
        (flags.finite, "-1.5", -1.5),
    ],
)
def test_good_values_parse(capsys, kind, text, value):
    assert parse(kind, text, capsys) == (value, None)


@pytest.mark.parametrize(
    "kind, text, message",
    [
        (flags.positive(int), "0", "must be > 0, got 0"),
        (flags.positive(float), "-1", "must be > 0, got -1"),
        (flags.positive(float), "nan", "must be > 0, got nan"),
        (flags.positive(int, most=8), "9", "must be at most 8, got 9"),
        (flags.seed, "-1", "must be in [0, 2**62), got -1"),
        (flags.seed, str(2**62), f"must be in [0, 2**62), got {2**62}"),
        (flags.finite, "inf", "must be a finite number, got inf"),
        (flags.finite, "nan", "must be a finite number, got nan"),
    ],
)
def test_bad_values_are_one_usage_error_naming_the_flag(capsys, kind, text, message):
    value, line = parse(kind, text, capsys)
    assert value is None and line == f"t: error: argument --x: {message}", line
