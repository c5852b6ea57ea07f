"""What a built page shows besides code and values, read back and compared with the
chapter: every prose paragraph whole (claim sentences, captions and predict reveals
included), every results-table's header and row labels, and every plot's SVG as drawn
from results now.

Prose is compared as words (runs of letters, digits and `_`): markup, punctuation and
the values that `{result}` roles render do not count, the words between them do, in
order. Used by `check --html`; reads the chapter with the same parser as every other
tool.
"""

import re
from html.parser import HTMLParser

from tools import directives, results
from tools import page_contract as page
from tools.chapter import Chapter
from tools.fences import MARKDOWN
from tools.notebook_markdown import MYST_ONLY_LINE

WORD = re.compile(r"\w+")
# `{result}` before its `text`
ROLE_NAME = re.compile(r"\{[A-Za-z][A-Za-z0-9_:+.\-]*\}$")
NOT_PROSE = {
    "results-table",
    "wallclock",
    "colophon",
    "colab",
    "playground",
    "code-cell",
    "math",
}
BUILD = "make book"


def paragraphs(text: str, rel: str, first_line: int = 1):
    """(chapter line, [word runs]) for every paragraph and heading of a MyST text, the
    bodies of directives that hold prose too. A word run is the words between two pieces
    of markup.
    """
    # `(label)=` targets and `% comments` show nothing
    text = "".join(
        "\n" if MYST_ONLY_LINE.match(line) else line
        for line in text.splitlines(keepends=True)
    )
    tokens = MARKDOWN.parse(text)
    for i, token in enumerate(tokens):
        if token.type == "inline" and tokens[i - 1].type in (
            "paragraph_open",
            "heading_open",
        ):
            runs = _runs(token.children or [])
            if runs and not token.content.lstrip().startswith("$$"):
                yield first_line + token.map[0], runs
    for block in directives.blocks(text, first_line)[0]:
        if block.name in NOT_PROSE:
            continue
        parsed, body_line = directives.read(
            block.name,
            block.argument,
            block.token.content,
            rel,
            block.line,
            block.name in directives.SPECS,
        )
        parts = [(parsed.body, body_line)]
        # options, then the reveal: the page renders them apart
        if block.name == "predict":
            split = directives.predict_split(parsed.body)
            parts = [
                (parsed.body[:split], body_line),
                (parsed.body[split + 1 :], body_line + split + 1),
            ]
        for body, line in parts:
            if body:
                yield from paragraphs("\n".join(body) + "\n", rel, line)


def _runs(children) -> list[list[str]]:
    runs, current = [], ""
    for child in children + [None]:
        if child is not None and child.type in ("text", "softbreak"):
            current += " " if child.type == "softbreak" else child.content
            continue
        if child is not None and child.type == "code_inline":
            current = ROLE_NAME.sub("", current)  # a role's name is not shown
        words = WORD.findall(current)
        if words:
            runs.append(words)
        current = ""
    return runs


