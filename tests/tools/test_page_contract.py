"""tools/page_contract.py: the classes and attributes the extension writes and the
checker reads are typed once, and the readers read what the contract names."""

import re

from helpers import REPO_ROOT

from tools import page_contract as page
from tools.built_page import read_page, read_values

NAMES = {name: value for name, value in vars(page).items() if name.isupper()}
# The extension that writes the page, and the module its results directives live in.
EXTENSION = ("zero2robot_book.py", "result_directives.py")
# A name typed as code: a string literal, an attribute being written, or a class in a
# class="..." (prose in docstrings may name a class).
LITERAL = r"""["']{0}["']|[\s"']{0}=|class=["'][^"']*(?<![\w-]){0}(?![\w-])"""


def test_every_contract_name_is_written_by_the_extension_and_typed_nowhere_else():
    extension = "".join(
        (REPO_ROOT / "book/_ext" / name).read_text(encoding="utf-8")
        for name in EXTENSION
    )
    assert [name for name in NAMES if f"page.{name}" not in extension] == []
    sources = [*REPO_ROOT.glob("tools/*.py"), *REPO_ROOT.glob("book/_ext/*.py")]
    typed = [
        f"{path.relative_to(REPO_ROOT)}: {value}"
        for path in sources
        if path.name != "page_contract.py"
        for value in NAMES.values()
        if re.search(LITERAL.format(re.escape(value)), path.read_text(encoding="utf-8"))
    ]
    assert typed == []


def test_the_readers_read_what_the_contract_names():
    html = (
        f'<div class="{page.REGION}"><div class="{page.REGION_HEADER}"><span'
        f' class="{page.REGION_NAME}">bc.py#setup</span><span'
        f' class="{page.FINGERPRINT}">sha256:0123456789…</span></div><pre>import'
        f' torch\n</pre></div><div class="{page.COLOPHON}"><ul><li'
        f' class="{page.COLOPHON_ENTRY}"><span'
        f' class="{page.REGION_NAME}">bc.py#setup</span> <span'
        f' class="{page.FINGERPRINT}">sha256:0123456789…</span></li></ul></div><p><span'
        f' class="{page.RESULT}">62%</span><span class="{page.STALE}"> (stale)</span>'
        f' and <span class="{page.RESULT}">0.5</span></p><details'
        f' class="{page.PREDICT_REVEAL}" {page.ANSWER}="B) 31/50"></details><ul><li'
        f' class="{page.WALLCLOCK_TIER}"><p><strong>cpu</strong>: ~3.1'
        " min</p></li></ul>"
    )
    panels, colophon = read_page(html)
    assert [(p.region, p.shown, p.code) for p in panels] == [
        ("bc.py#setup", "sha256:0123456789…", "import torch\n")
    ]
    assert colophon == [("bc.py#setup", "sha256:0123456789…")]
    assert read_values(html) == (
        [("62%", True), ("0.5", False)],
        ["B) 31/50"],
        ["cpu: ~3.1 min"],
    )
    # A page written with other names shows the checker nothing: the names are the
    # contract.
    assert read_values(html.replace(page.RESULT, "z2r-value")) == (
        [],
        ["B) 31/50"],
        ["cpu: ~3.1 min"],
    )
