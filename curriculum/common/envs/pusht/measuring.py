"""The two ends of a script that measures one thing into OUT/metrics.json.

evaluate_expert.py (the expert's success), demo_coverage.py (where the demos' block
went) and demo_set.py (what `make demos` writes) are chapter 1.1's reference runs of
that kind: `metrics_parser` is their parser with --out declared, and `write_metrics`
their last step.
"""

import argparse
import json
from pathlib import Path

from curriculum.common.atomic import write_text_atomically


def folder(text):
    """An argparse ``type`` for a folder to write into: a path that is not a file."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    return path


def metrics_parser(prog: str, doc: str) -> argparse.ArgumentParser:
    """The script's parser, its --out already declared; the description is the first
    paragraph of ``doc``."""
    parser = argparse.ArgumentParser(prog=prog, description=doc.split("\n\n")[0])
    parser.add_argument(
        "--out", type=folder, required=True, help="folder for metrics.json"
    )
    return parser


def write_metrics(out: Path, metrics: dict, summary: str) -> int:
    """OUT/metrics.json written atomically (OUT made if need be), as every metrics.json
    is kept so that reruns compare byte for byte: indented by 2, keys sorted, one final
    newline. Then ``summary`` is printed with where it went. Returns 0, the exit status.
    """
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(metrics, indent=2, sort_keys=True) + "\n"
    path = write_text_atomically(out / "metrics.json", text)
    print(f"{summary}; wrote {path}")
    return 0
