"""What several test files share, in one place.

Test files import it as ``helpers`` (tests/ is on sys.path: pyproject's pytest
``pythonpath``, and conftest for a bare ``pytest FILE``); fixtures live in conftest.py.
"""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tools.book_build import book_command
from tools.chapter import parse_chapter
from tools.errors import UserError

REPO_ROOT = Path(__file__).resolve().parents[1]
# A complete miniature repo: chapter, tangled files, results (conftest's `repo` copies
# it).
MINIREPO = REPO_ROOT / "tests" / "fixtures" / "minirepo"

# What every chapter source opens with, before its `zero2robot:` block.
CHAPTER_HEAD = """---
jupytext:
  text_representation:
    format_name: myst
kernelspec:
  name: python3
  display_name: Python 3
  language: python
"""

# The one hidden name a staged output leaves while it is written, for curriculum and
# tools alike (curriculum/common/outputs.py: `.NAME.partial-*`).
STAGED = (".partial-",)


def run_script(script, *args) -> subprocess.CompletedProcess:
    """A chapter's program run from the repo root with this Python, its output kept."""
    return subprocess.run(
        [sys.executable, script, *map(str, args)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )


def metrics(folder: Path) -> dict:
    """The run's metrics.json in FOLDER; fails the test in one line if the run left
    none."""
    path = folder / "metrics.json"
    if not path.is_file():
        pytest.fail(
            f"{path} is missing: run `make results` (or the run the test made failed)"
        )
    return json.loads(path.read_text())


def snapshot(root: Path) -> dict[Path, bytes]:
    """Every file under ROOT (git's own files aside) and its bytes: equal snapshots,
    nothing written, moved or lost."""
    return {
        p.relative_to(root): p.read_bytes()
        for p in root.rglob("*")
        if p.is_file() and ".git" not in p.relative_to(root).parts
    }


def leftovers(folder: Path) -> list[str]:
    """The staging folders (and replaced copies) an interrupted write left in FOLDER."""
    return sorted(
        p.name for p in folder.iterdir() if any(mark in p.name for mark in STAGED)
    )


def write_chapter(root: Path, text: str) -> Path:
    """TEXT as the chapter chapters/t.md of the repo at ROOT."""
    path = root / "chapters" / "t.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def error_of(root: Path, text: str) -> UserError:
    """The error parse_chapter raises for TEXT as chapters/t.md of ROOT (the test fails
    if none)."""
    with pytest.raises(UserError) as caught:
        parse_chapter(write_chapter(root, text), root)
    return caught.value


# ---- a book site built from the fixture repo -----------------------------------------


def make_site(tmp: Path) -> Path:
    """Copy the fixture repo next to the real book config and toolchain; return its
    root."""
    root = tmp / "repo"
    shutil.copytree(MINIREPO, root)
    for part in ("_config.yml", "_ext", "_static"):
        source = REPO_ROOT / "book" / part
        (shutil.copytree if source.is_dir() else shutil.copy)(
            source, root / "book" / part
        )
    shutil.copytree(
        REPO_ROOT / "tools",
        root / "tools",
        ignore=shutil.ignore_patterns("__pycache__"),
    )
    return root


def build(root: Path) -> subprocess.CompletedProcess:
    """The book of the repo at ROOT (a make_site copy), built as `make book` builds
    it."""
    return subprocess.run(
        book_command(root),
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
    )


def publish(root: Path, repo: str, branch: str = "main") -> None:
    """The book at ROOT published at REPO (owner/name) and BRANCH, as book/_config.yml
    sets it."""
    config = root / "book" / "_config.yml"
    text = config.read_text()
    assert "zero2robot_published_repo: null" in text
    config.write_text(
        text.replace(
            "zero2robot_published_repo: null", f"zero2robot_published_repo: {repo}"
        ).replace(
            "zero2robot_published_branch: main",
            f"zero2robot_published_branch: {branch}",
        )
    )


def playground_pages() -> list[str]:
    """The chapters (file names) whose page has a live playground running a policy,
    sorted (a `:mode: teleop` playground runs none)."""
    return sorted(
        path.name
        for path in (REPO_ROOT / "chapters").rglob("*.md")
        if "```{playground}\n:policy:" in path.read_text(encoding="utf-8")
    )


def teleop_page(out: Path) -> Path:
    """Chapter 0.4's teleop playground as the site serves it, without a book build: the
    page (its HTML from the extension's own `render`, the page code and CSS the
    extension adds) and _static/playground/ (playground_assets.write_assets), under
    OUT at the built page's path. Returns that page."""
    return playground_page(
        out, "phase0_foundations/ch0.4_teleop", title="Teleoperation"
    )


def playground_page(
    out: Path, chapter_name: str, options=None, dev_policy=None, title="Playground"
) -> Path:
    """A chapter's playground (chapters/CHAPTER_NAME.md) as the site serves it, without
    a book build, as teleop_page; OPTIONS replace its block's (as a fixture may, before
    the results its block names exist), DEV_POLICY is the development override
    (ZERO2ROBOT_PLAYGROUND_POLICY). Returns that page."""
    from tools import directives
    from tools.site_files import _extension

    extension = _extension(REPO_ROOT)
    source = REPO_ROOT / "chapters" / f"{chapter_name}.md"
    chapter = parse_chapter(source, REPO_ROOT)
    (block, parsed), *_ = [
        (block, parsed)
        for block, parsed, _ in directives.walk("".join(chapter.lines), chapter.rel)
        if block.name == "playground"
    ]
    shown = extension.render(
        REPO_ROOT, chapter, options or parsed.options, block.line, dev_policy
    )
    info = {"slug": chapter.slug, "config": shown["config"], "policy": shown["policy"]}
    written = extension.playground_assets.write_assets(REPO_ROOT, out, [info])
    assert written == [], "web/ needs npm ci"
    page = out / "chapters" / f"{chapter_name}.html"
    page.parent.mkdir(parents=True, exist_ok=True)
    static = "../../_static/playground"
    page.write_text(
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{title}</title>"
        f"<link rel='stylesheet' href='{static}/playground.css'>"
        f"<script type='module' src='{static}/playground.js'></script></head>"
        f"<body><main>{shown['html']}</main></body></html>",
        encoding="utf-8",
    )
    return page


def one_line_per_playground_page(lines: list[str]) -> bool:
    """Each page with a playground is named by exactly one of `lines`, and no line is
    other.

    A development policy override (ZERO2ROBOT_PLAYGROUND_POLICY) replaces every page's
    policy, so a bad override is reported once per playground page."""
    named = [
        page for line in lines for page in playground_pages() if f"{page}:" in line
    ]
    return len(named) == len(lines) and sorted(named) == playground_pages()


def page_fit(site_url: str, *pages: str) -> dict:
    """web/test/page_fit.mjs's report on PAGES of the site at SITE_URL: each at 390 and
    1280 px, light and dark (fit, predict boxes, contrast, the page's top), and what the
    first one transfers before the reader interacts."""
    node = shutil.which("node")
    assert node and shutil.which("chromium"), "the browser tests need node and chromium"
    run = subprocess.run(
        [node, str(REPO_ROOT / "web" / "test" / "page_fit.mjs"), site_url, *pages],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout)


# --- a built site, edited one thing at a time (check --html must notice) --------------


def linked_copy(html_dir: Path, target: Path) -> Path:
    """The site as hard links (fast; the vendor builds are large). Edit only through
    `replace`."""
    shutil.copytree(html_dir, target, copy_function=os.link)
    return target


def replace(path: Path, text: str | bytes) -> None:
    path.unlink()  # never write through a link into the original build
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)


