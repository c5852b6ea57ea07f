"""What each zero2robot directive takes, in one place (no Sphinx import here).

Two renderers read these: the Sphinx extension (book/_ext), which turns a directive into
HTML, and `python -m tools notebooks`, which turns it into notebook Markdown. Both parse
a directive's text with myst-parser's own directive parser and these option specs, so a
page and its notebook cannot read the same directive differently. Syntax:
tools/README.md.
"""

import functools
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass

from docutils.parsers.rst import Directive, directives
from docutils.parsers.rst.directives.misc import TestDirective
from myst_parser.parsers.directives import MarkupError, parse_directive_text

from tools.chapter import MARKDOWN, split_lines
from tools.errors import UserError
from tools.fences import DIRECTIVE  # a fence's info string

# not inside inline code
ROLE = re.compile(r"(?<!`)\{(?P<name>[A-Za-z][A-Za-z0-9_:+.\-]*)\}`(?P<text>[^`]+)`")

# summary: a last column, mean ± sd over the runs
RESULTS_TABLE = {
    "runs": directives.unchanged_required,
    "header": directives.unchanged,
    "summary": directives.unchanged,
}
WALLCLOCK = {"run": directives.unchanged, "tiers": directives.unchanged}
EXERCISE_CARD = {
    "kind": directives.unchanged_required,
    "title": directives.unchanged,
    "objective": directives.unchanged_required,
    "run": directives.unchanged_required,
    "check": directives.unchanged_required,
    "time": directives.unchanged_required,
}
EXERCISE_REQUIRED = ("kind", "objective", "run", "check", "time")
PREDICT = {"answer": directives.unchanged, "answer-from": directives.unchanged}
PREDICT_SEPARATOR = "+++"  # options above it, the revealed answer below
CLAIM = {"holds": directives.unchanged_required, "differs": directives.unchanged}
PLOT = {
    "runs": directives.unchanged,
    "labels": directives.unchanged,
    "bins": directives.unchanged,
    "x": directives.unchanged,
    "xlabel": directives.unchanged,
    "series": directives.unchanged,
    "trials": directives.unchanged,
    "alt": directives.unchanged_required,
}
PLOT_KINDS = (
    "loss-curves",
    "success-by-distance",
    "success-by-shove",
    "learning-curve",
)
# The playground's (book/_ext/playground.py). Not in SPECS: it holds no prose or results
# reference to read, and it has no notebook form (the notebook says so).
PLAYGROUND = {
    "policy": directives.unchanged_required,
    "coverage": directives.unchanged_required,
    "mode": directives.unchanged_required,  # policy (the default) or teleop
}

# name -> (option spec, takes content[, required arguments])
SPECS = {
    "claim": (CLAIM, True),
    "plot": (PLOT, True, 1),
    "results-table": (RESULTS_TABLE, True),
    "wallclock": (WALLCLOCK, False),
    "exercise-card": (EXERCISE_CARD, True),
    "predict": (PREDICT, True),
    "run-costs": ({}, False),  # tools/costs.py's table of what the runs cost
    "colophon": ({}, False),
    "colab": ({}, False),
    "repository": ({}, False),
}


def directive_class(name: str) -> type[Directive]:
    """A bare docutils Directive with NAME's option spec: what myst-parser needs to
    parse NAME's text."""
    option_spec, has_content, *arguments = SPECS[name]
    return type(
        f"Spec_{name.replace('-', '_')}",
        (Directive,),
        {
            "option_spec": option_spec or None,
            "has_content": has_content,
            "required_arguments": sum(arguments),
        },
    )


class DirectiveProblem(Exception):
    """A directive used wrongly; `offset` is the content line (0-based) it is about, or
    None."""

    def __init__(self, message: str, offset: int | None = None):
        self.message, self.offset = message, offset
        super().__init__(message)


