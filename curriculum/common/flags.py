"""Small argparse types shared by the chapter scripts."""

import argparse


def positive(kind, most=None):
    """An argparse ``type`` that parses with ``kind`` (int, float) and refuses values <= 0,
    and values above ``most`` when given (a size that could only exhaust memory, say)."""

    def parse(text):
        value = kind(text)
        if not value > 0:  # `not >` also refuses NaN
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        if most is not None and value > most:
            raise argparse.ArgumentTypeError(f"must be at most {most}, got {text}")
        return value

    return parse
