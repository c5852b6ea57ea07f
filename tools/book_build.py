"""The `make book` command line, for tests and benchmarks that build the real book elsewhere.

The Makefile's `book:` recipe is the one place the jupyter-book command is written; this reads it
back and points `--path-output` at another folder, so a test's build never touches `_build/`.
"""

import shlex
import sys
from pathlib import Path


def makefile_book_command(root: Path, output: Path) -> list[str]:
    """The `make book` recipe's jupyter-book command, with this venv's binary, writing to OUTPUT."""
    lines = (root / "Makefile").read_text(encoding="utf-8").splitlines()
    recipe = lines[lines.index(next(line for line in lines if line.startswith("book:"))) + 1 :]
    command = shlex.split(next(line for line in recipe if "jupyter-book build" in line))
    command[0] = command[0].replace("$(VENV)/bin", str(Path(sys.executable).parent))
    command[command.index("--path-output") + 1] = str(output)
    return command
