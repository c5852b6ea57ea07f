"""What every chapter's exercise checks share.

Each chapter's ``exercises/suggested/checks.py`` is tangled from its page and imports
these, so a check reads the same way in every chapter: it fails in one line with no
traceback (``wrong``), imports an exercise file without running its ``main()``
(``load``), and judges a predict-then-run exercise the same way
(``check_predicted_run``): the prediction is filled in, the run recorded that same
prediction, and what the run printed is what its metrics say.
"""

import importlib.util
import json
from pathlib import Path

import pytest


def wrong(message: str):
    """Fail with one line, no traceback: the line is the whole report."""
    pytest.fail(message, pytrace=False)


def load(path: Path):
    """Import an exercise file as a module; its main() stays unrun."""
    if not path.is_file():
        wrong(f"{path.name}: no such file in {path.parent}")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    problem = None
    try:
        spec.loader.exec_module(module)
    except Exception as error:
        problem = f"{path.name} does not import: {type(error).__name__}: {error}"
    if problem:
        wrong(problem)  # outside `except`, so pytest shows no chained traceback
    return module


def check_predicted_run(name: str, script: Path, out: Path, valid) -> dict:
    """The predict-then-run exercise NAME (file SCRIPT, run into folder OUT) is done:
    its PREDICTION passes VALID (a function giving a problem or None), the run's
    metrics.json recorded that same prediction, and its summary.txt is what the
    script's summary(metrics) prints. Returns the run's metrics."""
    module = load(script)
    problem = valid(module.PREDICTION)
    if problem:
        wrong(f"{name}: PREDICTION is not filled in: {problem}")
    for path in (out / "metrics.json", out / "summary.txt"):
        if not path.is_file():
            wrong(f"{name}: no {path}: run {script.name} first (its card)")
    try:
        metrics = json.loads((out / "metrics.json").read_text())
    except json.JSONDecodeError as error:
        metrics, problem = None, f"{name}: {out}/metrics.json is not JSON ({error})"
    if problem:
        wrong(problem)
    if metrics.get("prediction") != module.PREDICTION:
        wrong(
            f"{name}: the run in {out} recorded PREDICTION = "
            f"{metrics.get('prediction')!r}, the file says {module.PREDICTION!r}: "
            "predict first, then rerun"
        )
    try:
        expected = module.summary(metrics)
    except (KeyError, TypeError, IndexError) as error:
        expected, problem = None, f"{name}: {out}/metrics.json lacks {error!r}: rerun"
    if problem:
        wrong(problem)
    if (out / "summary.txt").read_text() != expected:
        wrong(
            f"{name}: {out}/summary.txt (what the run printed) does not agree with "
            "its metrics.json: rerun"
        )
    return metrics
