"""Sphinx extension for zero2robot pages. Loaded by book/_config.yml.

- region panels: every myst-nb `{code-cell}` with `:region: FILE#NAME` becomes a panel
  with the header `FILE#NAME`, its fingerprint, the optional `:lead:` sentence,
  highlighted code; `:fold: SUMMARY` starts it folded in a <details> (solutions,
  spoilers);
- ```{colophon}```: every region of the page with its fingerprint;
- {result}`RUN/KEY[:FORMAT]`, :::{results-table}, :::{wallclock}, :::{run-costs},
  :::{claim} and :::{plot}: what the runs measured, from results/ (missing = build
  error; result_directives.py);
- :::{exercise-card} and ::::{predict} (predict-then-commit; a <details> with JS off);
- ```{colab}```: "Open in Colab" for notebooks/<slug>.ipynb (or "soon" while
  unpublished), and beside it the notebook and the code as downloads
  (downloads.py);
- ```{repository}```: the site's own code archive (downloads.py) and the clone
  command of the published repository (or "not published yet").

What each directive takes (options, content) is in tools/directives.py, shared with
`python -m tools notebooks`, which renders the same directives as notebook Markdown.

Fingerprints come from tools.fingerprint, the same function tangle and the checker use.
What every directive asks of the page (its chapter, slug, a build error) is in
directive_env.py.
"""

import html
import re
import sys
from pathlib import Path

from docutils import nodes
from sphinx.transforms import SphinxTransform
from sphinx.util.docutils import SphinxDirective

REPO_ROOT = Path(__file__).resolve().parents[2]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))  # the toolchain lives in tools/, next to book/

if str(Path(__file__).parent) not in sys.path:  # when loaded by path, not as extension
    sys.path.insert(0, str(Path(__file__).parent))
import directive_env  # noqa: E402
import downloads  # noqa: E402  (book/_ext/downloads.py)
import result_directives  # noqa: E402

from tools import book_config, directives  # noqa: E402
from tools import page_contract as page  # noqa: E402
from tools.fingerprint import (  # noqa: E402
    bytes_fingerprint,
    fingerprint,
    normalize,
    short,
)

EXT = Path(__file__).resolve().parent  # book/_ext: this extension and its siblings
STATIC = EXT.parent / "_static"
SOURCES_VERSION = "zero2robot_sources_version"  # the config value sources_version fills
LANGUAGES = {
    ".py": "python",
    ".sh": "bash",
    ".js": "javascript",
    ".json": "json",
    ".yml": "yaml",
    ".yaml": "yaml",
}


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


class ExerciseCard(SphinxDirective):
    has_content = True
    option_spec = directives.EXERCISE_CARD

    def run(self):
        missing = directives.exercise_missing(self.options)
        if missing:
            directive_env.build_error(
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
            directive_env.build_error(
                self.env,
                "predict: list the options as a bullet list before `+++`",
                self.lineno,
            )
            return []
        labels = directives.predict_labels(len(choices))
        if "answer-from" in self.options:
            found = result_directives.result_value(
                self.env, self.options["answer-from"], self.lineno
            )
            answer = found[0] if found else None
        else:
            answer = self.options.get("answer")
        problem = directives.predict_problem(self.options, answer, labels)
        if problem:
            directive_env.build_error(self.env, problem, self.lineno)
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
            directive_env.build_error(
                env, f"{book_config.CONFIG}: {problem[1]}", self.lineno
            )
            return []
        slug = directive_env.slug(env, env.docname)
        if not slug:
            directive_env.build_error(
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
            if not (directive_env.root(env) / notebook).is_file():
                directive_env.build_error(
                    env,
                    f"colab: {notebook} does not exist; fix: python -m tools notebooks",
                    self.lineno,
                )
                return []
            env.note_dependency(str(directive_env.root(env) / notebook))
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
            directive_env.build_error(
                self.env, f"{book_config.CONFIG}: {problem[1]}", self.lineno
            )
            return []
        published = book_config.Published(
            config.zero2robot_published_repo, config.zero2robot_published_branch
        )
        url = book_config.repo_url(published)
        box = nodes.container(classes=["z2r-repository"])
        if downloads.has_archive(directive_env.root(self.env)):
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


def sources_version(folder: Path = EXT) -> str:
    """A fingerprint of FOLDER's modules (this extension and its siblings): any edit of
    one changes it. Sphinx re-reads a page when its source, a file it noted or an "env"
    config value changes, not when the code that renders it does; this is such a value
    (SOURCES_VERSION), so after an edit every page is re-read and none stays as older
    code rendered it."""
    marks = "".join(
        f"{path.name} {bytes_fingerprint(path.read_bytes())}\n"
        for path in sorted(folder.glob("*.py"))
    )
    return bytes_fingerprint(marks.encode())


def _add_static(app):
    app.config.html_static_path.append(str(STATIC))


def setup(app):
    # default: the Sphinx source dir (the repo root)
    app.add_config_value("zero2robot_root", None, "env")
    # Not the env_version Sphinx offers for this: that is written into searchindex.js,
    # so every edit, a comment's too, would change the site's bytes.
    app.add_config_value(SOURCES_VERSION, sources_version(), "env")
    # the settings tools/book_config.py documents
    for key, default in book_config.DEFAULTS.items():
        app.add_config_value(key, default, "env")
    app.add_node(colophon_placeholder)
    app.add_transform(RegionPanels)
    app.add_directive("colophon", Colophon)
    app.add_directive("results-table", result_directives.ResultsTable)
    app.add_directive("wallclock", result_directives.Wallclock)
    app.add_directive("run-costs", result_directives.RunCosts)
    app.add_directive("exercise-card", ExerciseCard)
    app.add_directive("predict", Predict)
    app.add_directive("colab", Colab)
    app.add_directive("repository", Repository)
    app.add_directive("claim", result_directives.Claim)
    app.add_directive("plot", result_directives.Plot)
    app.add_role("result", result_directives.result_role)
    app.connect("builder-inited", _add_static)
    app.connect("build-finished", directive_env.fail_on_error)
    app.add_css_file("zero2robot.css")
    app.add_js_file("zero2robot.js")
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
