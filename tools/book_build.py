"""Building the book: `python -m tools book` (what `make book` runs) and its one command
line.

The site is built from the repo root, so the chapters need no copy: Sphinx reads only
`book/**` and `chapters/**` (`include_patterns` in book/_config.yml). Warnings are
errors (`-W -n --keep-going`: every warning is reported, then the build fails). Tests
and benchmarks build with the same `book_command`, pointed at a temp folder, so their
builds never touch `_build/`.
"""

import subprocess
import sys
from pathlib import Path

from tools.errors import UserError


def book_command(output: Path) -> list[str]:
    """The jupyter-book command line, to run from the repo root, that writes the site to
    OUTPUT/_build/html (doctrees and jupyter_execute/ under OUTPUT too), with this
    Python's jupyter-book."""
    return [
        str(Path(sys.executable).parent / "jupyter-book"),
        "build",
        ".",
        "--config",
        "book/_config.yml",
        "--toc",
        "book/_toc.yml",
        "--path-output",
        str(output),
        "-W",
        "-n",
        "--keep-going",
    ]


def build(root: Path, output: Path) -> int:
    """Build the site of ROOT into OUTPUT/_build/html; the build's exit status (its own
    output goes to this process's)."""
    if output.exists() and not output.is_dir():
        raise UserError(
            output, None, "is a file; give --output a folder (the site goes under it)"
        )
    return subprocess.run(book_command(output), cwd=root).returncode
