"""A chapter's MyST prose -> Markdown that Jupyter and Colab render (for `python -m tools notebooks`).

Notebook front ends know CommonMark, `$math$` and some HTML, but no MyST directives or roles.
So, before jupytext splits the chapter into cells, every top-level directive outside the
region cells becomes plain Markdown:

- the zero2robot directives show what the page shows, resolved from results/ (a value, a
  table, the wall-clock tiers, an exercise card, a predict box whose answer sits in a
  `<details>`, the colophon); {colab} is dropped (the reader is already in the notebook);
- admonitions become quotes, dropdowns `<details>`, {math} `$$` blocks, and any other
  directive a one-line note that the element lives on the book's site;
- roles: {result} becomes its value, {math} `$...$`, any other role its text.

Directive text is parsed by myst-parser's own directive parser with the option specs in
tools/page_directives.py, exactly as the book build parses it. Code is never touched.
A result that does not resolve is a `chapter.md:LINE: ...` error, as it is in the build.
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

from docutils.parsers.rst.directives.misc import TestDirective
from myst_parser.parsers.directives import MarkupError, parse_directive_text

from tools import page_directives, results_store
from tools.chapter import MARKDOWN, Chapter, split_lines
from tools.errors import UserError
from tools.fingerprint import short

DIRECTIVE = re.compile(r"^\{(?P<name>[A-Za-z0-9_:.\-]+)\}\s*(?P<argument>.*)$")
ROLE = re.compile(r"(?<!`)\{(?P<name>[A-Za-z][A-Za-z0-9_:+.\-]*)\}`(?P<text>[^`]+)`")
MYST_ONLY_LINE = re.compile(r"^\s*(\([^()\s]+\)=|%.*)\s*$")  # `(target)=` labels and `% comments`
ADMONITIONS = {"note", "tip", "hint", "important", "warning", "caution", "attention", "danger", "error",
               "seealso", "admonition", "margin", "sidebar", "topic", "epigraph", "pull-quote"}
DROPDOWNS = {"dropdown", "toggle", "details"}
LITERAL_ROLES = {"code", "file", "command", "samp", "literal", "kbd", "program", "envvar", "option"}
STALE = " *(stale: the code changed since this run)*"


@dataclass
class Context:
    root: Path
    chapter: Chapter
    tiers: list[str]
    notes: list[str] = field(default_factory=list)  # what had no notebook form, for the command's output


def convert(text: str, context: Context, first_line: int = 1) -> str:
    """MyST text (whose line 1 is chapter line `first_line`) -> notebook Markdown."""
    lines = split_lines(text)
    tokens = MARKDOWN.parse(text)
    replaced: dict[int, tuple[int, str]] = {}  # start line -> (end line, replacement)
    verbatim: list[tuple[int, int]] = []
    for token in tokens:
        if token.map is None or token.type not in ("fence", "colon_fence", "code_block", "front_matter"):
            continue
        match = DIRECTIVE.match(token.info.strip()) if token.type in ("fence", "colon_fence") else None
        if match and match["name"] != "code-cell" and token.level == 0:
            replaced[token.map[0]] = (token.map[1], _directive(match["name"], match["argument"], token, context,
                                                              first_line + token.map[0]))
        else:
            verbatim.append(tuple(token.map))
    out, index = [], 0
    while index < len(lines):
        if index in replaced:
            end, replacement = replaced[index]
            if replacement.strip():  # its own block, with one blank line before and after
                if not _ends_blank(out):
                    out.append("\n")
                out.append(replacement.strip() + "\n\n")
            index = end
            while _ends_blank(out) and index < len(lines) and not lines[index].strip():
                index += 1  # the blank line is there already
            continue
        span = next(((start, end) for start, end in verbatim if start <= index < end), None)
        if span:
            out.extend(lines[index:span[1]])
            index = span[1]
            continue
        line = lines[index]
        if not MYST_ONLY_LINE.match(line):
            out.append(_roles(line, context, first_line + index))
        index += 1
    return "".join(out)


def _ends_blank(out: list[str]) -> bool:
    return not out or out[-1].endswith("\n\n") or not out[-1].strip()


def _roles(line: str, context: Context, number: int) -> str:
    def replace(match):
        name, text = match["name"], match["text"]
        if name == "result":
            return _value(text, context, number)
        if name == "math":
            return f"${text}$"
        if name in LITERAL_ROLES:
            return f"`{text}`"
        title = re.match(r"^(?P<title>.+?)\s*<[^<>]+>$", text)  # {ref}`the title <target>`
        return title["title"] if title else text
    return ROLE.sub(replace, line)


def _value(ref_text: str, context: Context, number: int) -> str:
    chapter = context.chapter
    try:
        ref = results_store.Ref.parse(ref_text)
        value = results_store.render(results_store.lookup(context.root, chapter.slug, ref), ref.fmt)
    except results_store.MissingResult as error:
        raise UserError(chapter.rel, number, f"missing result {ref_text!r}: {error}")
    return value + (STALE if results_store.run_is_stale(context.root, chapter.slug, ref.run) else "")


def _parse(name: str, argument: str, token, context: Context, number: int, strict: bool):
    """myst-parser's reading of the directive: (options, body lines, chapter line of the first body line)."""
    spec = page_directives.directive_class(name) if strict else TestDirective
    try:
        parsed = parse_directive_text(spec, argument, token.content, line=number)
    except MarkupError as error:
        raise UserError(context.chapter.rel, number, f"{{{name}}}: {error}")
    if strict and parsed.warnings:
        raise UserError(context.chapter.rel, parsed.warnings[0].lineno or number, f"{{{name}}}: {parsed.warnings[0].msg}")
    return parsed, number + 1 + parsed.body_offset


