"""Small argparse types shared by the chapter scripts."""

import argparse
import math


def positive(kind, most=None):
    """An argparse ``type`` that parses with ``kind`` (int, float) and refuses values <=
    0, and values above ``most`` when given (a size that could only exhaust memory,
    say).
    """

    def parse(text):
        value = kind(text)
        if not value > 0:  # `not >` also refuses NaN
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        if most is not None and value > most:
            raise argparse.ArgumentTypeError(f"must be at most {most}, got {text}")
        return value

    return parse


SEED_LIMIT = 2**62  # numpy and torch both take it, with room to spare


def seed(text):
    """An argparse ``type`` for --seed: an int in [0, 2**62)."""
    value = int(text)
    if not 0 <= value < SEED_LIMIT:
        raise argparse.ArgumentTypeError(f"must be in [0, 2**62), got {text}")
    return value


def finite(text):
    """An argparse ``type`` for a float that must be a finite number (no nan, no
    inf)."""
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return value
