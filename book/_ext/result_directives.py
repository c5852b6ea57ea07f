"""The book's directives that show what the runs measured, each value read from
results/ at build time (a missing one is a build error):

- {result}`RUN/KEY[:FORMAT]` and :::{results-table}: values from results/;
- :::{wallclock}: per tier, measured minutes or "not yet measured — pending";
- :::{run-costs}: what the declared runs cost (tools/costs.py);
- :::{claim}: a sentence the committed results must bear out;
- :::{plot}: a figure drawn from results/ (tools/plots.py).

Each notes the files it read as the page's dependencies, so a page is rebuilt when its
runs' results change. zero2robot_book.py registers them; {predict}'s `:answer-from:`
takes its answer from `result_value` here.
"""

import directive_env
from docutils import nodes
from sphinx.util.docutils import SphinxDirective

from tools import directives, provenance, results
from tools import page_contract as page
from tools.chapter import load_chapters
from tools.errors import UserError


def result_value(env, ref_text: str, lineno: int | None) -> tuple[str, bool] | None:
    """(rendered value, is_stale) or None after reporting a build error."""
    root, slug = directive_env.root(env), directive_env.slug(env, env.docname)
    try:
        value, stale = results.resolve(
            root, slug, ref_text, env.app.__dict__.setdefault("_z2r_stale", {})
        )
    except results.MissingResult as error:
        directive_env.build_error(env, f"missing result {ref_text!r}: {error}", lineno)
        return None
    ref = results.Ref.parse(ref_text)
    for run in ref.run.split("+"):
        # rebuild the page when its run's results change
        for name in (
            "metrics.json",
            "provenance.json",
        ):
            path = root / provenance.run_folder(ref.slug or slug, run) / name
            if path.is_file():
                env.note_dependency(str(path))
    return value, stale


def _value_nodes(env, ref_text: str, lineno: int | None) -> list[nodes.Node]:
    found = result_value(env, ref_text, lineno)
    if found is None:
        return [nodes.inline("", "⚠ missing result", classes=[page.MISSING])]
    value, stale = found
    out = [nodes.inline(value, value, classes=[page.RESULT])]
    if stale:
        out.append(
            nodes.inline("", f" ({provenance.STALE_NOTE})", classes=[page.STALE])
        )
    return out


def result_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    env = inliner.document.settings.env
    return _value_nodes(env, text, _role_line(env, lineno, f"{{{name}}}`{text}`")), []


def _role_line(env, lineno: int, source: str) -> int:
    """myst-parser gives a role the line its paragraph starts on; find the line SOURCE
    is on."""
    chapter = directive_env.chapter(env, env.docname)
    if chapter is None or not lineno:
        return lineno
    return next(
        (
            number
            for number in range(lineno, len(chapter.lines) + 1)
            if source in chapter.lines[number - 1]
        ),
        lineno,
    )


def _table(header: list[str], rows: list[list[list[nodes.Node]]]) -> nodes.table:
    table = nodes.table(classes=[page.RESULTS_TABLE])
    group = nodes.tgroup(cols=len(header))
    table += group
    for _ in header:
        group += nodes.colspec(colwidth=1)
    head = nodes.thead()
    group += head
    head += _row([[nodes.Text(h)] for h in header])
    body = nodes.tbody()
    group += body
    for cells in rows:
        body += _row(cells)
    return table


def _row(cells) -> nodes.row:
    row = nodes.row()
    for content in cells:
        entry = nodes.entry()
        entry += nodes.paragraph("", "", *content)
        row += entry
    return row


class ResultsTable(SphinxDirective):
    """One column per run, one row per `LABEL = KEY[:FORMAT]` content line."""

    has_content = True
    option_spec = directives.RESULTS_TABLE

    def run(self):
        try:
            runs, header, rows = directives.table_plan(self.options, list(self.content))
        except directives.DirectiveProblem as problem:
            directive_env.build_error(
                self.env,
                problem.message,
                self.lineno if problem.offset is None else self._line(problem.offset),
            )
            return []
        cells = []
        summary = self.options.get("summary")
        for offset, label, key in rows:
            line = self._line(offset)
            cells.append(
                [[nodes.Text(label)]]
                + [_value_nodes(self.env, f"{run}/{key}", line) for run in runs]
            )
            if summary:  # mean ± sd over the table's runs
                cells[-1].append(
                    _value_nodes(self.env, f"{'+'.join(runs)}/{key}", line)
                )
        return [_table([""] + header + ([summary] if summary else []), cells)]

    def _line(self, offset: int) -> int:
        """The page line of content line OFFSET (myst-parser's content_offset counts
        from the directive)."""
        return self.lineno + 1 + self.content_offset + offset