def _directive(name: str, argument: str, token, context: Context, number: int) -> str:
    if name in page_directives.SPECS:
        parsed, body_line = _parse(name, argument, token, context, number, strict=True)
        return RENDERERS[name](parsed.options, parsed.body, context, number, body_line)
    parsed, body_line = _parse(name, argument, token, context, number, strict=False)
    body = convert("\n".join(parsed.body) + "\n", context, body_line) if parsed.body else ""
    title = " ".join(parsed.arguments).strip()
    if name in ADMONITIONS:
        heading = f"**{name.capitalize()}**" if name != "admonition" else f"**{title}**"
        if title and name != "admonition":
            heading += f" · {title}"
        return _quote(heading + "\n\n" + body)
    if name in DROPDOWNS:
        return f"<details><summary>{title or 'Details'}</summary>\n\n{body.strip()}\n\n</details>"
    if name == "math":
        return "$$\n" + "\n".join(parsed.body).strip() + "\n$$"
    context.notes.append(f"{context.chapter.rel}:{number}: {{{name}}} has no notebook form; the notebook says so")
    return f"*(On the book's web page a `{name}` element stands here; it has no notebook form.)*"


def _quote(markdown: str) -> str:
    return "".join(f"> {line}".rstrip() + "\n" for line in markdown.strip().split("\n"))


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _results_table(options, body, context, number, body_line) -> str:
    try:
        runs, header, rows = page_directives.table_plan(options, body)
    except page_directives.DirectiveProblem as problem:
        line = number if problem.offset is None else body_line + problem.offset
        raise UserError(context.chapter.rel, line, problem.message)
    table = ["| | " + " | ".join(map(_cell, header)) + " |", "|---" * (len(header) + 1) + "|"]
    for offset, label, key in rows:
        values = [_value(f"{run}/{key}", context, body_line + offset) for run in runs]
        table.append(f"| {_cell(label)} | " + " | ".join(map(_cell, values)) + " |")
    return "\n".join(table)


def _wallclock(options, body, context, number, body_line) -> str:
    run, tiers = page_directives.wallclock_plan(options, context.tiers)
    try:
        rows = results_store.read_wallclock(context.root)
    except UserError as error:
        raise UserError(context.chapter.rel, number, str(error))
    entries = [f"- **{tier}**: {results_store.wallclock_entry(rows, context.chapter.slug or '', run, tier)[0]}"
               for tier in tiers]
    return "Wall-clock (from `results/wallclock.csv`):\n\n" + "\n".join(entries)


def _exercise_card(options, body, context, number, body_line) -> str:
    missing = page_directives.exercise_missing(options)
    if missing:
        raise UserError(context.chapter.rel, number, f"exercise-card: missing {', '.join(missing)}")
    head = f"**{options['title']}** · " if options.get("title") else ""
    parts = [f"{head}*{options['kind']}* · {options['time']}", f"**Objective:** {options['objective']}"]
    if body:
        parts.append(convert("\n".join(body) + "\n", context, body_line).strip())
    for label, key in (("Run", "run"), ("Check", "check")):
        parts.append(f"**{label}:**\n\n```bash\n{options[key]}\n```")
    return _quote("\n\n".join(parts))


def _predict(options, body, context, number, body_line) -> str:
    split = page_directives.predict_split(body)
    choices_text = "\n".join(body[:split]) + "\n"
    items = _first_bullet_list_items(choices_text)
    if not items:
        raise UserError(context.chapter.rel, number, "predict: list the options as a bullet list before `+++`")
    labels = page_directives.predict_labels(len(items))
    answer = None
    if "answer-from" in options:
        answer = _value(options["answer-from"], context, number).removesuffix(STALE)
    elif "answer" in options:
        answer = options["answer"]
    problem = page_directives.predict_problem(options, answer, labels)
    if problem:
        raise UserError(context.chapter.rel, number, problem)
    choice_lines = split_lines(choices_text)
    for label, item in zip(labels, items):  # "- text" -> "- **A.** text"
        first = item.map[0]
        choice_lines[first] = re.sub(r"^(\s*[-*+]\s+)", rf"\g<1>**{label}.** ", choice_lines[first], count=1)
    choices = convert("".join(choice_lines), context, body_line).strip()
    reveal = convert("\n".join(body[split + 1:]) + "\n", context, body_line + split + 1).strip()
    return ("**Predict, then commit:** pick the outcome you expect, then open the measured answer.\n\n"
            f"{choices}\n\n<details><summary>Reveal the measured answer</summary>\n\n"
            f"**Measured answer: {answer}**\n\n{reveal}\n\n</details>")


def _first_bullet_list_items(text: str) -> list:
    """The item tokens of the first top-level bullet list (what the page takes as the options)."""
    tokens = MARKDOWN.parse(text)
    start = next((i for i, t in enumerate(tokens) if t.type == "bullet_list_open" and t.level == 0), None)
    if start is None:
        return []
    end = next(i for i in range(start, len(tokens)) if tokens[i].type == "bullet_list_close" and tokens[i].level == 0)
    return [t for t in tokens[start:end] if t.type == "list_item_open" and t.level == 1]


def _colophon(options, body, context, number, body_line) -> str:
    entries = "\n".join(f"- `{region.id}` {short(region.digest)}" for region in context.chapter.regions.values())
    return ("**Colophon** · each code cell that starts with a region id is that region of a tangled file; "
            "these are their sha256 fingerprints, as on the page:\n\n" + entries)


def _colab(options, body, context, number, body_line) -> str:
    return ""  # the reader is in the notebook already


RENDERERS = {"results-table": _results_table, "wallclock": _wallclock, "exercise-card": _exercise_card,
             "predict": _predict, "colophon": _colophon, "colab": _colab}
