"""A colon fence or directive line the book does not mean is a `chapter:LINE` error for
every tool that reads the chapter (tangle, check, notebooks; the build reads it with the
same parser), wherever it sits: at the top level, or nested in a directive whose body is
MyST."""

import pytest

from tools.chapter import parse_chapter
from tools.check import check
from tools.cli import main
from tools.errors import UserError
from tools.fences import MEANT

CHAPTER = "chapters/demo.md"
BAD_LINES = [
    "::: Two cautions about",  # the line that lost prose on chapter 1.1's page
    ":::",  # a stray fence: would open a div that swallows what follows
    ":::: note",
    ":::{not-a-directive}",
    "```{clam}",
    ":::{note",
]


def insert(text: str, line: str, where: str) -> tuple[str, int]:
    """TEXT with LINE (and prose after it) put at the top level or inside the chapter's
    note; returns the new text and LINE's 1-based number."""
    anchor = (
        text.index("## Exercises") if where == "top" else text.index(":::{note}") + 10
    )
    added = f"{line}\nthe words this line would lose.\n\n"
    if line.startswith("```"):
        added = f"{line}\nbody\n```\n\n"
    number = text[:anchor].count("\n") + 1
    return text[:anchor] + added + text[anchor:], number


@pytest.mark.parametrize("where", ["top", "nested"])
@pytest.mark.parametrize("line", BAD_LINES)
def test_a_fence_the_book_does_not_mean_is_a_chapter_line_error_everywhere(
    repo, capsys, line, where
):
    path = repo / CHAPTER
    text, number = insert(path.read_text(), line, where)
    path.write_text(text)
    if line == ":::" and where == "nested":
        # it closes the note: the note's own closing fence is then the stray one
        number += 4
    with pytest.raises(UserError) as error:
        parse_chapter(path, repo)
    assert str(error.value).startswith(f"{CHAPTER}:{number}: ")
    failures, _ = check(repo)
    assert failures and failures[0].startswith(f"{CHAPTER}:{number}: ")
    for command in (
        ["tangle"],
        ["tangle", "--check"],
        ["notebooks", "--check"],
        ["check"],
    ):
        capsys.readouterr()
        assert main(["--root", str(repo), *command]) != 0
        assert f"{CHAPTER}:{number}: " in capsys.readouterr().err, command


@pytest.mark.parametrize(
    "block",
    [
        ":::{note}\nA note.\n:::\n",
        "::::{dropdown} More\n:::{tip}\nNested.\n:::\n::::\n",
        "```python\nx = 1\n```\n",
        "```{math}\n::: not a fence in math\n```\n",
    ],
)
def test_fences_the_book_means_are_accepted(repo, block):
    path = repo / CHAPTER
    text = path.read_text()
    at = text.index("## Exercises")
    path.write_text(text[:at] + block + "\n" + text[at:])
    parse_chapter(path, repo)  # no error


def test_every_directive_the_toolchain_declares_is_one_the_reader_accepts():
    from tools import directives

    assert set(directives.SPECS) <= MEANT
