"""The few book settings the toolchain shares with the Sphinx extension
(book/_config.yml).

They sit under `sphinx: config:` in book/_config.yml, so Sphinx hands them to the
extension as ordinary config values; `python -m tools notebooks` reads the same file
with PyYAML, so the page and its notebook can never disagree about them. DEFAULTS is the
one list of defaults.

- zero2robot_published_repo: `OWNER/NAME` of the published GitHub repository, or unset
  (null) until then. It turns the chapter's "Open in Colab" button into a link, gives
  the "Run it yourself" page its clone command and the notebooks' first cell what to
  clone.
- zero2robot_published_branch: the branch Colab opens (default `main`).
- zero2robot_tiers: the wall-clock tiers a `{wallclock}` shows when it names none.
"""

import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from tools.errors import UserError, read_text

CONFIG = "book/_config.yml"
DEFAULTS = {
    "zero2robot_published_repo": None,
    "zero2robot_published_branch": "main",
    "zero2robot_tiers": ["cpu-laptop", "t4"],
}
# GitHub's own rules, roughly
_REPO = re.compile(r"^[A-Za-z0-9](?:[A-Za-z0-9-]*[A-Za-z0-9])?/[A-Za-z0-9._-]+$")
_BRANCH = re.compile(r"^[A-Za-z0-9._/-]+$")
COLAB = "https://colab.research.google.com/github/{repo}/blob/{branch}/notebooks/{slug}.ipynb"


@dataclass
class Published:
    repo: str | None  # OWNER/NAME, or None while unpublished
    branch: str


def published_problem(repo, branch) -> tuple[str, str] | None:
    """(setting, why) when these two settings are unusable; None when fine (repo None =
    unpublished)."""
    if repo is not None and not (isinstance(repo, str) and _REPO.match(repo)):
        return (
            "zero2robot_published_repo",
            (
                "zero2robot_published_repo must be OWNER/NAME (a GitHub repository) or"
                f" null, not {repo!r}"
            ),
        )
    if not (isinstance(branch, str) and _BRANCH.match(branch)) or ".." in branch:
        return (
            "zero2robot_published_branch",
            f"zero2robot_published_branch must be a branch name, not {branch!r}",
        )
    return None


def colab_url(published: Published, slug: str) -> str | None:
    """Where "Open in Colab" points for a chapter, or None while the repository is
    unpublished."""
    if published.repo is None:
        return None
    return COLAB.format(repo=published.repo, branch=published.branch, slug=slug)


def repo_url(published: Published) -> str | None:
    """The clone URL of the published repository, or None while unpublished: the one
    place the "Run it yourself" page, the Colab button and the notebooks' bootstrap take
    it from.
    """
    return (
        None if published.repo is None else f"https://github.com/{published.repo}.git"
    )


def read(root: Path) -> dict:
    """The zero2robot_* settings of ROOT/book/_config.yml, defaults filled in (all
    defaults if absent)."""
    path = root / CONFIG
    settings = dict(DEFAULTS)
    if not path.is_file():
        return settings
    text = read_text(path, CONFIG)
    try:
        config = yaml.safe_load(text) or {}
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        # one line, not YAML's excerpt
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise UserError(
            CONFIG, mark.line + 1 if mark else None, f"not valid YAML ({problem})"
        ) from None
    sphinx = config.get("sphinx") if isinstance(config, dict) else None
    sphinx_config = sphinx.get("config") if isinstance(sphinx, dict) else None
    settings.update(
        {key: value for key, value in (sphinx_config or {}).items() if key in DEFAULTS}
        if isinstance(sphinx_config, dict)
        else {}
    )
    problem = published_problem(
        settings["zero2robot_published_repo"], settings["zero2robot_published_branch"]
    )
    tiers = settings["zero2robot_tiers"]
    if problem is None and not (
        isinstance(tiers, list) and all(isinstance(t, str) for t in tiers)
    ):
        problem = (
            "zero2robot_tiers",
            f"zero2robot_tiers must be a list of tier names, not {tiers!r}",
        )
    if problem:
        key, message = problem
        line = next(
            (
                i
                for i, source_line in enumerate(text.splitlines(), 1)
                if source_line.strip().startswith(key + ":")
            ),
            None,
        )
        raise UserError(CONFIG, line, message)
    return settings


def published(root: Path) -> Published:
    settings = read(root)
    return Published(
        settings["zero2robot_published_repo"], settings["zero2robot_published_branch"]
    )
