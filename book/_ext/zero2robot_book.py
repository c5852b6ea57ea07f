"""Sphinx extension for zero2robot pages. Loaded by book/_config.yml.

- region panels: every myst-nb `{code-cell}` with `:region: FILE#NAME` becomes a panel
  with the header `FILE#NAME`, its fingerprint, the optional `:lead:` sentence,
  highlighted code; `:fold: SUMMARY` starts it folded in a <details> (solutions,
  spoilers);
- ```{colophon}```: every region of the page with its fingerprint;
- {result}`RUN/KEY[:FORMAT]` and :::{results-table}: values from results/ (missing =
  build error);
- :::{wallclock}: per tier, measured minutes or "not yet measured — pending";
- :::{exercise-card} and ::::{predict} (predict-then-commit; a <details> with JS off);
- ```{colab}```: "Open in Colab" for notebooks/<slug>.ipynb (or "soon" while
  unpublished), and beside it the notebook and the code as downloads
  (downloads.py);
- ```{repository}```: the site's own code archive (downloads.py) and the clone
  command of the published repository (or "not published yet").

What each directive takes (options, content) is in tools/directives.py, shared with
`python -m tools notebooks`, which renders the same directives as notebook Markdown.

Fingerprints come from tools.fingerprint, the same function tangle and the checker use.
"""

import html
import re
import sys
from pathlib import Path

from docutils import nodes
from sphinx.transforms import SphinxTransform
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

REPO_ROOT = Path(__file__).resolve().parents[2]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))  # the toolchain lives in tools/, next to book/

if str(Path(__file__).parent) not in sys.path:  # when loaded by path, not as extension
    sys.path.insert(0, str(Path(__file__).parent))
import downloads  # noqa: E402  (book/_ext/downloads.py)

from tools import book_config, directives, provenance, results  # noqa: E402
from tools import page_contract as page  # noqa: E402
from tools.chapter import load_chapters, parse_chapter  # noqa: E402
from tools.errors import UserError  # noqa: E402
from tools.fingerprint import fingerprint, normalize, short  # noqa: E402

logger = logging.getLogger(__name__)
STATIC = Path(__file__).resolve().parents[1] / "_static"
LANGUAGES = {
    ".py": "python",
    ".sh": "bash",
    ".js": "javascript",
    ".json": "json",
    ".yml": "yaml",
    ".yaml": "yaml",
}


def _root(env) -> Path:
    return Path(env.config.zero2robot_root or env.srcdir).resolve()


def _chapter(env, docname: str):
    """The page parsed with the toolchain's own parser (cached per build); None if it
    does not parse."""
    cache = env.app.__dict__.setdefault("_z2r_chapters", {})
    if docname not in cache:
        try:
            cache[docname] = parse_chapter(Path(env.doc2path(docname)), _root(env))
        except UserError as error:
            logger.error(str(error), location=docname)
            cache[docname] = None
    return cache[docname]


def _slug(env, docname: str) -> str | None:
    """The page's `zero2robot.slug`."""
    chapter = _chapter(env, docname)
    return chapter.slug if chapter else None


def _build_error(env, message: str, lineno: int | None = None) -> None:
    """A problem the page cannot hide: logged as an error, and the build exits
    non-zero."""
    env.app.__dict__["_z2r_failed"] = True
    logger.error(message, location=(env.docname, lineno))


def _inline_markup(text: str) -> list[nodes.Node]:
    """`code` spans in a lead sentence become literals; the rest stays text."""
    parts = re.split(r"`([^`]+)`", text)
    return [
        nodes.literal(p, p) if i % 2 else nodes.Text(p)
        for i, p in enumerate(parts)
        if p
    ]


class colophon_placeholder(nodes.General, nodes.Element):
    """Filled in by RegionPanels once the page's panels are known."""


