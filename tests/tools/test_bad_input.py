"""Bad input never shows a traceback: whatever a chapter holds, the tools either work or
report `chapters/...md:LINE: message`. Checked on the real chapter 1.1 and on the
fixture."""

import re
import shutil
from pathlib import Path

import pytest
from helpers import MINIREPO, REPO_ROOT, error_of
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tools.chapter import parse_chapter
from tools.cli import main
from tools.errors import UserError
from tools.notebooks import notebook_text
from tools.tangle import planned_files

REAL = "chapters/phase1_imitation/ch1.1_bc.md"
CHAPTERS = {"real": (REPO_ROOT, REAL), "fixture": (MINIREPO, "chapters/demo.md")}

# Pieces a slip of the keyboard (or a bad merge) leaves in a chapter.
FRAGMENTS = [
    "```",
    "````",
    ":::",
    "::::{predict}",
    "```{code-cell} python",
    ":region: hello.py#x",
    ":region: bc.py#setup",
    ":region: nope.py#x",
    ":lead: a: b",
    "---",
    "+++",
    "{result}`default/no_key`",
    "{result}`x`",
    "\x0c",
    "\u2028",
    "\r",
    "\t",
    "\x00",
    "  files: 3",
    "  slug: ../x",
    "  runs: {a: 1}",
    "    zz.py: {path: ., from: [1]}",
    "kernelspec: 3",
    "zero2robot: 5",
    ":::{results-table}",
    ":runs: default nope",
    "```{colophon}",
    "```{colab}",
    ":answer: Z",
    "- an option",
    ":::{wallclock}",
    ":::{exercise-card}",
    ":kind: x",
    "```{note}",
    "{math}`",
    "(label)=",
    "% comment",
    "# %% a#b",
]

operation = st.tuples(
    st.sampled_from(["delete", "insert", "duplicate", "splice", "swap"]),
    st.floats(0, 1, exclude_max=True),
    st.floats(0, 1, exclude_max=True),
    st.sampled_from(FRAGMENTS),
)


def mutate(text: str, operations) -> str:
    lines = text.split("\n")
    for kind, where, other, fragment in operations:
        i, j = int(where * len(lines)), int(other * len(lines))
        if kind == "delete" and len(lines) > 1:
            del lines[i]
        elif kind == "insert":
            lines.insert(i, fragment)
        elif kind == "duplicate":
            lines.insert(i, lines[j])
        elif kind == "splice":
            column = int(other * (len(lines[i]) + 1))
            lines[i] = lines[i][:column] + fragment + lines[i][column:]
        else:
            lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines)


def run_every_reader(
    root: Path, rel: str, text: str, stale_cache: dict | None = None
) -> None:
    """What tangle, the checker and notebooks do with a chapter, in memory (nothing is
    written)."""
    chapter = parse_chapter(root / rel, root, text=text)
    planned_files(chapter)
    if chapter.slug and chapter.regions:
        notebook_text(root, chapter, stale_cache=stale_cache)


@pytest.fixture(scope="module")
def draw_each_figure_once():
    """plots.DRAW, each figure drawn once per distinct input: a drawing is a pure
    function of its inputs (the SVG's seal relies on that), so an example whose damage
    leaves a plot's inputs as an earlier example had them gets the very SVG that drawing
    would give again. A figure whose inputs the damage changed is drawn for real. Most
    of a real-chapter example's time is otherwise matplotlib laying out the same figures
    again."""
    import json

    from tools import plots

    def once(draw):
        drawn = {}

        def cached(*args, **kwargs):
            key = json.dumps([args, kwargs], sort_keys=True, allow_nan=True)
            if key not in drawn:
                drawn[key] = draw(*args, **kwargs)
            return drawn[key]

        return cached

    with pytest.MonkeyPatch.context() as patch:
        for kind, draw in list(plots.DRAW.items()):
            patch.setitem(plots.DRAW, kind, once(draw))
        yield


# {(slug, run): stale?}: the results do not change while the examples run, so every
# example shares one, as `tools check` shares one across its checks
STALE_CACHE: dict = {}


