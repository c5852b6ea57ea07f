"""The chapter's Markdown parser, and which fences a chapter may hold.

myst-parser turns a colon fence it cannot read as a directive (`::: Two cautions about`)
into a `<div>` whose class is the fence's first word, and the words on that line vanish
from the page; a directive name no extension registers fails only the Sphinx build. So
the chapter reader refuses both, with `chapter:LINE`, and tangle, check, notebooks and
the build all stop at the same line.
"""

import re

from markdown_it import MarkdownIt
from mdit_py_plugins.colon_fence import colon_fence_plugin
from mdit_py_plugins.front_matter import front_matter_plugin

from tools.errors import UserError

MARKDOWN = MarkdownIt("commonmark").use(front_matter_plugin).use(colon_fence_plugin)
# a fence's info
DIRECTIVE = re.compile(r"^\{(?P<name>[A-Za-z0-9_:.\-]+)\}\s*(?P<argument>.*)$")

# The book's own directives (tools/directives.py's SPECS, the playground and code cells)
# ...
OURS = {
    "claim",
    "plot",
    "results-table",
    "wallclock",
    "exercise-card",
    "predict",
    "colophon",
    "colab",
    "playground",
    "repository",
    "run-costs",
    "code-cell",
}
# ... and the standard ones a chapter may use (docutils, Sphinx, sphinx-design, myst):
# the admonitions (a notebook shows them as quotes, tools/notebook_markdown.py), then
# the rest.
ADMONITIONS = {
    *("note", "tip", "hint", "important", "warning", "caution", "attention", "danger"),
    *("error", "seealso", "admonition", "margin", "sidebar", "topic", "epigraph"),
    "pull-quote",
}
STANDARD = {
    *ADMONITIONS,
    *("dropdown", "toggle", "details", "math", "figure", "image", "code-block", "code"),
    *("list-table", "table", "csv-table", "glossary", "card", "tab-set", "tab-item"),
}
MEANT = OURS | STANDARD
# bodies that are not MyST
VERBATIM = {"code-cell", "code-block", "code", "math", "csv-table"}


def check_fences(text: str, rel: str, first_line: int = 1, tokens=None) -> None:
    """Raise UserError at the first colon fence that is not a directive, or directive
    fence whose name is not one the book means, in TEXT (chapter line `first_line`
    onwards), nested ones too.
    """
    for token in MARKDOWN.parse(text) if tokens is None else tokens:
        if token.type not in ("fence", "colon_fence") or token.map is None:
            continue
        line, info = first_line + token.map[0], token.info.strip()
        match = DIRECTIVE.match(info)
        if token.type == "colon_fence" and not match:
            raise UserError(
                rel,
                line,
                f"`{token.markup}{' ' + info if info else ''}` opens a colon fence that"
                " is no directive: the page would turn it into a <div> and lose its"
                f" words. A directive opens as `{token.markup}{{name}}`; to close the"
                " block above, put the fence alone on its line and the words on the"
                " next",
            )
        if match is None and info.startswith("{"):
            raise UserError(
                rel, line, f"`{info}` is not a directive line: write {{name}} args"
            )
        if match is None:
            continue  # a code block in a language
        if match["name"] not in MEANT:
            raise UserError(
                rel,
                line,
                f"{{{match['name']}}} is not a directive this book uses (its own:"
                f" {', '.join(sorted(OURS))}; or a standard one such as note, dropdown,"
                " figure)",
            )
        if match["name"] not in VERBATIM:
            check_fences(token.content, rel, line + 1)