def page_failures(root: Path, chapter, html_dir: Path) -> list[str]:
    """What `check --html` finds wrong with CHAPTER's page and the site's static
    files."""
    from tools import built_page, site_files

    return (
        built_page.check_page(root, chapter, html_dir)
        + site_files.check_static(root, html_dir)
        + site_files.check_copies(root, html_dir)
    )


def new_failures(root: Path, chapter, clean: Path, edited: Path) -> list[str]:
    """The failures of the EDITED site that the CLEAN one does not have."""
    before = {
        f.replace(str(clean), "SITE") for f in page_failures(root, chapter, clean)
    }
    after = [
        f.replace(str(edited), "SITE") for f in page_failures(root, chapter, edited)
    ]
    return [f for f in after if f not in before]


# ---- a teleoperation session, recorded by Python -------------------------------------


def teleop_session(seeds, steps=None, input_="keys") -> dict:
    """A version 2 session as chapter 0.4's page writes it, recorded in Python: one
    episode per seed, the scripted expert's clipped actions from PushTEnv.reset(seed)
    until the episode ends (or for STEPS steps), this checkout's model_sha256. Until
    the page's own fixture lands, the tests' stand-in for a real recording; its replay
    drift is 0, since recording and replay are one engine."""
    import numpy as np

    from curriculum.common.envs.pusht import PushTEnv, ScriptedExpert, import_demos

    env, expert, episodes = PushTEnv(), ScriptedExpert(), []
    for seed in seeds:
        obs, done = env.reset(seed), False
        expert.reset()
        start, observations, actions = [*env.block_pose(), *env.pusher_xy()], [], []
        info = env.info()
        while not done and (steps is None or len(actions) < steps):
            action = np.clip(expert.act(obs), -1, 1)
            observations.append([float(v) for v in obs])
            actions.append([float(v) for v in action])
            obs, _, done, info = env.step(action)
        episodes.append(
            {
                "seed": seed,
                "start": start,
                "observations": observations,
                "actions": actions,
                "success": bool(info["success"]),
                "final_coverage": float(info["coverage"]),
                "final_pos_err": float(info["pos_err"]),
                "paused_s": 0.0,
                "duration_s": len(actions) / PushTEnv.CONTROL_HZ,
                "input": input_,
            }
        )
    return {
        "schema": import_demos.SCHEMA,
        "version": 2,
        "control_hz": PushTEnv.CONTROL_HZ,
        "obs_layout": list(PushTEnv.OBS_LAYOUT),
        "act_layout": list(PushTEnv.ACT_LAYOUT),
        "model_sha256": import_demos.model_sha256(),
        "discarded": 0,
        "episodes": episodes,
    }