@pytest.mark.parametrize("which", CHAPTERS)
@settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(operations=st.lists(operation, min_size=1, max_size=3))
def test_any_damage_to_a_chapter_is_a_file_line_error_or_nothing(
    draw_each_figure_once, which, operations
):
    root, rel = CHAPTERS[which]
    text = mutate((root / rel).read_text(encoding="utf-8"), operations)
    try:
        run_every_reader(root, rel, text, STALE_CACHE.setdefault(which, {}))
    except UserError as error:
        assert re.match(rf"^{re.escape(rel)}:\d+: \S", str(error)), str(error)


# --- the command line, on the real chapter's path -------------------------------------


@pytest.fixture
def repo(repo) -> Path:
    """The fixture repo with the real chapter 1.1 next to its own chapter, at the real
    path."""
    root = repo
    (root / REAL).parent.mkdir(parents=True)
    shutil.copy(REPO_ROOT / REAL, root / REAL)
    return root


def append(root: Path, text: str) -> int:
    """Append TEXT to the real chapter; return the chapter line where it starts."""
    path = root / REAL
    before = path.read_text(encoding="utf-8")
    if not before.endswith("\n"):
        before += "\n"
    path.write_text(before + "\n" + text, encoding="utf-8")
    return before.count("\n") + 2


UNDECLARED = "```{code-cell} python\n:region: nope.py#x\nx = 1\n```\n"


@pytest.mark.parametrize(
    "command",
    [["tangle"], ["tangle", "--check"], ["notebooks"], ["notebooks", "--check"]],
)
@pytest.mark.parametrize(
    "damage, offset, message",
    [  # offset: the error's line within DAMAGE
        ("```{code-cell} python\n:region: nope.py#x\nx = 1\n", 0, "unterminated fence"),
        (UNDECLARED, 0, "belongs to undeclared file 'nope.py'"),
        (
            "```{code-cell} python\n:region: nope.py#x\n:lead: a: b\nx = 1\n```\n",
            2,
            "cell options are YAML",
        ),
        (
            ":::{note}\n```{code-cell} python\n:region: nope.py#x\nx = 1\n```\n:::\n",
            0,
            "top level",
        ),
    ],
    ids=[
        "unterminated-fence",
        "undeclared-file",
        "bad-cell-options",
        "region-in-a-directive",
    ],
)
def test_a_damaged_real_chapter_is_one_file_line_error_from_every_command(
    repo, capsys, command, damage, offset, message
):
    line = append(repo, damage) + offset
    before = {p: p.read_bytes() for p in repo.rglob("*") if p.is_file()}
    assert main(["--root", str(repo), *command]) == 1
    err = capsys.readouterr().err
    assert (
        err.startswith(f"error: {REAL}:{line}: ") and message in err.splitlines()[0]
    ), err
    assert "Traceback" not in err
    # nothing written
    assert {p: p.read_bytes() for p in repo.rglob("*") if p.is_file()} == before


def test_the_checker_reports_a_damaged_real_chapter_as_a_file_line_failure(
    repo, capsys
):
    line = append(repo, UNDECLARED)
    assert main(["--root", str(repo), "check"]) == 1
    assert capsys.readouterr().err.startswith(
        f"DRIFT: {REAL}:{line}: region nope.py#x belongs to undeclared file"
    )


def test_bytes_that_are_not_utf8_name_their_line(repo, capsys):
    path = repo / REAL
    path.write_bytes(path.read_bytes() + b"\nnot \xff utf-8\n")
    line = path.read_bytes().count(b"\n")
    assert main(["--root", str(repo), "tangle", "--check"]) == 1
    assert capsys.readouterr().err.startswith(f"error: {REAL}:{line}: not UTF-8 text")


