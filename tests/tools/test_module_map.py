"""tools/README.md's module map is the code's: every module listed once, its imports
inside tools/ as listed, calls running down the table only, and no module over 500
lines."""

import ast
import re
from pathlib import Path

from helpers import REPO_ROOT

TOOLS = REPO_ROOT / "tools"
ROW = re.compile(r"^\| `(?P<module>\w+)\.py` \| .* \|(?P<imports>[^|]*)\|$")


def module_map() -> dict[str, set[str]]:
    rows = {}
    for line in (TOOLS / "README.md").read_text(encoding="utf-8").splitlines():
        match = ROW.match(line)
        if match:
            assert match["module"] not in rows, f"{match['module']} is listed twice"
            rows[match["module"]] = set(re.findall(r"`(\w+)`", match["imports"]))
    return rows


def imports_of(path: Path) -> set[str]:
    """The tools modules PATH imports, at the top or in a function; not `errors` (every
    module may raise UserError) and not those imported for annotations only
    (TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    annotations_only = {
        id(node)
        for block in ast.walk(tree)
        if isinstance(block, ast.If)
        and getattr(block.test, "id", None) == "TYPE_CHECKING"
        for node in ast.walk(block)
    }
    found = set()
    for node in ast.walk(tree):
        if id(node) in annotations_only:
            continue
        if isinstance(node, ast.ImportFrom) and node.module == "tools":
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
            "tools."
        ):
            found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found |= {
                a.name.split(".")[1] for a in node.names if a.name.startswith("tools.")
            }
    return found - {"errors"}


def test_the_module_map_lists_every_module_with_its_imports():
    rows = module_map()
    modules = {p.stem for p in TOOLS.glob("*.py")} - {"__init__", "__main__"}
    assert set(rows) == modules
    wrong = {
        name: (sorted(listed), sorted(imports_of(TOOLS / f"{name}.py")))
        for name, listed in rows.items()
        if listed != imports_of(TOOLS / f"{name}.py")
    }
    assert wrong == {}, "module: (listed, imported)"


def test_calls_run_down_the_table():
    order = list(module_map())
    # claims -> paired -> claims is the one circle: claims imports paired lazily, for
    # paired(...)
    upward = [
        f"{name} imports {other}"
        for name in order
        for other in imports_of(TOOLS / f"{name}.py")
        if order.index(other) < order.index(name)
        and (name, other) != ("paired", "claims")
    ]
    assert upward == []


def test_no_tools_module_is_over_500_lines():
    long = {
        p.name: n
        for p in TOOLS.glob("*.py")
        if (n := len(p.read_text().splitlines())) > 500
    }
    assert long == {}