def table_plan(
    options: dict, content: list[str]
) -> tuple[list[str], list[str], list[tuple[int, str, str]]]:
    """results-table: (runs, column labels, [(content offset, row label,
    KEY[:FORMAT])]).

    Raises DirectiveProblem for the first mistake.
    """
    runs = (options.get("runs") or "").split()
    header = (
        [h.strip() for h in options["header"].split(",")]
        if options.get("header")
        else runs
    )
    if not runs or len(header) != len(runs):
        raise DirectiveProblem(
            "results-table: give `:runs:` and, optionally, one `:header:` label per run"
        )
    rows = []
    for offset, line in enumerate(content):
        if not line.strip():
            continue
        if "=" not in line:
            raise DirectiveProblem(
                f"results-table: row {line.strip()!r} must be `LABEL = KEY[:FORMAT]`",
                offset,
            )
        label, key = (part.strip() for part in line.split("=", 1))
        rows.append((offset, label, key))
    return runs, header, rows


def claim_plan(options: dict, content: list[str]) -> tuple[str, str]:
    """claim: (condition, sentence). The sentence is the content; the condition
    `:holds:`."""
    sentence = " ".join(line.strip() for line in content if line.strip())
    if not options.get("holds") or not sentence:
        raise DirectiveProblem(
            "claim: give the condition as `:holds:` and the sentence as content"
        )
    return options["holds"], sentence


@dataclass
class PlotPlan:
    kind: str
    runs: list[str]
    labels: list[str]
    options: dict
    # success-by-distance: the bin edges, finite and increasing
    bins: list[float] | None = None
    # learning-curve: the runs of each series (`:runs: A B C | D E F`), in order
    groups: list[list[str]] | None = None


def plot_plan(arguments: list[str], options: dict) -> PlotPlan:
    """plot: which kind, which runs (one series each), their labels; raises
    DirectiveProblem."""
    kind = arguments[0] if arguments else ""
    if kind not in PLOT_KINDS:
        raise DirectiveProblem(
            f"plot: kind {kind!r} is not one of {', '.join(PLOT_KINDS)}"
        )
    tokens = (options.get("runs") or "").split()
    runs = [token for token in tokens if token != "|"]
    groups = None
    if kind == "learning-curve":  # one series per `|`-separated group of runs
        groups = [group.split() for group in " ".join(tokens).split("|")]
        if not all(groups):
            raise DirectiveProblem("plot: an empty group of runs between `|`s")
    elif "|" in tokens:
        raise DirectiveProblem("plot: `|` separates series only in learning-curve")
    series = groups or (options.get("series") or "").split()
    labels = (
        [label.strip() for label in options["labels"].split(",")]
        if options.get("labels")
        else None
    )
    wanted = series if kind in ("success-by-shove", "learning-curve") else runs
    if not wanted or (kind == "success-by-shove" and len(runs) != 1):
        raise DirectiveProblem(
            "plot: give `:runs:` (success-by-shove: one run and its `:series:` keys)"
        )
    if not options.get("alt"):
        raise DirectiveProblem(
            "plot: give `:alt:`, a sentence saying what the figure shows"
        )
    if labels is not None and len(labels) != len(wanted):
        raise DirectiveProblem(
            f"plot: {len(wanted)} series but {len(labels)} `:labels:`"
        )
    bins = (
        _bins(options.get("bins") or DEFAULT_BINS)
        if kind == "success-by-distance"
        else None
    )
    labels = labels or ([" ".join(group) for group in groups] if groups else wanted)
    return PlotPlan(kind, runs, labels, options, bins, groups)


DEFAULT_BINS = "0 0.06 0.12 0.18 0.3"


def _bins(text: str) -> list[float]:
    """`:bins:` as edges: at least two finite numbers, strictly increasing (else
    DirectiveProblem)."""
    try:
        edges = [float(edge) for edge in text.split()]
    except ValueError:
        edges = []
    if (
        len(edges) < 2
        or not all(math.isfinite(edge) for edge in edges)
        or any(b <= a for a, b in zip(edges, edges[1:], strict=False))
    ):
        raise DirectiveProblem(
            "plot: `:bins:` must be two or more finite numbers in increasing order,"
            f" not {text!r}"
        )
    return edges


def walk(
    text: str, rel: str, first_line: int = 1
) -> Iterator[tuple["Found", object, int]]:
    """(block, its parsed text, its body's first chapter line) for every directive of a
    MyST text, nested ones too (a plot in a dropdown), in page order."""
    found, _ = blocks(text, first_line)
    for block in found:
        parsed, body_line = read(
            block.name,
            block.argument,
            block.token.content,
            rel,
            block.line,
            block.name in SPECS,
        )
        yield block, parsed, body_line
        if parsed.body:
            yield from walk("\n".join(parsed.body) + "\n", rel, body_line)


