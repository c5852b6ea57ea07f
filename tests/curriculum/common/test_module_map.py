"""The module maps of curriculum/common and of envs/pusht are the code's: every module a
row, no row without its module (a newcomer looks there first)."""

import re

import pytest
from helpers import REPO_ROOT

COMMON = REPO_ROOT / "curriculum" / "common"


@pytest.mark.parametrize("folder", [COMMON, COMMON / "envs" / "pusht"], ids=str)
def test_every_module_has_one_row_and_every_row_a_module(folder):
    text = (folder / "README.md").read_text(encoding="utf-8")
    rows = [
        name
        for line in text.splitlines()
        if line.startswith("| `")
        for name in re.findall(r"`([\w./]+\.py)`", line.split("|")[1])
    ]
    assert len(rows) == len(set(rows)), f"{folder}/README.md lists a module twice"
    modules = {p.name for p in folder.glob("*.py") if p.name != "__init__.py"}
    assert modules - set(rows) == set(), f"{folder}/README.md misses these modules"
    assert set(rows) - modules == set(), (
        f"{folder}/README.md lists modules that are gone"
    )