class RegionPanels(SphinxTransform):
    default_priority = 700

    def apply(self):
        regions = []
        for cell in list(self.document.findall(nodes.container)):
            metadata = cell.get("cell_metadata") or {}
            if cell.get("nb_element") != "cell_code" or "region" not in metadata:
                continue
            region_id = str(metadata["region"])
            code = next(iter(cell.findall(nodes.literal_block)), None)
            text = normalize(code.astext() if code else "")
            digest = fingerprint(text)
            anchor = "region-" + re.sub(r"[^a-z0-9]+", "-", region_id.lower()).strip(
                "-"
            )
            panel = nodes.container(classes=[page.REGION], ids=[anchor])
            header = nodes.container(classes=[page.REGION_HEADER])
            header += nodes.inline(region_id, region_id, classes=[page.REGION_NAME])
            header += nodes.inline(
                short(digest), short(digest), classes=[page.FINGERPRINT]
            )
            panel += header
            if metadata.get("lead"):
                panel += nodes.paragraph(
                    "", "", *_inline_markup(str(metadata["lead"])), classes=["z2r-lead"]
                )
            language = LANGUAGES.get(Path(region_id.split("#")[0]).suffix, "none")
            code_text = text.rstrip("\n")
            # rawsource == text: highlight it
            block = nodes.literal_block(code_text, code_text, language=language)
            block.source, block.line = cell.source, cell.line
            panel += block
            panel.source, panel.line = cell.source, cell.line
            # `:fold: SUMMARY`: the panel starts folded (a solution, a spoiler)
            if metadata.get("fold"):
                panel = _folded(panel, str(metadata["fold"]))
            # not replace_self: that would copy the cell's classes
            cell.parent.replace(cell, panel)
            regions.append((region_id, digest, anchor))
        for placeholder in list(self.document.findall(colophon_placeholder)):
            placeholder.replace_self(_colophon(regions))


def _folded(panel: nodes.Node, summary: str) -> nodes.Node:
    """The panel inside a closed <details> whose <summary> is SUMMARY. A region cell
    must stay at the page's top level (myst-nb only sees top-level cells), so it cannot
    sit in a dropdown.
    """
    box = nodes.container(classes=["z2r-fold"])
    box += nodes.raw(
        "",
        f'<details class="z2r-fold-details"><summary>{html.escape(summary)}</summary>',
        format="html",
    )
    box += panel
    box += nodes.raw("", "</details>", format="html")
    return box


def _colophon(regions) -> nodes.Node:
    box = nodes.container(classes=[page.COLOPHON])
    box += nodes.paragraph(
        "",
        "Colophon · every code panel on this page is a region of a tangled file; "
        "these are their sha256 fingerprints, re-checked by the drift checker.",
    )
    entries = nodes.bullet_list()
    for region_id, digest, anchor in regions:
        item = nodes.list_item(classes=[page.COLOPHON_ENTRY])
        line = nodes.paragraph()
        link = nodes.reference("", "", internal=True, refid=anchor)
        link += nodes.inline(region_id, region_id, classes=[page.REGION_NAME])
        line += link
        line += nodes.Text(" ")
        line += nodes.inline(short(digest), short(digest), classes=[page.FINGERPRINT])
        item += line
        entries += item
    box += entries
    return box


class Colophon(SphinxDirective):
    def run(self):
        return [colophon_placeholder()]


