"""What each zero2robot directive takes, in one place (no Sphinx import here).

Two renderers read these: the Sphinx extension (book/_ext), which turns a directive into
HTML, and `python -m tools notebooks`, which turns it into notebook Markdown. Both parse a
directive's text with myst-parser's own directive parser and these option specs, so a page and
its notebook cannot read the same directive differently. Syntax: tools/README.md.
"""

from docutils.parsers.rst import Directive, directives

RESULTS_TABLE = {"runs": directives.unchanged_required, "header": directives.unchanged}
WALLCLOCK = {"run": directives.unchanged, "tiers": directives.unchanged}
EXERCISE_CARD = {"kind": directives.unchanged_required, "title": directives.unchanged,
                 "objective": directives.unchanged_required, "run": directives.unchanged_required,
                 "check": directives.unchanged_required, "time": directives.unchanged_required}
EXERCISE_REQUIRED = ("kind", "objective", "run", "check", "time")
PREDICT = {"answer": directives.unchanged, "answer-from": directives.unchanged}
PREDICT_SEPARATOR = "+++"  # options above it, the revealed answer below

# name -> (option spec, takes content)
SPECS = {
    "results-table": (RESULTS_TABLE, True),
    "wallclock": (WALLCLOCK, False),
    "exercise-card": (EXERCISE_CARD, True),
    "predict": (PREDICT, True),
    "colophon": ({}, False),
    "colab": ({}, False),
}


def directive_class(name: str) -> type[Directive]:
    """A bare docutils Directive with NAME's option spec: what myst-parser needs to parse NAME's text."""
    option_spec, has_content = SPECS[name]
    return type(f"Spec_{name.replace('-', '_')}", (Directive,), {"option_spec": option_spec or None,
                                                                 "has_content": has_content})


class DirectiveProblem(Exception):
    """A directive used wrongly; `offset` is the content line (0-based) it is about, or None."""

    def __init__(self, message: str, offset: int | None = None):
        self.message, self.offset = message, offset
        super().__init__(message)


def table_plan(options: dict, content: list[str]) -> tuple[list[str], list[str], list[tuple[int, str, str]]]:
    """results-table: (runs, column labels, [(content offset, row label, KEY[:FORMAT])]).

    Raises DirectiveProblem for the first mistake.
    """
    runs = (options.get("runs") or "").split()
    header = [h.strip() for h in options["header"].split(",")] if options.get("header") else runs
    if not runs or len(header) != len(runs):
        raise DirectiveProblem("results-table: give `:runs:` and, optionally, one `:header:` label per run")
    rows = []
    for offset, line in enumerate(content):
        if not line.strip():
            continue
        if "=" not in line:
            raise DirectiveProblem(f"results-table: row {line.strip()!r} must be `LABEL = KEY[:FORMAT]`", offset)
        label, key = (part.strip() for part in line.split("=", 1))
        rows.append((offset, label, key))
    return runs, header, rows


def wallclock_plan(options: dict, default_tiers: list[str]) -> tuple[str, list[str]]:
    """wallclock: (run, tiers)."""
    return options.get("run") or "default", (options.get("tiers") or "").split() or list(default_tiers)


def exercise_missing(options: dict) -> list[str]:
    return [key for key in EXERCISE_REQUIRED if not options.get(key)]


def predict_split(content: list[str]) -> int:
    """Index of the `+++` line that separates the options from the reveal (len(content) if none)."""
    return next((i for i, line in enumerate(content) if line.strip() == PREDICT_SEPARATOR), len(content))


def predict_labels(count: int) -> list[str]:
    return [chr(ord("A") + i) for i in range(count)]


def predict_problem(options: dict, answer: str | None, labels: list[str]) -> str | None:
    """Why a predict box cannot show its answer, or None."""
    if "answer" not in options and "answer-from" not in options:
        return "predict: give `:answer:` or `:answer-from: RUN/KEY`"
    if answer is not None and answer not in labels:
        return f"predict: answer {answer!r} is not one of {', '.join(labels)}"
    return None
