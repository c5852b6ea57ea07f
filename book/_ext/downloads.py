"""Sphinx extension: the code and the notebook, downloadable from the site itself.

- The code: once the HTML is written, `git archive` of the commit the site was built
  from (HEAD: tracked files only, so results/ and notebooks/ are in it and outputs/,
  .venv/ are not) goes to `_downloads/zero2robot-code.tar.gz`, unpacking into
  `zero2robot/`. A tree with uncommitted changes is built as it is, but its archive is
  HEAD: the build says so in one line. A source tree that is not a git checkout (an
  unpacked archive, say) gets no archive, and no page links one.
- The notebook: every chapter page's ```{colab}``` line also offers
  `notebooks/<slug>.ipynb` through Sphinx's own download machinery (the file is copied
  into `_downloads/`, as the `:download:` role does).

`download_links(env, slug)` builds both links; the colab directive
(zero2robot_book.py) puts them beside "Open in Colab".
"""

import functools
import subprocess
from pathlib import Path

from docutils import nodes
from sphinx import addnodes
from sphinx.util import logging

logger = logging.getLogger(__name__)
ARCHIVE = "_downloads/zero2robot-code.tar.gz"
PREFIX = "zero2robot/"  # the folder the archive unpacks into


def _root(env) -> Path:
    return Path(env.config.zero2robot_root or env.srcdir).resolve()


def _git(root: Path, *args: str) -> subprocess.CompletedProcess | None:
    try:
        return subprocess.run(
            ["git", "-C", str(root), *args], capture_output=True, text=True
        )
    except OSError:  # no git on this machine
        return None


@functools.cache  # asked once per page: one git call per root and process
def has_archive(root: Path) -> bool:
    """Whether a build of ROOT makes the code archive: ROOT is a git checkout with a
    commit."""
    done = _git(root, "rev-parse", "--verify", "--quiet", "HEAD")
    return done is not None and done.returncode == 0 and (root / ".git").exists()


def download_links(env, slug: str) -> nodes.paragraph:
    """ "Download the notebook" (and "Download the code" where the build makes it), as
    one line of links for a chapter page."""
    line = nodes.paragraph(classes=["z2r-downloads"])
    notebook = f"notebooks/{slug}.ipynb"
    link = addnodes.download_reference(
        "", "", reftarget=f"/{notebook}", refdoc=env.docname, refexplicit=True
    )
    link += nodes.inline(f"{slug}.ipynb", f"Download the notebook ({slug}.ipynb)")
    line += link
    if has_archive(_root(env)):
        up = "../" * env.docname.count("/")
        line += nodes.Text(" · ")
        code = nodes.reference(
            "", "", refuri=up + ARCHIVE, classes=["z2r-code-archive"]
        )
        code += nodes.Text("Download the code (zero2robot-code.tar.gz)")
        line += code
    return line


def archive_paragraph(env) -> nodes.paragraph:
    """One sentence linking the archive, for the "Get the code" section."""
    up = "../" * env.docname.count("/")
    link = nodes.reference("", "", refuri=up + ARCHIVE, classes=["z2r-code-archive"])
    link += nodes.Text("zero2robot-code.tar.gz")
    return nodes.paragraph(
        "",
        "",
        nodes.Text(
            "This site's own code, every file of the commit it was "
            "built from, results and notebooks included: "
        ),
        link,
        nodes.Text(". Unpack it and work from the folder it makes:"),
    )


def write_archive(app, exception) -> None:
    """After an HTML build: the commit the site was built from, as ARCHIVE."""
    if exception is not None or app.builder.format != "html":
        return
    root = _root(app.env)
    if not has_archive(root):
        return
    target = Path(app.outdir) / ARCHIVE
    target.parent.mkdir(parents=True, exist_ok=True)
    done = _git(
        root,
        "archive",
        "--format=tar.gz",
        f"--prefix={PREFIX}",
        "-o",
        str(target),
        "HEAD",
    )
    if done is None or done.returncode != 0:
        logger.error(f"downloads: git archive failed: {done.stderr.strip()[-300:]}")
        app.statuscode = 1
        return
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    if dirty is not None and dirty.stdout.strip():
        logger.info(
            f"downloads: {ARCHIVE} holds the last commit; this tree's uncommitted "
            "changes are on the pages but not in it"
        )


def setup(app):
    app.connect("build-finished", write_archive)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