def _value(env, ref_text: str, lineno: int | None) -> tuple[str, bool] | None:
    """(rendered value, is_stale) or None after reporting a build error."""
    root, slug = _root(env), _slug(env, env.docname)
    try:
        value, stale = results.resolve(
            root, slug, ref_text, env.app.__dict__.setdefault("_z2r_stale", {})
        )
    except results.MissingResult as error:
        _build_error(env, f"missing result {ref_text!r}: {error}", lineno)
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
    found = _value(env, ref_text, lineno)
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
    chapter = _chapter(env, env.docname)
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
            _build_error(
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
        env, root = self.env, _root(self.env)
        slug = _slug(env, env.docname)
        run, tiers = directives.wallclock_plan(
            self.options, env.config.zero2robot_tiers
        )
        env.note_dependency(str(root / provenance.WALLCLOCK))
        try:
            rows = results.read_wallclock(root)
        except UserError as error:
            _build_error(env, str(error), self.lineno)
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

        root = _root(self.env)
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


class ExerciseCard(SphinxDirective):
    has_content = True
    option_spec = directives.EXERCISE_CARD

    def run(self):
        missing = directives.exercise_missing(self.options)
        if missing:
            _build_error(
                self.env, f"exercise-card: missing {', '.join(missing)}", self.lineno
            )
            return []
        card = nodes.container(classes=["z2r-exercise"])
        head = nodes.paragraph(classes=["z2r-exercise-head"])
        head += nodes.inline(
            self.options["kind"], self.options["kind"], classes=["z2r-kind"]
        )
        if self.options.get("title"):
            head += nodes.Text(" ")
            head += nodes.strong(self.options["title"], self.options["title"])
        card += head
        card += nodes.paragraph(
            "",
            "",
            nodes.strong("Objective: ", "Objective: "),
            nodes.Text(self.options["objective"]),
        )
        card += self.parse_content_to_nodes()
        for label, key in (("Run", "run"), ("Check", "check")):
            card += nodes.paragraph("", "", nodes.strong(f"{label}:", f"{label}:"))
            command = directives.shell_lines(self.options[key])  # fits a code panel
            card += nodes.literal_block(command, command, language="bash")
        card += nodes.paragraph(
            "",
            "",
            nodes.strong("Learner time: ", "Learner time: "),
            nodes.Text(self.options["time"]),
            classes=["z2r-time"],
        )
        return [card]


class Predict(SphinxDirective):
    """Options (a bullet list) `+++` the reveal. The answer is a label or comes from
    results."""

    has_content = True
    option_spec = directives.PREDICT

    def run(self):
        lines = list(self.content)
        split = directives.predict_split(lines)
        options_nodes = self.parse_text_to_nodes(
            "\n".join(lines[:split]), offset=self.content_offset
        )
        choices = next(
            (n for n in options_nodes if isinstance(n, nodes.bullet_list)), None
        )
        if choices is None or not len(choices):
            _build_error(
                self.env,
                "predict: list the options as a bullet list before `+++`",
                self.lineno,
            )
            return []
        labels = directives.predict_labels(len(choices))
        if "answer-from" in self.options:
            found = _value(self.env, self.options["answer-from"], self.lineno)
            answer = found[0] if found else None
        else:
            answer = self.options.get("answer")
        problem = directives.predict_problem(self.options, answer, labels)
        if problem:
            _build_error(self.env, problem, self.lineno)
        if problem or answer is None:
            return []
        box = nodes.container(classes=["z2r-predict"])
        box["ids"].append(f"predict-{self.env.new_serialno('z2r-predict')}")
        box += nodes.paragraph(
            "",
            "Predict, then commit: pick the outcome you expect before you reveal "
            "the measured answer.",
            classes=["z2r-predict-prompt"],
        )
        listing = nodes.enumerated_list(
            enumtype="upperalpha",
            prefix="",
            suffix=")",
            classes=["z2r-predict-options"],
        )
        listing.extend(choices.children)
        box += listing
        box += nodes.raw(
            "",
            f'<details class="{page.PREDICT_REVEAL}"'
            f' {page.ANSWER}="{html.escape(answer)}"><summary>Reveal the measured'
            " answer</summary>",
            format="html",
        )
        box += nodes.paragraph(
            "",
            "",
            nodes.strong("Measured answer: ", "Measured answer: "),
            nodes.Text(answer),
            classes=["z2r-predict-answer"],
        )
        box += self.parse_text_to_nodes(
            "\n".join(lines[split + 1 :]), offset=self.content_offset + split + 1
        )
        box += nodes.raw("", "</details>", format="html")
        return [box]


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
                _root(self.env),
                _slug(self.env, self.env.docname),
                condition,
                self.env.app.__dict__.setdefault("_z2r_stale", {}),
            )
        except (
            directives.DirectiveProblem,
            results.MissingResult,
            ValueError,
        ) as error:
            _build_error(self.env, f"claim: {error}", self.lineno)
            return []
        if not holds:
            _build_error(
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

        root, slug = _root(self.env), _slug(self.env, self.env.docname)
        try:
            plan = directives.plot_plan(self.arguments, self.options)
            svg, stale = plots.from_results(
                root, slug, plan, self.env.app.__dict__.setdefault("_z2r_stale", {})
            )
        except (directives.DirectiveProblem, results.MissingResult) as error:
            _build_error(self.env, f"plot: {error}", self.lineno)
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


class Colab(SphinxDirective):
    """ "Open in Colab" for this chapter's notebooks/<slug>.ipynb: a link once the
    repository is published (book config `zero2robot_published_repo`), a "soon" badge
    with no link until then.
    """

    def run(self):
        env = self.env
        config = env.config
        problem = book_config.published_problem(
            config.zero2robot_published_repo, config.zero2robot_published_branch
        )
        if problem:
            _build_error(env, f"{book_config.CONFIG}: {problem[1]}", self.lineno)
            return []
        slug = _slug(env, env.docname)
        if not slug:
            _build_error(
                env,
                "colab: this page declares no `zero2robot.slug`, so it has no notebook",
                self.lineno,
            )
            return []
        published = book_config.Published(
            config.zero2robot_published_repo, config.zero2robot_published_branch
        )
        url = book_config.colab_url(published, slug)
        notebook = f"notebooks/{slug}.ipynb"
        box = nodes.container(classes=["z2r-colab"])
        button = nodes.paragraph(classes=["z2r-colab-line"])
        if url is None:
            button += nodes.inline(
                "Open in Colab",
                "Open in Colab",
                classes=["z2r-colab-button", "z2r-colab-off"],
            )
            button += nodes.inline("soon", "soon", classes=["z2r-soon"])
            caption = (
                "This page as a notebook: the button goes live once the course"
                f" repository is published ({notebook}, generated from this page)."
            )
        else:
            if not (_root(env) / notebook).is_file():
                _build_error(
                    env,
                    f"colab: {notebook} does not exist; fix: python -m tools notebooks",
                    self.lineno,
                )
                return []
            env.note_dependency(str(_root(env) / notebook))
            link = nodes.reference("", "", refuri=url, classes=["z2r-colab-button"])
            link += nodes.Text("Open in Colab")
            button += link
            caption = (
                f"This page as a notebook ({notebook} in {published.repo}, branch"
                f" {published.branch})."
            )
        box += button
        box += nodes.paragraph("", caption, classes=["z2r-caption"])
        box += downloads.download_links(env, slug)
        return [box]


class Repository(SphinxDirective):
    """The clone command of the published repository (book config
    `zero2robot_published_repo`), or, while it is unset, one sentence saying the
    repository is not published yet."""

    def run(self):
        config = self.config
        problem = book_config.published_problem(
            config.zero2robot_published_repo, config.zero2robot_published_branch
        )
        if problem:
            _build_error(self.env, f"{book_config.CONFIG}: {problem[1]}", self.lineno)
            return []
        published = book_config.Published(
            config.zero2robot_published_repo, config.zero2robot_published_branch
        )
        url = book_config.repo_url(published)
        box = nodes.container(classes=["z2r-repository"])
        if downloads.has_archive(downloads._root(self.env)):
            box += downloads.archive_paragraph(self.env)
            command = "tar xzf zero2robot-code.tar.gz\ncd zero2robot"
            box += nodes.literal_block(command, command, language="bash")
        if url is None:
            box += nodes.paragraph(
                "",
                "The repository is not published yet, so there is no public address to"
                " clone from; once it is, its clone command stands here. The commands"
                " below run in any copy of it.",
                classes=["z2r-unpublished"],
            )
            return [box]
        box += nodes.paragraph(
            "", "", nodes.Text("The code is at "), _link(url.removesuffix(".git"))
        )
        command = (
            f"git clone --branch {published.branch} {url} zero2robot\ncd zero2robot"
        )
        box += nodes.literal_block(command, command, language="bash")
        return [box]


def _link(url: str) -> nodes.reference:
    link = nodes.reference("", "", refuri=url)
    link += nodes.Text(url)
    return link


def _add_static(app):
    app.config.html_static_path.append(str(STATIC))


def _fail_on_missing(app, exception):
    if exception is None and app.__dict__.get("_z2r_failed"):
        app.statuscode = 1


def setup(app):
    # default: the Sphinx source dir (the repo root)
    app.add_config_value("zero2robot_root", None, "env")
    # the settings tools/book_config.py documents
    for key, default in book_config.DEFAULTS.items():
        app.add_config_value(key, default, "env")
    app.add_node(colophon_placeholder)
    app.add_transform(RegionPanels)
    app.add_directive("colophon", Colophon)
    app.add_directive("results-table", ResultsTable)
    app.add_directive("wallclock", Wallclock)
    app.add_directive("run-costs", RunCosts)
    app.add_directive("exercise-card", ExerciseCard)
    app.add_directive("predict", Predict)
    app.add_directive("colab", Colab)
    app.add_directive("repository", Repository)
    app.add_directive("claim", Claim)
    app.add_directive("plot", Plot)
    app.add_role("result", result_role)
    app.connect("builder-inited", _add_static)
    app.connect("build-finished", _fail_on_missing)
    app.add_css_file("zero2robot.css")
    app.add_js_file("zero2robot.js")
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
