"""MyST -> notebook Markdown: a chapter's prose as a notebook can show it.

tools/notebooks.py calls `convert` for step 1 of making a notebook: every `{result}`
role is resolved (a stale value marked with provenance.STALE_NOTE), MyST-only lines
dropped, and each of the page's own directives rendered in Markdown (tables, claims,
cards, predict, plots as images, admonitions as quotes).
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

from tools import directives, provenance, results
from tools.chapter import MARKDOWN, Chapter, split_lines
from tools.errors import UserError
from tools.fences import ADMONITIONS
from tools.fingerprint import short

STALE = f" *({provenance.STALE_NOTE})*"  # how a notebook marks a stale value
# `(target)=` labels and `% comments`
MYST_ONLY_LINE = re.compile(r"^\s*(\([^()\s]+\)=|%.*)\s*$")
DROPDOWNS = {"dropdown", "toggle", "details"}
LITERAL_ROLES = {
    "code",
    "file",
    "command",
    "samp",
    "literal",
    "kbd",
    "program",
    "envvar",
    "option",
}


@dataclass
class Context:
    root: Path
    chapter: Chapter
    tiers: list[str]
    # what had no notebook form, for the command's output
    notes: list[str] = field(default_factory=list)
    # {(slug, run): stale?} for results.resolve
    stale_cache: dict = field(default_factory=dict)
    # False: a plot's image is its inputs' seal only (see plots.from_results)
    draw: bool = True


def convert(text: str, context: Context, first_line: int = 1) -> str:
    """MyST text (whose line 1 is chapter line `first_line`) -> notebook Markdown."""
    lines = split_lines(text)
    found, verbatim = directives.blocks(text, first_line)
    replaced: dict[int, tuple[int, str]] = {  # start line -> (end line, replacement)
        block.token.map[0]: (
            block.token.map[1],
            _directive(block.name, block.argument, block.token, context, block.line),
        )
        for block in found
    }
    out, index = [], 0
    while index < len(lines):
        if index in replaced:
            end, replacement = replaced[index]
            # its own block, with one blank line before and after
            if replacement.strip():
                if not _ends_blank(out):
                    out.append("\n")
                out.append(replacement.strip() + "\n\n")
            index = end
            while _ends_blank(out) and index < len(lines) and not lines[index].strip():
                index += 1  # the blank line is there already
            continue
        span = next(
            ((start, end) for start, end in verbatim if start <= index < end), None
        )
        if span:
            out.extend(lines[index : span[1]])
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
        # {ref}`the title <target>`
        title = re.match(r"^(?P<title>.+?)\s*<[^<>]+>$", text)
        return title["title"] if title else text

    return directives.ROLE.sub(replace, line)


def _value(ref_text: str, context: Context, number: int) -> str:
    try:
        value, stale = results.resolve(
            context.root, context.chapter.slug, ref_text, context.stale_cache
        )
    except results.MissingResult as error:
        raise UserError(
            context.chapter.rel, number, f"missing result {ref_text!r}: {error}"
        ) from None
    return value + (STALE if stale else "")


def _parse(
    name: str, argument: str, token, context: Context, number: int, strict: bool
):
    return directives.read(
        name, argument, token.content, context.chapter.rel, number, strict
    )


def _directive(name: str, argument: str, token, context: Context, number: int) -> str:
    if name in directives.SPECS:
        parsed, body_line = _parse(name, argument, token, context, number, strict=True)
        options = {**parsed.options, "_arguments": parsed.arguments}  # plot: its kind
        return RENDERERS[name](options, parsed.body, context, number, body_line)
    parsed, body_line = _parse(name, argument, token, context, number, strict=False)
    body = (
        convert("\n".join(parsed.body) + "\n", context, body_line)
        if parsed.body
        else ""
    )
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
    context.notes.append(
        f"{context.chapter.rel}:{number}: {{{name}}} has no notebook form; the notebook"
        " says so"
    )
    return (
        f"*(On the book's web page a `{name}` element stands here; it has no notebook"
        " form.)*"
    )


def _quote(markdown: str) -> str:
    return "".join(f"> {line}".rstrip() + "\n" for line in markdown.strip().split("\n"))


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _results_table(options, body, context, number, body_line) -> str:
    try:
        runs, header, rows = directives.table_plan(options, body)
    except directives.DirectiveProblem as problem:
        line = number if problem.offset is None else body_line + problem.offset
        raise UserError(context.chapter.rel, line, problem.message) from None
    summary = options.get("summary")
    header = header + ([summary] if summary else [])
    table = [
        "| | " + " | ".join(map(_cell, header)) + " |",
        "|---" * (len(header) + 1) + "|",
    ]
    for offset, label, key in rows:
        values = [_value(f"{run}/{key}", context, body_line + offset) for run in runs]
        if summary:  # mean ± sd over the table's runs
            values.append(
                _value(f"{'+'.join(runs)}/{key}", context, body_line + offset)
            )
        table.append(f"| {_cell(label)} | " + " | ".join(map(_cell, values)) + " |")
    return "\n".join(table)


def _wallclock(options, body, context, number, body_line) -> str:
    run, tiers = directives.wallclock_plan(options, context.tiers)
    try:
        rows = results.read_wallclock(context.root)
    except UserError as error:
        raise UserError(context.chapter.rel, number, str(error)) from None
    entries = [
        f"- **{tier}**:"
        f" {results.wallclock_entry(rows, context.chapter.slug or '', run, tier)[0]}"
        for tier in tiers
    ]
    return "Wall-clock (from `results/wallclock.csv`):\n\n" + "\n".join(entries)


def _exercise_card(options, body, context, number, body_line) -> str:
    missing = directives.exercise_missing(options)
    if missing:
        raise UserError(
            context.chapter.rel, number, f"exercise-card: missing {', '.join(missing)}"
        )
    head = f"**{options['title']}** · " if options.get("title") else ""
    parts = [
        f"{head}*{options['kind']}* · {options['time']}",
        f"**Objective:** {options['objective']}",
    ]
    if body:
        parts.append(convert("\n".join(body) + "\n", context, body_line).strip())
    for label, key in (("Run", "run"), ("Check", "check")):
        parts.append(
            f"**{label}:**\n\n```bash\n{directives.shell_lines(options[key])}\n```"
        )
    return _quote("\n\n".join(parts))


def _predict(options, body, context, number, body_line) -> str:
    split = directives.predict_split(body)
    choices_text = "\n".join(body[:split]) + "\n"
    items = _first_bullet_list_items(choices_text)
    if not items:
        raise UserError(
            context.chapter.rel,
            number,
            "predict: list the options as a bullet list before `+++`",
        )
    labels = directives.predict_labels(len(items))
    answer = None
    if "answer-from" in options:
        answer = _value(options["answer-from"], context, number).removesuffix(STALE)
    elif "answer" in options:
        answer = options["answer"]
    problem = directives.predict_problem(options, answer, labels)
    if problem:
        raise UserError(context.chapter.rel, number, problem)
    choice_lines = split_lines(choices_text)
    for label, item in zip(labels, items, strict=False):  # "- text" -> "- **A.** text"
        first = item.map[0]
        choice_lines[first] = re.sub(
            r"^(\s*[-*+]\s+)", rf"\g<1>**{label}.** ", choice_lines[first], count=1
        )
    choices = convert("".join(choice_lines), context, body_line).strip()
    reveal = convert(
        "\n".join(body[split + 1 :]) + "\n", context, body_line + split + 1
    ).strip()
    return (
        "**Predict, then commit:** pick the outcome you expect, then open the measured"
        f" answer.\n\n{choices}\n\n<details><summary>Reveal the measured"
        f" answer</summary>\n\n**Measured answer: {answer}**\n\n{reveal}\n\n</details>"
    )


def _first_bullet_list_items(text: str) -> list:
    """The item tokens of the first top-level bullet list (what the page takes as the
    options)."""
    tokens = MARKDOWN.parse(text)
    start = next(
        (
            i
            for i, t in enumerate(tokens)
            if t.type == "bullet_list_open" and t.level == 0
        ),
        None,
    )
    if start is None:
        return []
    end = next(
        i
        for i in range(start, len(tokens))
        if tokens[i].type == "bullet_list_close" and tokens[i].level == 0
    )
    return [t for t in tokens[start:end] if t.type == "list_item_open" and t.level == 1]


def _colophon(options, body, context, number, body_line) -> str:
    entries = "\n".join(
        f"- `{region.id}` {short(region.digest)}"
        for region in context.chapter.regions.values()
    )
    return (
        "**Colophon** · each code cell that starts with a region id is that region of a"
        " tangled file; these are their sha256 fingerprints, as on the page:\n\n"
        + entries
    )


def _claim(options, body, context, number, body_line) -> str:
    try:
        condition, _ = directives.claim_plan(options, body)
        holds, _, stale = results.claim_holds(
            context.root, context.chapter.slug, condition, context.stale_cache
        )
    except (directives.DirectiveProblem, results.MissingResult, ValueError) as error:
        raise UserError(context.chapter.rel, number, f"claim: {error}") from None
    if not holds:
        raise UserError(
            context.chapter.rel,
            number,
            f"claim does not hold over the committed results: {condition}",
        )
    sentence = convert("\n".join(body) + "\n", context, body_line).strip()
    return f"{sentence} *(✓ checked against the committed runs)*" + (
        STALE if stale else ""
    )


def _plot(options, body, context, number, body_line) -> str:
    """The same SVG as the page, as an image in the Markdown cell, then its caption."""
    import base64

    from tools import plots

    try:
        plan = directives.plot_plan(options.get("_arguments", []), options)
        svg, stale = plots.from_results(
            context.root, context.chapter.slug, plan, context.stale_cache, context.draw
        )
    except (directives.DirectiveProblem, results.MissingResult) as error:
        raise UserError(context.chapter.rel, number, f"plot: {error}") from None
    data = base64.b64encode(svg.encode()).decode()
    caption = convert("\n".join(body) + "\n", context, body_line).strip()
    alt = options["alt"].replace('"', "&quot;")
    return f'<img alt="{alt}" src="data:image/svg+xml;base64,{data}"/>\n\n{caption}' + (
        STALE if stale else ""
    )


def _run_costs(options, body, context, number, body_line) -> str:
    from tools import costs

    header, rows = costs.table(costs.book_costs(context.root))
    lines = ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    lines += ["| " + " | ".join(map(_cell, row)) + " |" for row in rows]
    return "\n".join(lines)


def _colab(options, body, context, number, body_line) -> str:
    return ""  # the reader is in the notebook already


RENDERERS = {
    "results-table": _results_table,
    "wallclock": _wallclock,
    "run-costs": _run_costs,
    "exercise-card": _exercise_card,
    "predict": _predict,
    "colophon": _colophon,
    "colab": _colab,
    # the notebook's first cell has fetched the repository already
    "repository": _colab,
    "claim": _claim,
    "plot": _plot,
}
