"""Small argparse types shared by the chapter scripts."""

import argparse


def positive(kind):
    """An argparse ``type`` that parses with ``kind`` (int, float) and refuses values <= 0."""

    def parse(text):
        value = kind(text)
        if not value > 0:  # `not >` also refuses NaN
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value

    return parse
