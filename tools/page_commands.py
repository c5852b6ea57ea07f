"""The shell commands the book's pages show a reader: every ```bash block and every
exercise card's Run and Check, from the chapters and from the book's own pages
(book/*.md).

Used by tests/chapters/test_commands.py (each command runs) and
tests/chapters/test_panel_width.py (each line fits a code panel). A command is returned
as the page shows it (`lines`, continuation lines included) and as the shell reads it
(`argv`, comments dropped).
"""

import shlex
from dataclasses import dataclass
from pathlib import Path

from tools import directives
from tools.chapter import MARKDOWN, find_chapters

SHELL_FENCES = {"bash", "sh", "shell", "console"}


@dataclass
class Command:
    where: str  # page.md:LINE
    lines: list[str]  # as the page shows it
    argv: list[str]  # as the shell reads it


def pages(root: Path) -> list[Path]:
    """Every page of the book with commands on it: the chapters and book/*.md."""
    return sorted({*find_chapters(root), *(root / "book").glob("*.md")})


def commands(path: Path, root: Path) -> list[Command]:
    rel = path.relative_to(root).as_posix()
    return list(_commands(path.read_text(encoding="utf-8"), rel, 1))


def _commands(text: str, rel: str, first_line: int):
    for token in MARKDOWN.parse(text):
        if token.map is None or token.type not in ("fence", "colon_fence"):
            continue
        info = token.info.strip()
        line = first_line + token.map[0] + 1  # the first line inside the fence
        if (
            token.type == "fence"
            and info.split()[:1]
            and info.split()[0] in SHELL_FENCES
        ):
            yield from _shell(token.content, rel, line)
            continue
        match = directives.DIRECTIVE.match(info)
        if not match or match["name"] == "code-cell":
            continue
        if match["name"] == "exercise-card":
            parsed, _ = directives.read(
                match["name"], match["argument"], token.content, rel, line - 1, True
            )
            for key in ("run", "check"):
                # as the card renders it
                shown = directives.shell_lines(parsed.options[key])
                yield from _shell(shown + "\n", rel, line)
        else:  # a dropdown, a predict, a note: commands inside count too
            yield from _commands(token.content, rel, line)


def _shell(content: str, rel: str, first_line: int):
    """Each command of a shell block: `\\` joins lines; `# comments` are dropped."""
    pending, start = [], None
    for offset, line in enumerate(content.splitlines()):
        if not pending and not line.strip():
            continue
        if not pending:
            start = first_line + offset
        pending.append(line)
        if line.rstrip().endswith("\\"):
            continue
        # As bash reads it: `\\` + newline is removed, so indentation separates
        # arguments and a line that starts at column 0 goes on with the same word.
        argv = shlex.split(
            "\n".join(p.rstrip() for p in pending).replace("\\\n", ""), comments=True
        )
        if argv:
            yield Command(f"{rel}:{start}", pending, argv)
        pending = []
    if pending:
        raise AssertionError(
            f"{rel}:{start}: a command ends in `\\` with no line after it"
        )