def claims(text: str, rel: str, first_line: int = 1) -> Iterator[tuple[int, str, str]]:
    """(chapter line, condition, sentence) of every claim block of a MyST text, nested
    ones too (a claim in a predict reveal)."""
    found, _ = blocks(text, first_line)
    for block in found:
        strict = block.name in SPECS
        parsed, body_line = read(
            block.name, block.argument, block.token.content, rel, block.line, strict
        )
        if block.name != "claim":
            if parsed.body:
                yield from claims("\n".join(parsed.body) + "\n", rel, body_line)
            continue
        try:
            condition, sentence = claim_plan(parsed.options, parsed.body)
        except DirectiveProblem as problem:
            raise UserError(rel, block.line, problem.message) from None
        yield block.line, condition, sentence


def wallclock_plan(options: dict, default_tiers: list[str]) -> tuple[str, list[str]]:
    """wallclock: (run, tiers)."""
    return options.get("run") or "default", (
        options.get("tiers") or ""
    ).split() or list(default_tiers)


COMMAND_COLUMNS = 88  # what a code panel shows at 1280 px (book/_static/zero2robot.css)


def shell_lines(command: str, width: int = COMMAND_COLUMNS) -> str:
    """A one-line shell command as continuation lines of at most WIDTH columns: breaks
    between arguments (`\\`, then 4 spaces), never between a flag and its value; a path
    longer than a line breaks after a `/`, going on at column 0 (the shell joins `\\` +
    newline to nothing).
    """
    groups = []
    for word in command.split():  # `--seed 0` is one unit: `--` and `seed 0` never part
        if groups and groups[-1][0] == "-" and " " not in groups[-1] and word[0] != "-":
            groups[-1] += " " + word
        else:
            groups.append(word)
    out, line = [], groups[0] if groups else ""
    for group in groups[1:]:
        if len(line) + 1 + len(group) + 2 <= width:
            line += " " + group
            continue
        if 4 + len(group) + 2 <= width:
            out.append(line + " \\")
            line = "    " + group
            continue
        # a path that fits no line: as much as fits here, the rest below
        head = line + " "
        while (
            len(head) + len(group) + 2 > width and "/" in group[: width - 1 - len(head)]
        ):
            cut = group.rindex("/", 0, width - 1 - len(head)) + 1
            out.append(head + group[:cut] + "\\")
            head, group = "", group[cut:]
        line = head + group
    return "\n".join([*out, line])


def exercise_missing(options: dict) -> list[str]:
    return [key for key in EXERCISE_REQUIRED if not options.get(key)]


def predict_split(content: list[str]) -> int:
    """Index of the `+++` line that separates the options from the reveal (len(content)
    if none)."""
    return next(
        (i for i, line in enumerate(content) if line.strip() == PREDICT_SEPARATOR),
        len(content),
    )


def predict_labels(count: int) -> list[str]:
    return [chr(ord("A") + i) for i in range(count)]


def predict_problem(options: dict, answer: str | None, labels: list[str]) -> str | None:
    """Why a predict box cannot show its answer, or None."""
    if "answer" not in options and "answer-from" not in options:
        return "predict: give `:answer:` or `:answer-from: RUN/KEY`"
    if answer is not None and answer not in labels:
        return f"predict: answer {answer!r} is not one of {', '.join(labels)}"
    return None


@dataclass
class Found:
    """One top-level directive of a MyST text, as myst-parser reads it."""

    name: str
    argument: str
    token: object  # the markdown-it fence token
    line: int  # chapter line of its opening fence