def region_span(text: str, name: str) -> tuple[int, int]:
    """Span of the body of region NAME (any file's) in a tangled file."""
    start = re.search(rf"^# %% [\w.-]+#{name}\b.*\n", text, re.M).end()
    end = text.find("\n# %% ", start)
    return start, (end + 1 if end > 0 else len(text))


def with_region_of(text: str, source: str, name: str) -> str:
    """TEXT with its region NAME's body replaced by SOURCE's: an exercise solved by the
    region it was made from."""
    a, b = region_span(source, name)
    c, d = region_span(text, name)
    return text[:c] + source[a:b] + text[d:]


def run_checks(exercises: Path, *keywords, env=None) -> subprocess.CompletedProcess:
    """An exercise folder's checks.py, selected by -k KEYWORD or ..., as a reader runs
    it from the repo root."""
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            str(exercises / "checks.py"),
            "-k",
            " or ".join(keywords),
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env={**os.environ, **(env or {})},
    )


def predicted(script: Path, folder: Path, answers: dict[str, str]) -> Path:
    """A predict-then-run exercise copied into FOLDER with its PREDICTION filled in
    (`"key": None` becomes `"key": "value"`), then run with --smoke into
    FOLDER/outputs/<its output folder name>, as a reader would; returns the outputs
    folder. Fails the test with the run's output if the run fails."""
    text = script.read_text()
    for key, value in answers.items():
        text = text.replace(f'"{key}": None', f'"{key}": {json.dumps(value)}')
    (folder / script.name).write_text(text)
    return folder / "outputs"


def smoke_run_into(script: Path, out: Path) -> None:
    """SCRIPT --smoke --out OUT from the repo root; fails the test with its output."""
    proc = subprocess.run(
        [sys.executable, str(script), "--smoke", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