class _Text(HTMLParser):
    """Visible words of a page (scripts and styles aside), one chunk per text node."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.words: list[str] = []
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        self._skip += tag in ("script", "style")

    def handle_endtag(self, tag):
        self._skip -= tag in ("script", "style") and self._skip > 0

    def handle_data(self, data):
        if not self._skip:
            self.words += WORD.findall(data)


def page_words(html: str) -> str:
    reader = _Text()
    reader.feed(html)
    reader.close()
    return " " + " ".join(reader.words) + " "


def check_prose(chapter: Chapter, page, html: str) -> list[str]:
    """Every paragraph of the chapter appears whole on its page: each run of its words,
    in order."""
    shown = page_words(html)
    failures = []
    try:
        found = list(paragraphs("".join(chapter.lines), chapter.rel))
    except Exception as error:  # a chapter the other checks already report
        return [f"{chapter.rel}: prose not compared: {error}"]
    for line, runs in found:
        at, missing = 0, None
        for run in runs:
            where = shown.find(" " + " ".join(run) + " ", at)
            if where < 0:
                missing = run
                break
            at = where + 1
        if missing is not None:
            failures.append(
                f"{page}: the paragraph at {chapter.rel}:{line} is not shown whole: "
                f"{' '.join(missing)[:80]!r} is missing from the page; fix: `{BUILD}`"
            )
    return failures


class _Tables(HTMLParser):
    """Each z2r-results-table's header cells and first cells of its body rows, as
    text."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tables: list[dict] = []
        self._depth = 0  # > 0 inside a results table
        self._cell: list[str] | None = None
        self._first = False  # the next cell is the first of its row

    def handle_starttag(self, tag, attrs):
        classes = (dict(attrs).get("class") or "").split()
        if tag == "table" and page.RESULTS_TABLE in classes:
            self.tables.append({"header": [], "labels": []})
            self._depth = 1
        elif self._depth and tag == "table":
            self._depth += 1
        elif self._depth == 1 and tag == "tr":
            self._first = True
        elif self._depth == 1 and tag in ("th", "td"):
            self._cell = [tag, ""]

    def handle_endtag(self, tag):
        if self._depth and tag == "table":
            self._depth -= 1
        elif self._cell is not None and tag in ("th", "td"):
            kind, text = self._cell
            text = " ".join(text.split())
            if kind == "th":
                self.tables[-1]["header"].append(text)
            elif self._first:
                self.tables[-1]["labels"].append(text)
            self._first, self._cell = False, None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data


def check_tables(chapter: Chapter, page, html: str) -> list[str]:
    """Each results-table's header and row labels on the page are the chapter's, in page
    order."""
    wanted = []
    for block, parsed, _ in directives.walk("".join(chapter.lines), chapter.rel):
        if block.name != "results-table":
            continue
        try:
            runs, header, rows = directives.table_plan(parsed.options, parsed.body)
        except directives.DirectiveProblem:
            return []  # the other checks report it
        summary = parsed.options.get("summary")
        wanted.append(
            (
                block.line,
                ["", *header, *([summary] if summary else [])],
                [r[1] for r in rows],
            )
        )
    reader = _Tables()
    reader.feed(html)
    reader.close()
    failures = []
    if len(reader.tables) != len(wanted):
        failures.append(
            f"{page}: shows {len(reader.tables)} results table(s), {chapter.rel} has"
            f" {len(wanted)}; fix: `{BUILD}`"
        )
    for (line, header, labels), shown in zip(wanted, reader.tables, strict=False):
        squash = [" ".join(h.split()) for h in header]
        if shown["header"] not in (squash, squash[1:]) or shown["labels"] != labels:
            failures.append(
                f"{page}: the results table at {chapter.rel}:{line} shows header"
                f" {shown['header']} and rows {shown['labels']}, but the chapter gives"
                f" {squash[1:]} and {labels}; fix: `{BUILD}`"
            )
    return failures


def check_plots(
    root, chapter: Chapter, page, html: str, stale_cache: dict | None
) -> list[str]:
    """Each plot's inline SVG on the page is what drawing its results gives now, byte
    for byte (its labels, ticks and bar counts included)."""
    from tools import plots

    wanted = []
    for block, parsed, _ in directives.walk("".join(chapter.lines), chapter.rel):
        if block.name != "plot":
            continue
        try:
            plan = directives.plot_plan(parsed.arguments, parsed.options)
            svg, _ = plots.from_results(root, chapter.slug, plan, stale_cache)
        except (directives.DirectiveProblem, results.MissingResult):
            return []  # check_plots of the chapter reports it
        wanted.append((block.line, plots.inline(svg, parsed.options["alt"])))
    shown = plots.sealed_svgs(html)
    failures = []
    if len(shown) != len(wanted):
        failures.append(
            f"{page}: shows {len(shown)} plot(s), {chapter.rel} draws {len(wanted)};"
            f" fix: `{BUILD}`"
        )
    for (line, svg), page_svg in zip(wanted, shown, strict=False):
        if page_svg != svg:
            failures.append(
                f"{page}: the plot at {chapter.rel}:{line} differs from what its"
                " results draw now (edited, or drawn from other results); fix:"
                f" `{BUILD}`"
            )
    return failures