@pytest.mark.parametrize("separator", ["\x0c", "\u2028", "\x85"])
def test_lines_are_counted_as_the_markdown_parser_counts_them(tmp_path, separator):
    """A form feed or U+2028 in prose is no line end for markdown-it (nor for us)."""
    path = tmp_path / "chapters" / "t.md"
    path.parent.mkdir(parents=True)
    path.write_text(
        FRONT.replace(
            "```{code-cell}", f"Prose with a {separator} inside.\n\n```{{code-cell}}"
        )
    )
    chapter = parse_chapter(path, tmp_path)
    assert (
        chapter.regions["a.py#one"].text == "x = 1\n"
        and chapter.regions["a.py#one"].fence_line == 10
    )


# --- front matter the tools used to trip over -----------------------------------------

# the notebook keys a chapter needs, on one line after `zero2robot:`
KERNELSPEC = "kernelspec: {name: python3, display_name: Python 3, language: python}"
FRONT = (
    """\
---
zero2robot:
  slug: t
  files:
    a.py: out/a.py
"""
    + KERNELSPEC
    + """
---
```{code-cell} python
:region: a.py#one
x = 1
```
"""
)


@pytest.mark.parametrize(
    "old, new, line, message",
    [
        ("slug: t", "slug: ../escape", 3, "slug '../escape': use letters"),
        ("slug: t", "slug: 1.1", 3, "slug 1.1: use letters"),
        ("a.py: out/a.py", "a.py: .", 5, "must name a file of the repo (not a folder"),
        (
            "a.py: out/a.py",
            "a.py: out",
            5,
            "must name a file of the repo (not a folder",
        ),
        ("a.py: out/a.py", "a.py: .git/hooks/pre-commit", 5, "not inside .git"),
        (
            "a.py: out/a.py",
            "a.py: {path: out/a.py, from: [b.py]}",
            5,
            "`from:` must name one declared file",
        ),
        (
            "a.py: out/a.py",
            "a.py: {path: out/a.py, 1: x, z: y}",
            5,
            "unknown key(s) 1, z",
        ),
        ("a.py: out/a.py", "a b: out/a.py", 5, "file name 'a b'"),
        (
            "  files:",
            "  runs: {default: {script: nope.py}}\n  files:",
            4,
            "script 'nope.py' is not a file declared",
        ),
        (
            "  files:",
            "  runs: {default: bc.py --seed 0}\n  files:",
            4,
            "run default: give {script: FILE",
        ),
        (
            "  files:",
            "  runs: {default: {script: [a.py]}}\n  files:",
            4,
            "script ['a.py'] is not a file declared",
        ),
        (
            "  files:",
            "  runs: {'../x': {script: a.py}}\n  files:",
            4,
            "run name '../x'",
        ),
        (KERNELSPEC, "kernelspec: python3", 6, "`kernelspec` must be a mapping"),
        (
            KERNELSPEC,
            "kernelspec: {name: python3}",
            6,
            "`kernelspec` needs `name` and `display_name`",
        ),
        (
            "zero2robot:",
            "jupytext: null\nzero2robot:",
            2,
            "`jupytext` must be a mapping",
        ),
    ],
)
def test_front_matter_mistakes_are_file_line_errors(tmp_path, old, new, line, message):
    (tmp_path / "out").mkdir()
    error = error_of(tmp_path, FRONT.replace(old, new, 1))
    assert (error.path, error.line) == (
        "chapters/t.md",
        line,
    ) and message in error.message, str(error)


def test_a_metrics_file_that_is_not_json_is_a_check_failure_not_a_crash(repo, capsys):
    metrics = repo / "results" / "ch0-demo" / "default" / "metrics.json"
    metrics.write_text("{ not json")
    assert main(["--root", str(repo), "check"]) == 1
    err = capsys.readouterr().err
    assert (
        "results/ch0-demo/default/metrics.json:1: not valid JSON" in err
        and "Traceback" not in err
    )


def test_a_provenance_whose_code_is_not_a_mapping_is_a_check_failure_not_a_crash(
    repo, capsys
):
    provenance = repo / "results" / "ch0-demo" / "default" / "provenance.json"
    provenance.write_text('{"code": ["curriculum/demo/hello.py"]}')
    assert main(["--root", str(repo), "check"]) == 1
    assert "Traceback" not in capsys.readouterr().err
