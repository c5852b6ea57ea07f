"""What the book's directives ask of Sphinx's environment: the repo root, the page's
chapter as the toolchain parses it, its slug, and a build error that fails the build.

Shared by zero2robot_book.py, result_directives.py and playground.py, so a page is
parsed once per build whichever directive asks first (tools.chapter, the parser `check`
uses too), and a problem on any page fails the build the same way.
"""

from pathlib import Path

from sphinx.util import logging

from tools.chapter import parse_chapter
from tools.errors import UserError

logger = logging.getLogger(__name__)
# set by build_error while pages are read; fail_on_error sets the exit status from it
FAILED = "_z2r_failed"


def root(env) -> Path:
    return Path(env.config.zero2robot_root or env.srcdir).resolve()


def chapter(env, docname: str):
    """The page parsed with the toolchain's own parser (cached per build); None if it
    does not parse."""
    cache = env.app.__dict__.setdefault("_z2r_chapters", {})
    if docname not in cache:
        try:
            cache[docname] = parse_chapter(Path(env.doc2path(docname)), root(env))
        except UserError as error:
            logger.error(str(error), location=docname)
            cache[docname] = None
    return cache[docname]


def slug(env, docname: str) -> str | None:
    """The page's `zero2robot.slug`."""
    parsed = chapter(env, docname)
    return parsed.slug if parsed else None


def build_error(env, message: str, lineno: int | None = None) -> None:
    """A problem the page cannot hide: logged as an error, and the build exits
    non-zero."""
    env.app.__dict__[FAILED] = True
    logger.error(message, location=(env.docname, lineno))


def fail_on_error(app, exception):
    """build-finished: a build that logged a build_error exits non-zero."""
    if exception is None and app.__dict__.get(FAILED):
        app.statuscode = 1