class Wallclock(SphinxDirective):
    option_spec = directives.WALLCLOCK

    def run(self):
        env, root = self.env, directive_env.root(self.env)
        slug = directive_env.slug(env, env.docname)
        run, tiers = directives.wallclock_plan(
            self.options, env.config.zero2robot_tiers
        )
        env.note_dependency(str(root / provenance.WALLCLOCK))
        try:
            rows = results.read_wallclock(root)
        except UserError as error:
            directive_env.build_error(env, str(error), self.lineno)
            return []
        box = nodes.container(classes=["z2r-wallclock"])
        box += nodes.paragraph(
            "",
            "wall-clock · rendered from results/wallclock.csv",
            classes=["z2r-caption"],
        )
        entries = nodes.bullet_list()
        for tier in tiers:
            text, status = results.wallclock_entry(rows, slug or "", run, tier)
            item = nodes.list_item(classes=[page.WALLCLOCK_TIER, f"z2r-{status}"])
            item += nodes.paragraph(
                "", "", nodes.strong(tier, tier), nodes.Text(f": {text}")
            )
            entries += item
        box += entries
        return [box]


class RunCosts(SphinxDirective):
    """What the declared runs cost (tools/costs.py): lane-minutes per chapter and the
    book, and the wall time at one and two lanes, from each run's recorded wall time."""

    option_spec = {}

    def run(self):
        from tools import costs

        root = directive_env.root(self.env)
        every = costs.book_costs(root)
        for chapter in load_chapters(root):  # rebuilt when a run's provenance changes
            for run in chapter.runs if chapter.slug else ():
                path = (
                    root / provenance.run_folder(chapter.slug, run) / "provenance.json"
                )
                self.env.note_dependency(str(path))
        header, rows = costs.table(every)
        table = _table(header, [[[nodes.Text(cell)] for cell in row] for row in rows])
        table["classes"] = [page.RUN_COSTS]
        return [table]


class Claim(SphinxDirective):
    """A sentence the results must bear out: rendered with a mark saying it is checked,
    and a build error when its `:holds:` condition is false over the committed
    results."""

    has_content = True
    option_spec = directives.CLAIM

    def run(self):
        try:
            condition, _ = directives.claim_plan(self.options, list(self.content))
            holds, values, stale = results.claim_holds(
                directive_env.root(self.env),
                directive_env.slug(self.env, self.env.docname),
                condition,
                self.env.app.__dict__.setdefault("_z2r_stale", {}),
            )
        except (
            directives.DirectiveProblem,
            results.MissingResult,
            ValueError,
        ) as error:
            directive_env.build_error(self.env, f"claim: {error}", self.lineno)
            return []
        if not holds:
            directive_env.build_error(
                self.env,
                f"claim does not hold over the committed results: {condition} with "
                f"{values}; change the sentence to what was measured",
                self.lineno,
            )
        paragraphs = self.parse_content_to_nodes()
        shown = ", ".join(f"{ref} = {value}" for ref, value in values.items())
        mark = nodes.inline(
            "",
            "✓ checked against the committed runs" if holds else "✗ does not hold",
            classes=["z2r-claim-mark"] + ([] if holds else [page.MISSING]),
        )
        # hover: what was checked, with the values
        mark["title"] = f"{condition} · {shown}"
        target = (
            paragraphs[-1]
            if paragraphs and isinstance(paragraphs[-1], nodes.paragraph)
            else None
        )
        if target is None:
            target = nodes.paragraph()
            paragraphs.append(target)
        target += nodes.Text(" ")
        target += mark
        if stale:
            target += nodes.inline(
                "", f" ({provenance.STALE_NOTE})", classes=[page.STALE]
            )
        box = nodes.container(classes=["z2r-claim"])
        box += paragraphs
        return [box]


class Plot(SphinxDirective):
    """A figure drawn from results/ at build time (matplotlib SVG, inline), with its
    caption."""

    has_content = True
    required_arguments = 1
    option_spec = directives.PLOT

    def run(self):
        from tools import plots  # matplotlib loads only for pages with plots

        root, slug = (
            directive_env.root(self.env),
            directive_env.slug(self.env, self.env.docname),
        )
        try:
            plan = directives.plot_plan(self.arguments, self.options)
            svg, stale = plots.from_results(
                root, slug, plan, self.env.app.__dict__.setdefault("_z2r_stale", {})
            )
        except (directives.DirectiveProblem, results.MissingResult) as error:
            directive_env.build_error(self.env, f"plot: {error}", self.lineno)
            return []
        self.env.note_dependency(plots.__file__)  # the drawing code: its seal names it
        for run in plan.runs:
            ref = results.Ref.parse(f"{run}/metrics")
            self.env.note_dependency(
                str(
                    root
                    / provenance.run_folder(ref.slug or slug, ref.run)
                    / "metrics.json"
                )
            )
        svg = plots.inline(svg, self.options["alt"])  # what check --html compares
        figure = nodes.container(
            classes=["z2r-plot"] + (["z2r-plot-stale"] if stale else [])
        )
        figure += nodes.raw("", svg, format="html")
        caption = self.parse_content_to_nodes()
        if stale:
            caption.append(
                nodes.paragraph("", f"({provenance.STALE_NOTE})", classes=[page.STALE])
            )
        figure += nodes.container("", *caption, classes=["z2r-plot-caption"])
        return [figure]