def read(name: str, argument: str, content: str, rel: str, number: int, strict: bool):
    """myst-parser's reading of a directive's text: (parsed, chapter line of its first
    body line).

    strict: NAME is one of ours (SPECS), so its options are checked; otherwise any
    option passes. The one directive reader of the toolchain (the book's Sphinx build
    uses myst-parser too).
    """
    spec = directive_class(name) if strict else TestDirective
    repeated = _repeated_option(content)
    if repeated is not None:
        option, offset, first = repeated
        raise UserError(
            rel,
            number + 1 + offset,
            f"{{{name}}}: option `:{option}:` is given twice (first on line"
            f" {number + 1 + first}); myst-parser would keep only the last, so give it"
            " once",
        )
    try:
        parsed = parse_directive_text(spec, argument, content, line=number)
    except MarkupError as error:
        raise UserError(rel, number, f"{{{name}}}: {error}") from None
    if strict and parsed.warnings:
        raise UserError(
            rel,
            parsed.warnings[0].lineno or number,
            f"{{{name}}}: {parsed.warnings[0].msg}",
        )
    return parsed, number + 1 + parsed.body_offset


def _repeated_option(content: str) -> tuple[str, int, int] | None:
    """(option, its content line, the line it was first given on) for the first option a
    directive's option block gives twice, or None. myst-parser reads the `:key: value`
    lines (and a `---` YAML block) into a dict, so the last would silently win."""
    lines = content.splitlines()
    if content.startswith("---"):
        end = next(
            (i for i in range(1, len(lines)) if lines[i].startswith("---")), len(lines)
        )
        keys = []
        for offset in range(1, end):  # top-level YAML keys: `key:` at column 0
            match = re.match(r"^([A-Za-z0-9_\-]+)\s*:", lines[offset])
            if match:
                keys.append((match[1], offset))
    else:
        keys = []
        for offset, line in enumerate(lines):
            if not line.lstrip().startswith(":"):
                break
            match = re.match(r"^:([^:\s][^:]*):(\s|$)", line.lstrip())
            if match:
                keys.append((match[1].strip(), offset))
    seen = {}
    for key, offset in keys:
        if key in seen:
            return key, offset, seen[key]
        seen[key] = offset
    return None


@functools.lru_cache(maxsize=64)
def _tokens(text: str) -> tuple:
    """markdown-it's tokens of a text, remembered: every check reads the chapter's
    blocks again. Read-only to callers (no one changes a token)."""
    return tuple(MARKDOWN.parse(text))


def blocks(text: str, first_line: int = 1) -> tuple[list[Found], list[tuple[int, int]]]:
    """(top-level directives other than code cells, [start, end) line spans of code and
    front matter)."""
    found, verbatim = [], []
    for token in _tokens(text):
        if token.map is None or token.type not in (
            "fence",
            "colon_fence",
            "code_block",
            "front_matter",
        ):
            continue
        match = (
            DIRECTIVE.match(token.info.strip())
            if token.type in ("fence", "colon_fence")
            else None
        )
        if match and match["name"] != "code-cell" and token.level == 0:
            found.append(
                Found(
                    match["name"], match["argument"], token, first_line + token.map[0]
                )
            )
        else:
            verbatim.append(tuple(token.map))
    return found, verbatim


def result_references(
    text: str, rel: str, first_line: int = 1
) -> Iterator[tuple[int, str]]:
    """(chapter line, RUN/KEY[:FORMAT] text) for every value a MyST text renders from
    results/: `{result}` roles in prose, results-table cells, and predict's
    `:answer-from:`; nested directives too.
    """
    found, verbatim = blocks(text, first_line)
    inside = set()
    for block in found:
        inside.update(range(block.token.map[0], block.token.map[1]))
        strict = block.name in SPECS
        parsed, body_line = read(
            block.name, block.argument, block.token.content, rel, block.line, strict
        )
        if block.name == "results-table":
            try:
                runs, _, rows = table_plan(parsed.options, parsed.body)
            except DirectiveProblem:
                runs, rows = [], []
            for offset, _, key in rows:
                yield from ((body_line + offset, f"{run}/{key}") for run in runs)
                # the last column: over all the table's runs
                if parsed.options.get("summary"):
                    yield body_line + offset, f"{'+'.join(runs)}/{key}"
            continue
        if block.name == "predict" and "answer-from" in parsed.options:
            yield block.line, parsed.options["answer-from"]
        if parsed.body:
            yield from result_references("\n".join(parsed.body) + "\n", rel, body_line)
    for start, end in verbatim:
        inside.update(range(start, end))
    for index, line in enumerate(split_lines(text)):
        if index not in inside:
            for match in ROLE.finditer(line):
                if match["name"] == "result":
                    yield first_line + index, match["text"]
