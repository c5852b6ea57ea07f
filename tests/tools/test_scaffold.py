"""`python -m tools new-chapter` (tools/scaffold.py): a chapter that tangles, builds,
checks and runs its smoke as it is, and bad input refused with nothing written."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO_ROOT, build, make_site, snapshot

from tools.chapter import parse_chapter

NEW = ["--number", "0.4", "--name", "teleop", "--title", "Teleoperation"]
PHASE = ["--phase", "phase0_foundations", "--part", "Phase 0 · Foundations"]
SLUG, PROGRAM = "ch0.4-teleop", "curriculum/phase0_foundations/ch0.4_teleop/teleop.py"
# The real book holds chapter 0.4: its scaffold test writes the next planned chapter.
REAL_NEW = [
    "--number",
    "1.5",
    "--name",
    "memory",
    "--title",
    "Memory",
    "--phase",
    "phase1_imitation",
]
REAL_PAGE = "chapters/phase1_imitation/ch1.5_memory.md"
REAL_PROGRAM = "curriculum/phase1_imitation/ch1.5_memory/memory.py"
REAL_SLUG = "ch1.5-memory"


def tools(root: Path, *args: str, cwd: Path = REPO_ROOT):
    return subprocess.run(
        [sys.executable, "-m", "tools", "--root", str(root), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """A copy of this repository's tracked files."""
    root = tmp_path_factory.mktemp("scaffold") / "repo"
    listed = subprocess.run(
        ["git", "ls-files", "-z"], cwd=REPO_ROOT, capture_output=True, check=True
    ).stdout.split(b"\0")
    for name in filter(None, listed):
        source = REPO_ROOT / name.decode()
        if source.is_file():
            (root / name.decode()).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, root / name.decode())
    return root


@pytest.mark.slow
def test_a_new_chapter_tangles_checks_and_lands_its_smoke_run(repo):
    # the next planned chapter of the real book, into its existing phase and part
    made = tools(repo, "new-chapter", *REAL_NEW)
    assert made.returncode == 0, made.stderr
    for rel in (REAL_PAGE, REAL_PROGRAM):
        assert f"wrote: {rel}" in made.stdout
    toc = (repo / "book" / "_toc.yml").read_text()
    assert toc.index("ch1.4_dagger") < toc.index("ch1.5_memory")
    # the plan of the book marks it written, linked, in place of its planned line
    plan = (repo / "book" / "plan.md").read_text()
    assert "- 1.5 [Memory](../chapters/phase1_imitation/ch1.5_memory.md)" in plan
    assert "1.5 Memory (**planned**)" not in plan
    chapter = parse_chapter(repo / REAL_PAGE, repo)
    # every line of the program is on the page, within a code panel's width
    widths = [
        len(line) for r in chapter.regions.values() for line in r.text.split("\n")
    ]
    assert max(widths) <= 88
    for command in (["tangle", "--check"], ["notebooks", "--check"], ["check"]):
        done = tools(repo, *command)
        assert done.returncode == 0, done.stdout + done.stderr
    assert (
        f"run 'smoke' declared but not yet run (results/{REAL_SLUG}/smoke/)"
        in done.stdout
    )
    ran = tools(repo, "results", "--chapter", REAL_SLUG, "--run", "smoke", cwd=repo)
    assert ran.returncode == 0, ran.stdout[-2000:] + ran.stderr[-2000:]
    assert (repo / "results" / REAL_SLUG / "smoke" / "metrics.json").is_file()
    checked = tools(repo, "check")
    assert checked.returncode == 0, checked.stderr
    assert f"results/{REAL_SLUG}/smoke/" not in checked.stdout  # it has run now


@pytest.mark.parametrize(
    "args, problem",
    [
        (
            ["--number", "1.1", "--name", "again", "--title", "T"],
            "is already chapter 1.1",
        ),
        (
            [
                "--number",
                "0.5",
                "--name",
                "x",
                "--title",
                "T",
                "--phase",
                "phase9_nope",
            ],
            "chapters/phase9_nope: no such phase folder",
        ),  # fmt: skip
        (["--number", "4", "--name", "x", "--title", "T"], "is not PHASE.INDEX"),
        (["--number", "0.5", "--name", "Bad-Name", "--title", "T"], "not a file stem"),
        (["--number", "0.5", "--name", "x", "--title", " "], "one non-empty line"),
        (
            [
                "--number",
                "0.5",
                "--name",
                "x",
                "--title",
                "T",
                "--phase",
                "phase1_imitation",
                "--part",
                "Again",
            ],
            "already has a part",
        ),  # fmt: skip
        (
            [
                "--number",
                "0.5",
                "--name",
                "x",
                "--title",
                "T",
                "--phase",
                "phase0_foundations",
            ],
            "give --part",
        ),  # fmt: skip
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, args, problem):
    root = make_site(tmp_path)
    (root / "chapters" / "phase0_foundations").mkdir()
    (root / "chapters" / "phase1_imitation").mkdir()
    (root / "chapters" / "phase1_imitation" / "ch1.1_bc.md").write_text(
        (root / "chapters" / "demo.md").read_text().replace("ch0-demo", "ch1.1-bc")
    )
    toc = root / "book" / "_toc.yml"
    toc.write_text(
        toc.read_text()
        + 'parts:\n  - caption: "Phase 1"\n    chapters:\n'
        + "      - file: chapters/phase1_imitation/ch1.1_bc\n"
    )
    if "--phase" not in args:
        args = [*args, "--phase", "phase0_foundations", "--part", "P0"]
    before = snapshot(root)
    done = tools(root, "new-chapter", *args)
    assert done.returncode != 0
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and problem in lines[0], done.stderr
    assert snapshot(root) == before


@pytest.mark.slow
def test_the_new_chapter_builds_and_its_page_passes_the_checker(tmp_path):
    root = make_site(tmp_path)  # the fixture book, built as `make book` builds
    (root / "chapters" / "phase0_foundations").mkdir()
    # the page every chapter's first paragraph links (the fixture book has none)
    (root / "book" / "run-it-yourself.md").write_text("# Run it yourself\n")
    toc = root / "book" / "_toc.yml"
    toc.write_text(
        toc.read_text()
        + 'parts:\n  - caption: "Start here"\n    chapters:\n'
        + "      - file: book/run-it-yourself\n"
    )
    made = tools(root, "new-chapter", *NEW, *PHASE)
    assert made.returncode == 0, made.stderr
    done = build(root)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    html = root / "_build" / "html"
    page = html / "chapters" / "phase0_foundations" / "ch0.4_teleop.html"
    assert "teleop.py#rollout" in page.read_text()
    checked = tools(root, "check", "--html", str(html))
    assert checked.returncode == 0, checked.stdout + checked.stderr
