"""One formatting regime: 88 columns for prose in code too.

ruff format keeps code within 88 columns but never rewraps a comment or a docstring, so
this test does: no comment and no docstring line of the project's Python (the tangled
chapter files aside: test_panel_width checks those, region by region) is wider than 88,
except a line that cannot be wrapped without changing what it says (a URL, a command
line, a table row or a doctest).
"""

import ast
import io
import re
import tokenize

from helpers import REPO_ROOT

WIDTH = 88
FOLDERS = ["tools", "curriculum/common", "book/_ext", "benchmarks", "tests"]
UNWRAPPABLE = re.compile(
    r"^\s*(#\s*)?(python |make |\$ |>>> |\| |lib=|\[ -n )|https?://"
)


def prose_lines(source: str) -> set[int]:
    """Line numbers (1-based) of SOURCE's comments and docstrings."""
    lines = {
        token.start[0]
        for token in tokenize.generate_tokens(io.StringIO(source).readline)
        if token.type == tokenize.COMMENT
    }
    for node in ast.walk(ast.parse(source)):
        body = getattr(node, "body", None)
        if (
            isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef))
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            lines |= set(range(body[0].lineno, body[0].end_lineno + 1))
    return lines


def too_wide(source: str) -> list[int]:
    text = source.split("\n")
    return [
        n
        for n in sorted(prose_lines(source))
        if len(text[n - 1]) > WIDTH and not UNWRAPPABLE.search(text[n - 1])
    ]


def test_no_comment_or_docstring_line_is_wider_than_88_columns():
    wide = [
        f"{path.relative_to(REPO_ROOT)}:{n}"
        for folder in FOLDERS
        for path in sorted((REPO_ROOT / folder).rglob("*.py"))
        if "fixtures" not in path.parts
        for n in too_wide(path.read_text(encoding="utf-8"))
    ]
    assert wide == [], f"wider than {WIDTH} columns (rewrap them): {wide}"


def test_the_check_sees_a_wide_comment_and_a_wide_docstring_but_not_a_url():
    long = "word " * 20
    source = (
        f'"""{long}"""\n\n'
        f"x = 1  # {long}\n"
        f"# see https://example.org/{'a' * 90}\n"
        '"""not a docstring, data"""\n'
    )
    assert too_wide(source) == [1, 3]
